"""Generate the built-in head's skin: a signed distance field of anatomical primitives, polygonised
symmetrically (see :mod:`facecore.head.meshing`).

Steps (``build_skin``):
  1. sample the field on the x >= 0 half of a rectilinear grid, finer over the face;
  2. marching cubes, mirror, weld the seam; keep the one big component;
  3. Taubin smoothing with the mirror re-averaged every pass;
  4. close the lip slit (meshed open, TECH_NOTES) by pulling the lips together to a hair's gap.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import design as D
from .meshing import keep_largest, march_half, taubin
from .sdf import F64, Grid, Shape, axis_samples, capsule, ellipsoid, sphere

I64 = NDArray[np.int64]

# Sample spacing (m): fine over the face, coarser over the scalp, the back of the head and the neck, with
# gradual transitions (see ``axis_samples``).
FINE = 0.0017
X_SAMPLES = axis_samples([(0.0, FINE), (0.045, FINE), (0.07, 0.0026)], 0.094)
Y_SAMPLES = axis_samples([(D.NECK_BOTTOM_Y - 0.004, 0.0045), (-0.14, 0.0042), (-0.115, FINE),
                          (0.035, FINE), (0.08, 0.004)], 0.138)
Z_SAMPLES = axis_samples([(-0.118, 0.0042), (-0.03, 0.0038), (0.035, FINE)], 0.13)


def _mirror_pair(make: object) -> None:  # pragma: no cover - documentation helper
    """(Paired features are placed on the left only: the field is only ever sampled at x >= 0.)"""


def _eye_opening(c: F64) -> Shape:
    """The almond-shaped lid opening of the left eye as a prism along +z in front of the eye centre."""

    def fn(x: F64, y: F64, z: F64) -> F64:
        dy = y - c[1]
        up = D.lid_margin_height(x, True)
        lo = D.lid_margin_height(x, False)
        d = np.maximum(lo - dy, dy - up)
        d = np.maximum(d, np.maximum(D.EYE_INNER_X - x, x - D.EYE_OUTER_X))
        out: F64 = np.maximum(d, c[2] + 0.002 - z)
        return out

    lo = np.array([D.EYE_INNER_X - 0.002, c[1] - 0.012, c[2]])
    hi = np.array([D.EYE_OUTER_X + 0.002, c[1] + 0.012, c[2] + 0.04])
    return Shape(fn, lo, hi)


def _lip_slit() -> Shape:
    """The parting between the lips: a thin curved sheet from the mouth corners forward, joined to the
    mouth cavity behind."""
    w = D.MOUTH_HALF_WIDTH

    def fn(x: F64, y: F64, z: F64) -> F64:
        # The parting line dips slightly toward the corners (the mouth's resting curve).
        yc = D.STOMION_Y - 0.0012 * (x / w) ** 2
        t = D.SLIT_HALF * np.clip(1.0 - (np.abs(x) / w) ** 4, 0.25, 1.0)
        d = np.abs(y - yc) - t
        # Laterally end at the corners, following the lip arc backwards.
        zc = 0.094 - 0.02 * (x / w) ** 2
        d = np.maximum(d, np.abs(x) - w * np.sqrt(np.clip(1 - ((zc - z) / 0.03) ** 2, 0.0, 1.0)) * 1.0)
        out: F64 = np.maximum(d, 0.06 - z)
        return out

    return Shape(fn, np.array([-w - 0.002, D.STOMION_Y - 0.006, 0.058]),
                 np.array([w + 0.002, D.STOMION_Y + 0.006, 0.13]))


def skin_shapes() -> dict[str, Shape]:
    """Named primitives whose neighbourhoods label the skin (lips, lids, mouth cavity, nose, ears)."""
    c = D.EYE_CENTRE
    return {
        "upper_lip": ellipsoid([0.0, -0.0605, 0.0875], [0.0225, 0.0062, 0.0085]),
        "lower_lip": ellipsoid([0.0, -0.0735, 0.0865], [0.0205, 0.0072, 0.0088]),
        "mouth": ellipsoid([0.0, -0.069, 0.056], [0.030, 0.016, 0.032]),
        "lid_shell": sphere(c, D.EYE_RADIUS + D.LID_GAP + D.LID_THICKNESS),
        "ear": _ear(),
    }


def skin_grid(coarsen: float = 1.0) -> Grid:
    """Sample the skin's signed distance field on the half grid (x >= 0); ``coarsen`` > 1 spaces the
    samples that much wider (a different, coarser mesh of the same head: tests use it as a remesh)."""
    if coarsen == 1.0:
        g = Grid(X_SAMPLES, Y_SAMPLES, Z_SAMPLES)
    else:
        g = Grid(*(_coarser(a, coarsen) for a in (X_SAMPLES, Y_SAMPLES, Z_SAMPLES)))
    c = D.EYE_CENTRE
    s = skin_shapes()
    # 1. cranium and forehead
    g.add(ellipsoid([0.0, 0.030, -0.012], [0.0735, 0.097, 0.098]))
    g.add(ellipsoid([0.0, 0.046, 0.022], [0.060, 0.062, 0.066]), k=0.02)
    # 2. midface (maxilla), cheekbones and cheeks
    g.add(ellipsoid([0.0, -0.028, 0.030], [0.056, 0.060, 0.056]), k=0.02)
    g.add(ellipsoid([0.047, -0.012, 0.052], [0.019, 0.0125, 0.02], yaw=25), k=0.012)
    g.add(capsule([0.052, -0.010, 0.040], [0.066, -0.011, 0.002], 0.008, 0.006), k=0.012)
    g.add(ellipsoid([0.036, -0.040, 0.056], [0.024, 0.026, 0.024]), k=0.015)
    # 3. mandible: body from the angle to the chin, the ramus up to the joint, the chin
    g.add(capsule([0.049, -0.078, -0.004], [0.016, -0.099, 0.068], 0.011, 0.013), k=0.02)
    g.add(capsule([0.050, -0.078, -0.004], [0.054, -0.025, 0.002], 0.011, 0.010), k=0.015)
    g.add(ellipsoid([0.0, -0.099, 0.073], [0.019, 0.015, 0.016]), k=0.012)
    # 4. muzzle over the teeth
    g.add(ellipsoid([0.0, -0.063, 0.067], [0.031, 0.031, 0.024]), k=0.015)
    # 5. neck: elliptic cylinder from under the skull to below the cut
    g.add(_neck(), k=0.025)
    # 6. brow ridge and nose
    g.add(capsule([0.0, 0.019, 0.086], [0.046, 0.022, 0.074], 0.0085, 0.0065), k=0.012)
    g.add(capsule([0.0, 0.006, 0.088], [0.0, -0.024, 0.104], 0.0055, 0.0072), k=0.008)
    g.add(ellipsoid([0.0, -0.020, 0.088], [0.011, 0.019, 0.013]), k=0.008)
    g.add(sphere([0.0, -0.0285, 0.1045], 0.0085), k=0.006)
    g.add(ellipsoid([0.0135, -0.0375, 0.0925], [0.0068, 0.0068, 0.0088], yaw=20), k=0.005)
    g.add(capsule([0.0, -0.035, 0.103], [0.0, -0.0435, 0.0955], 0.0038, 0.0036), k=0.004)
    # 7. lips over the muzzle
    g.add(s["upper_lip"], k=0.005)
    g.add(s["lower_lip"], k=0.005)
    # 8. ears
    g.add(s["ear"], k=0.004)
    # 9. eye: recess the socket, add the lid shell, hollow it, open the almond
    g.cut(ellipsoid([c[0] + 0.002, c[1] + 0.001, c[2] + 0.020], [0.019, 0.015, 0.012]), k=0.006)
    g.add(s["lid_shell"], k=0.003)
    g.cut(sphere(c, D.EYE_RADIUS + D.LID_GAP))
    g.cut(_eye_opening(c), k=0.0)
    # 10. nostrils (blind pockets) and the mouth: cavity and slit
    g.cut(ellipsoid([0.0075, -0.0405, 0.0975], [0.0032, 0.0028, 0.0058], yaw=-15, pitch=-20))
    g.cut(s["mouth"], k=0.002)
    g.cut(_lip_slit())
    # 11. flat cut at the base of the neck keeps the skin closed
    g.keep(_below(D.NECK_BOTTOM_Y))
    return g


def _neck() -> Shape:
    a, b, zc = 0.055, 0.060, -0.022

    def fn(x: F64, y: F64, z: F64) -> F64:
        r = np.sqrt((x / a) ** 2 + ((z - zc) / b) ** 2)
        d = (r - 1.0) * min(a, b)
        out: F64 = np.maximum(d, y + 0.045)
        return out

    return Shape(fn, np.array([-a, -0.3, zc - b]), np.array([a, -0.045, zc + b]))


def _below(y0: float) -> Shape:
    def fn(x: F64, y: F64, z: F64) -> F64:
        out: F64 = y0 - y + 0.0 * x + 0.0 * z
        return out

    return Shape(fn, np.full(3, -1.0), np.full(3, 1.0))


def _ear() -> Shape:
    """A left ear: a tilted plate with a rolled rim (helix), a hollow bowl (concha) and a lobe."""
    plate = ellipsoid([0.072, -0.008, -0.006], [0.008, 0.030, 0.018], yaw=-25, pitch=-12)
    lobe = ellipsoid([0.071, -0.032, 0.0], [0.006, 0.009, 0.008], yaw=-25)
    return Shape(lambda x, y, z: np.minimum(plate(x, y, z), lobe(x, y, z)),
                 np.minimum(plate.lo, lobe.lo), np.maximum(plate.hi, lobe.hi))


def _coarser(a: F64, factor: float) -> F64:
    """Resample sample positions ``a`` with ``factor`` times the spacing (same first and last sample)."""
    n = max(4, int(round((len(a) - 1) / factor)) + 1)
    out: F64 = np.interp(np.linspace(0.0, len(a) - 1.0, n), np.arange(len(a), dtype=np.float64), a)
    return out


def build_skin(coarsen: float = 1.0) -> tuple[F64, I64, I64]:
    """The skin mesh: positions (V, 3), faces (F, 3), mirror map (V,)."""
    g = skin_grid(coarsen)
    pos, faces, mirror = march_half(g)
    pos, faces, mirror = keep_largest(pos, faces, mirror)
    pos = taubin(pos, faces, mirror, iterations=4)
    return pos, faces, mirror
