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
from .scalp import scalp
from .sdf import F64, Grid, Shape, axis_samples, capsule, ellipsoid, smax, smin, sphere, union

I64 = NDArray[np.int64]

# Sample spacing (m): fine over the face, coarser over the scalp, the back of the head and the neck, with
# gradual transitions (see ``axis_samples``).
FINE = 0.0017
X_BASE = axis_samples([(0.0, FINE), (0.045, FINE), (0.07, 0.0026)], 0.094)
Y_SAMPLES = axis_samples([(D.NECK_BOTTOM_Y - 0.004, 0.0045), (-0.14, 0.0042), (-0.115, FINE),
                          (0.035, FINE), (0.08, 0.004)], 0.138)
Z_BASE = axis_samples([(-0.118, 0.0042), (-0.03, 0.0038), (0.035, FINE)], 0.13)
# The ears (x 0.064 to 0.088, z -0.036 to 0.012) are sampled finer: helix, antihelix and tragus are a few
# millimetres across (through the ear's thickness, along x, 1.4 mm). The samples over the face are kept
# exactly as they were (the lids, lips and the rig's feature points do not move); the ear's spacing is
# spliced in beyond them.
EAR = 0.0014


def _splice(base: F64, keep_below: float | None, keep_above: float | None,
            knots: list[tuple[float, float]]) -> F64:
    """``base`` samples below ``keep_below`` (or above ``keep_above``) unchanged, and ``axis_samples`` of
    ``knots`` over the rest, ending (or starting) exactly on the last (first) kept sample."""
    if keep_below is not None:
        kept = base[base < keep_below]
        rest = axis_samples([(float(kept[-1]), float(kept[-1] - kept[-2])), *knots], float(base[-1]) + 0.004)
        out: F64 = np.concatenate([kept, rest[1:]])
        return out
    assert keep_above is not None
    kept = base[base > keep_above]
    rest = axis_samples([*knots, (float(kept[0]) - 0.004, float(kept[1] - kept[0]))], float(kept[0]))
    out = np.concatenate([rest[:-1], kept])
    return out


X_SAMPLES = _splice(X_BASE, 0.060, None, [(0.064, EAR), (0.088, EAR), (0.095, 0.0022)])
Z_SAMPLES = _splice(Z_BASE, None, 0.014, [(-0.118, 0.0042), (-0.05, 0.0038), (-0.036, 0.0024)])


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


def _chain(points: list[F64] | F64, r0: float, r1: float | None = None, k: float = 0.0) -> Shape:
    """Capsules through consecutive ``points``, radius tapering from ``r0`` to ``r1``: a tube."""
    pts = [np.asarray(p, dtype=np.float64) for p in points]
    r1_ = r0 if r1 is None else r1
    rs = np.linspace(r0, r1_, len(pts))
    caps = [capsule(pts[i], pts[i + 1], float(rs[i]), float(rs[i + 1])) for i in range(len(pts) - 1)]
    return union(*caps, k=k)


def _muzzle_front(x: F64) -> F64:
    """z of the muzzle's front at the lip line, across x: where the lips sit (the dental arch under them)."""
    out: F64 = 0.067 + 0.024 * np.sqrt(np.clip(1.0 - (x / 0.031) ** 2, 0.0, 1.0))
    return out


def lip_profile(x: F64, upper: bool) -> tuple[F64, F64]:
    """The vermilion's height above (upper) or below (lower) the parting line, and how far the lip stands in
    front of the muzzle, across x (m): both taper to nothing at the corners."""
    ax = np.abs(x)
    t = np.clip(ax / (D.MOUTH_HALF_WIDTH + 0.0008), 0.0, 1.0)
    if upper:
        h = 0.0078 * (1.0 - t ** 2) ** 0.62
        h = h + 0.0008 * np.exp(-(((ax - 0.0055) / 0.0032) ** 2)) - 0.0010 * np.exp(-((x / 0.0024) ** 2))
        reach = 0.0040 * (1.0 - t ** 2) ** 0.5 + 0.0006 * np.exp(-((x / 0.005) ** 2))  # the tubercle
    else:
        h = 0.0094 * (1.0 - t ** 2.2) ** 0.55
        reach = 0.0041 * (1.0 - t ** 2) ** 0.5
    return h, reach


def _lip(upper: bool) -> Shape:
    """One lip (vermilion) as a tube swept across the mouth: at each x an ellipse in the (y, z) plane whose
    height and forward reach taper to nothing at the corners, so the lips thin out into the corners instead of
    ending in rounded sausage ends. The upper lip has a Cupid's bow (two peaks either side of a midline dip)
    and a tubercle below it; the lower lip is a little fuller and rounder.

    Heights after Farkas (1994): upper vermilion ~ 8 mm at the midline, lower ~ 9-10 mm; each lip stands out
    3-4 mm in front of the teeth's arch at the midline, flush with it at the corners.
    """
    w = D.MOUTH_HALF_WIDTH + 0.0008

    def fn(x: F64, y: F64, z: F64) -> F64:
        ax = np.abs(x)
        ys = D.STOMION_Y - 0.0012 * (x / D.MOUTH_HALF_WIDTH) ** 2
        h, reach = lip_profile(x, upper)
        cy = ys + 0.5 * h - 0.0004 if upper else ys - 0.5 * h + 0.0004
        ry = np.maximum(0.5 * h + 0.0004, 0.0005)
        rz = np.maximum(0.0024 + 0.9 * reach, 0.0008)
        cz = _muzzle_front(x) + reach - rz
        ly, lz = (y - cy) / ry, (z - cz) / rz
        k0 = np.sqrt(ly * ly + lz * lz)
        k1 = np.sqrt((ly / ry) ** 2 + (lz / rz) ** 2)
        d = k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)
        out: F64 = np.maximum(d, ax - w)
        return out

    ylo, yhi = (D.STOMION_Y - 0.003, D.STOMION_Y + 0.0105) if upper else (D.STOMION_Y - 0.0115, D.STOMION_Y + 0.003)
    return Shape(fn, np.array([-w, ylo, 0.070]), np.array([w, yhi, 0.100]))


def skin_shapes() -> dict[str, Shape]:
    """Named primitives whose neighbourhoods label the skin (lips, lids, mouth cavity, ears)."""
    c = D.EYE_CENTRE
    upper = _lip(True)
    lower = _lip(False)
    return {
        "upper_lip": upper,
        "lower_lip": lower,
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
        # A remesh for the tests (a different triangulation of the same field): the base spacing coarsened.
        g = Grid(*(_coarser(a, coarsen) for a in (X_BASE, Y_SAMPLES, Z_BASE)))
    c = D.EYE_CENTRE
    s = skin_shapes()
    # 1. cranium and forehead, with the short hair over them (scalp.py)
    g.add(scalp())
    # 2. midface (maxilla), cheekbones, the zygomatic arch and soft cheeks
    g.add(ellipsoid([0.0, -0.028, 0.030], [0.057, 0.060, 0.056]), k=0.02)
    g.add(ellipsoid([0.046, -0.011, 0.053], [0.019, 0.012, 0.019], yaw=28), k=0.014)
    g.add(capsule([0.052, -0.010, 0.040], [0.066, -0.011, 0.002], 0.0048, 0.0040), k=0.018)
    g.add(ellipsoid([0.035, -0.039, 0.055], [0.026, 0.028, 0.019]), k=0.026)
    # 3. mandible: body from the angle to the chin, the ramus up to the joint, the chin
    g.add(capsule([0.048, -0.079, -0.004], [0.017, -0.100, 0.067], 0.0105, 0.0125), k=0.022)
    g.add(capsule([0.049, -0.079, -0.004], [0.054, -0.025, 0.002], 0.0105, 0.010), k=0.016)
    g.add(ellipsoid([0.0, -0.0995, 0.0745], [0.0195, 0.0150, 0.0160]), k=0.012)
    # 4. muzzle over the teeth
    g.add(ellipsoid([0.0, -0.063, 0.067], [0.031, 0.031, 0.024]), k=0.016)
    # The buccal fill: a broad, low dome from the cheekbone back to the jaw angle, so the cheek between the
    # zygomatic arch, the ramus and the mandible is one soft surface (no hollow under the cheekbone, no lump
    # over the masseter).
    g.add(ellipsoid([0.0, -0.046, 0.016], [0.0505, 0.049, 0.058]), k=0.022)
    # The masseter's front edge: fills the groove between the soft cheek and the ramus.
    g.add(capsule([0.047, -0.026, 0.026], [0.043, -0.078, 0.034], 0.0115, 0.0105), k=0.02)
    # 5. neck: elliptic cylinder from inside the skull to below the cut; the sternocleidomastoids from behind
    # the ears to the notch above the sternum, and the larynx (a slight prominence under the chin)
    g.add(_neck(), k=0.03)
    g.add(capsule([0.050, -0.040, -0.026], [0.014, -0.178, 0.026], 0.0085, 0.0075), k=0.02)
    g.add(ellipsoid([0.0, -0.140, 0.0315], [0.0085, 0.011, 0.0055], pitch=-20), k=0.012)
    # 6. brow ridge (a soft bar, strongest over the inner brow) and nose
    g.add(capsule([0.0, 0.0185, 0.0865], [0.043, 0.0215, 0.0745], 0.0070, 0.0048), k=0.014)
    g.add(_nose_wedge(), k=0.007)
    g.add(ellipsoid([0.0, -0.0295, 0.1038], [0.0076, 0.0078, 0.0080], pitch=-25), k=0.009)
    g.add(ellipsoid([0.0124, -0.0370, 0.0920], [0.0036, 0.0054, 0.0098], yaw=36, pitch=10), k=0.009)
    g.add(capsule([0.0, -0.0350, 0.1030], [0.0, -0.0425, 0.0950], 0.0034, 0.0032), k=0.005)
    # 7. lips over the muzzle; a shallow philtrum above the upper lip
    g.add(s["upper_lip"], k=0.0035)
    g.add(s["lower_lip"], k=0.0040)
    g.cut(capsule([0.0, -0.0470, 0.0925], [0.0, -0.0565, 0.0945], 0.0014, 0.0019), k=0.0030)
    # 8. ears
    g.add(s["ear"], k=0.004)
    # 9. eye: recess the socket, add the lid shell, hollow it, open the almond; a crease above the lid
    g.cut(ellipsoid([c[0] + 0.002, c[1] + 0.001, c[2] + 0.020], [0.019, 0.015, 0.012]), k=0.006)
    g.add(s["lid_shell"], k=0.003)
    g.cut(_lid_crease(c), k=0.0015)
    g.cut(sphere(c, D.EYE_RADIUS + D.LID_GAP))
    g.cut(_eye_opening(c), k=0.0)
    # 10. nostrils (blind pockets opening downward) and the mouth: cavity and slit
    g.cut(ellipsoid([0.0072, -0.0410, 0.0978], [0.0030, 0.0024, 0.0052], yaw=-15, pitch=-25))
    g.cut(s["mouth"], k=0.002)
    g.cut(_lip_slit())
    # 11. flat cut at the base of the neck keeps the skin closed
    g.keep(_below(D.NECK_BOTTOM_Y))
    return g


def _nose_wedge() -> Shape:
    """The nasal pyramid: a rounded wedge along the dorsum, its side walls sloping out to the cheeks, narrow
    and flat at the root between the eyes and broadening toward the tip (not a tube).

    Cross-section across the dorsum: a 2-D wedge of half-angle ``alpha`` opening into the face with its apex
    rounded to radius ``r``; both vary along the dorsum from the root (nasion) to the supratip."""
    a = np.array([0.0, 0.004, 0.0855])  # root, a little below the brow
    b = np.array([0.0, -0.0255, 0.1058])  # supratip, where the tip takes over
    ax_ = b - a
    length = float(np.linalg.norm(ax_))
    u = ax_ / length
    # The inward normal of the dorsum line in the y-z plane (into the face).
    inward = np.array([0.0, u[2], -u[1]])
    if inward[2] > 0:
        inward = -inward

    def fn(x: F64, y: F64, z: F64) -> F64:
        py, pz = y - a[1], z - a[2]
        h = np.clip((py * u[1] + pz * u[2]) / length, 0.0, 1.0)
        v = (y - a[1] - h * ax_[1]) * inward[1] + (z - a[2] - h * ax_[2]) * inward[2]  # depth under the dorsum
        alpha = np.radians(68.0 - 20.0 * h)
        r = 0.0050 + 0.0020 * h
        sa, ca = np.sin(alpha), np.cos(alpha)
        # The apex moved in by r / sin(alpha), then the wedge's distance less r: a rounded apex of radius r.
        vv = v - r / sa
        d = np.maximum(np.abs(x) * ca - vv * sa, -vv * sa - np.abs(x) * ca) - r
        # Close the ends: nothing above the root or past the supratip (the tip ellipsoid takes over there).
        t = py * u[1] + pz * u[2]
        d = np.maximum(d, np.maximum(-t, t - length))
        # Only the wedge's outer few millimetres matter (the rest is inside the face): bound it by a tube
        # round the dorsum so its walls do not run on into the cheeks and end at the box with a seam.
        out: F64 = smax(d, np.sqrt(x * x + v * v) - (0.011 + 0.005 * h), 0.003)
        return out

    return Shape(fn, np.array([-0.018, -0.036, 0.064]), np.array([0.018, 0.012, 0.112]))


def _lid_crease(c: F64) -> Shape:
    """The upper lid crease (supratarsal fold): a thin groove along the top of the lid shell, ~ 9 mm
    above the margin, so the lid reads as a fold under the brow rather than a ball."""
    r = D.EYE_RADIUS + D.LID_GAP + D.LID_THICKNESS + 0.0003
    pts = []
    for t in np.linspace(-1.0, 1.0, 9):
        x = c[0] + 0.0125 * t + 0.001
        el = np.radians(44.0 - 9.0 * t * t)
        dx = x - c[0]
        rr = np.sqrt(max(r * r - dx * dx, 1e-8))
        pts.append(np.array([x, c[1] + rr * np.sin(el), c[2] + rr * np.cos(el)]))
    return _chain(pts, 0.0011, 0.0009)


def _neck() -> Shape:
    a, b, zc, top = 0.054, 0.059, -0.024, -0.02

    def fn(x: F64, y: F64, z: F64) -> F64:
        r = np.sqrt((x / a) ** 2 + ((z - zc) / b) ** 2)
        d = (r - 1.0) * min(a, b)
        # A rounded top deep inside the skull, so the join with the head leaves no ridge.
        out: F64 = smax(d, y - top, 0.04)
        return out

    return Shape(fn, np.array([-a, -0.3, zc - b]), np.array([a, top + 0.01, zc + b]))


def _below(y0: float) -> Shape:
    def fn(x: F64, y: F64, z: F64) -> F64:
        out: F64 = y0 - y + 0.0 * x + 0.0 * z
        return out

    return Shape(fn, np.full(3, -1.0), np.full(3, 1.0))


def _ear() -> Shape:
    """A left ear, in the ear's own frame (u up its length, tilted back; v forward across it; n out of the
    head): a cartilage plate, the helix rolled round its top and back as one smooth tapered tube (rising
    from the crus inside the concha, standing out most at the back), the antihelix inside it forking into
    its two crura at the top (the scapha and the triangular fossa are the grooves this leaves), the concha
    cut deep in front of the antihelix, the tragus over the concha's front and the antitragus below the
    antihelix, and a soft lobe. Sizes after Farkas (1994): ear length ~ 61 mm, width ~ 32 mm."""
    from .sdf import _rotation

    ctr = np.array([0.0705, -0.009, -0.008])
    yaw, pitch = -25.0, -14.0
    rot = _rotation(yaw, pitch, 0.0)
    u, v, n = rot[:, 1], rot[:, 2], rot[:, 0]

    def at(uu: float, vv: float, nn: float) -> F64:
        out: F64 = ctr + u * uu + v * vv + n * nn
        return out

    plate = ellipsoid(ctr + n * 0.0004, [0.0040, 0.0285, 0.0158], yaw=yaw, pitch=pitch)
    # The helix: angle t round the outline (90 degrees at the top), from the crus in front, over the top, down
    # the back to the lobe; plain min of tapered capsules sharing their ends is one smooth tube (a smooth
    # union would swell every joint into a bead).
    ts = np.radians(np.linspace(-10.0, 240.0, 34))
    pts, radii = [], []
    for t in ts:
        deg = np.degrees(t)
        crus = np.clip((deg + 10.0) / 45.0, 0.0, 1.0)  # the crus starts low and thin inside the concha
        back = np.clip((deg - 60.0) / 120.0, 0.0, 1.0)
        ru, rv = 0.0262, 0.0146 - 0.0025 * np.clip((deg - 150.0) / 90.0, 0.0, 1.0)
        pts.append(at(ru * np.sin(t) * (0.55 + 0.45 * crus), rv * np.cos(t) * (0.62 + 0.38 * crus),
                      0.0014 + 0.0026 * crus + 0.0040 * back))
        radii.append(0.0012 + 0.0013 * crus - 0.0005 * np.clip((deg - 190.0) / 50.0, 0.0, 1.0))
    helix = union(*[capsule(pts[i], pts[i + 1], radii[i], radii[i + 1]) for i in range(len(pts) - 1)])
    # The antihelix from above the antitragus up the middle of the ear, forking into the superior crus
    # (up and back) and the inferior crus (forward, under the helix's top).
    stem = [at(-0.0135, -0.0062, 0.0040), at(-0.0040, -0.0076, 0.0050), at(0.0060, -0.0060, 0.0050)]
    sup = [stem[-1], at(0.0130, -0.0032, 0.0046), at(0.0190, 0.0008, 0.0040)]
    inf = [stem[-1], at(0.0092, 0.0030, 0.0042), at(0.0100, 0.0085, 0.0034)]
    anti = union(_chain(stem, 0.0024, 0.0021), _chain(sup, 0.0019, 0.0013), _chain(inf, 0.0016, 0.0011))
    concha = ellipsoid(at(-0.0040, 0.0038, 0.0046), [0.0068, 0.0105, 0.0078], yaw=yaw, pitch=pitch)
    fossa = ellipsoid(at(0.0135, 0.0040, 0.0040), [0.0022, 0.0050, 0.0032], yaw=yaw, pitch=pitch)
    tragus = ellipsoid(at(-0.0075, 0.0142, 0.0034), [0.0034, 0.0048, 0.0030], yaw=yaw, pitch=pitch)
    antitragus = ellipsoid(at(-0.0150, -0.0012, 0.0038), [0.0028, 0.0032, 0.0032], yaw=yaw, pitch=pitch)
    lobe = ellipsoid(at(-0.0238, 0.0030, 0.0006), [0.0042, 0.0082, 0.0074], yaw=yaw)
    parts = (plate, helix, anti, tragus, antitragus, lobe)
    lo = np.min([p_.lo for p_ in parts], axis=0)
    hi = np.max([p_.hi for p_ in parts], axis=0)

    def fn(x: F64, y: F64, z: F64) -> F64:
        d = smax(plate(x, y, z), -concha(x, y, z), 0.0015)
        d = smax(d, -fossa(x, y, z), 0.001)
        d = smin(d, helix(x, y, z), 0.0012)
        d = smin(d, anti(x, y, z), 0.0018)
        d = smin(d, tragus(x, y, z), 0.0015)
        d = smin(d, antitragus(x, y, z), 0.0015)
        out: F64 = smin(d, lobe(x, y, z), 0.003)
        return out

    return Shape(fn, lo, hi)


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
    # The lid margins are cut with a sharp prism: smooth them (and the lip slit's edges) a little more.
    near_eye = np.linalg.norm(np.abs(pos) - D.EYE_CENTRE, axis=1) < D.EYE_RADIUS + 0.007
    pos = taubin(pos, faces, mirror, iterations=6, weight=near_eye.astype(np.float64))
    return pos, faces, mirror
