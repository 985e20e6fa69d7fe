"""The built-in head's cranium and its short hair: one star-shaped skull surface and a hair cap over it.

The skull is a surface of directions round a centre, not one ellipsoid: an ellipsoid tall enough for the
vertex and long enough for the occiput is the egg the head used to be (narrow at the parietals, pointed at
the top). Here each half-axis is its own (front / back, up / down), the cross-section seen from the front is
a superellipse (sides nearly upright over the ears, a broad dome), the top view narrows toward the forehead
(widest over the parietal eminences, behind the ears) and the occiput bulges backward over the nape.
Proportions (Farkas 1994, mean adults): head length g-op ~ 194 mm, breadth eu-eu ~ 150 mm (cephalic index
~ 0.78, length / breadth ~ 1.29), auricular height po-v ~ 125 mm, forehead 10-20 degrees back from upright.

The hair is a cap of even, short hair (a few millimetres on the sides and nape, about a centimetre on top)
over the skull inside a hairline: the hairline is a curve of height over the azimuth round the head (the
forehead's, the temples' recession, sideburns in front of the ears, an arc over each ear, the nape), and the
cap's thickness ramps up from nothing over the first few millimetres inside it, so the hair meets the skin
without a step and one watertight skin surface still carries both (the labels tell them apart).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from .sdf import F64, Shape

# ---- the skull (m): centre and half-axes
CENTRE = np.array([0.0, 0.026, -0.005])
HALF_X = 0.0755  # breadth eu-eu ~ 151 mm over the parietals
HALF_UP = 0.0845  # the vertex ~ 110 mm above the pupils (auricular height ~ 122 mm)
HALF_DOWN = 0.094  # below the centre (hidden inside the face and the neck but for the occiput)
HALF_FRONT = 0.0975  # the forehead (the brow ridge stands a few millimetres in front of it)
HALF_BACK = 0.0945  # the occiput: g-op ~ 194 mm with the brow ridge
FRONT_NARROW = 0.13  # the breadth at the forehead is this much less than over the parietals
SQUARE = 2.45  # superellipse exponent of the cross-section from the front, above the centre
FOREHEAD_SQUARE = 2.4  # ... of the profile between the forehead and the top
CROWN_SQUARE = 2.15  # ... and between the top and the occiput

# ---- the hair (m)
HAIR_TOP = 0.0085  # thickness on top of the head
HAIR_SIDE = 0.0042  # over the ears and on the sides
HAIR_NAPE = 0.0018  # at the nape
HAIR_RAMP = 0.012  # the cap reaches full thickness this far inside the hairline (a gentle bank, no ledge)
HAIR_FRONT_RAMP = 0.035  # ... and this far behind the forehead's hairline
HAIR_AXIS_Z = -0.004  # the vertical axis the hairline's azimuth is measured about

# The hairline: (azimuth from the front in degrees, height in m) knots, for the left side (x >= 0); the
# right is the mirror image. Front 74 mm above the pupils (trichion), a slight recession at the temples,
# the sideburn in front of the ear down to about the tragus's top, an arc over the ear and the nape.
HAIRLINE = ((0.0, 0.0745), (18.0, 0.0735), (32.0, 0.0700), (42.0, 0.0665), (50.0, 0.0600), (56.0, 0.0480),
            (60.0, 0.0330), (63.5, 0.0120), (66.0, -0.0020), (70.0, -0.0090), (74.0, -0.0070),
            (77.0, 0.0150), (80.0, 0.0310), (92.0, 0.0360), (103.0, 0.0310), (108.0, 0.0180),
            (113.0, -0.0020), (120.0, -0.0250), (135.0, -0.0420), (155.0, -0.0500), (180.0, -0.0540))
_RADIUS = 0.08  # metres per radian of azimuth where the hairline is measured (the head's rough radius)


def _smoothstep(e0: float, e1: float, x: F64) -> F64:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: F64 = t * t * (3.0 - 2.0 * t)
    return out


def _skull_level(x: F64, y: F64, z: F64) -> F64:
    """A level function of the skull: < 1 inside, 1 on the surface, growing roughly like distance over the
    local half-axis outside."""
    qx, qy, qz = x - CENTRE[0], y - CENTRE[1], z - CENTRE[2]
    ry = np.where(qy > 0.0, HALF_UP, HALF_DOWN)
    # The occiput bulges backward between the ears' top and the nape's top.
    rz_back = HALF_BACK * (1.0 + 0.035 * np.exp(-(((qy + 0.010) / 0.035) ** 2)) - 0.05 * _smoothstep(
        -0.02, -0.09, qy))
    rz = np.where(qz > 0.0, HALF_FRONT, rz_back)
    lz = qz / rz
    # Narrower toward the forehead, and a little narrower low at the back (the mastoids sit inside).
    rx = HALF_X * (1.0 - FRONT_NARROW * _smoothstep(0.0, 0.9, lz) - 0.04 * _smoothstep(0.0, -1.0, lz)
                   * _smoothstep(0.0, -0.8, qy / HALF_DOWN))
    lx, ly = qx / rx, qy / ry
    p = 2.0 + (SQUARE - 2.0) * _smoothstep(0.0, 0.45, ly)  # an ellipse below the centre, squarer above
    ax, ay = np.maximum(np.abs(lx), 1e-12), np.maximum(np.abs(ly), 1e-12)
    s = (ax ** p + ay ** p) ** (1.0 / p)
    # Seen from the side the forehead stands nearly upright up to the frontal eminences before it turns
    # back, and the crown is full: squarer there too.
    q = 2.0 + (FOREHEAD_SQUARE - 2.0) * _smoothstep(0.0, 0.4, lz) * _smoothstep(-0.1, 0.4, ly) \
        + (CROWN_SQUARE - 2.0) * _smoothstep(0.0, -0.4, lz) * _smoothstep(0.0, 0.4, ly)
    az = np.maximum(np.abs(lz), 1e-12)
    out: F64 = (s ** q + az ** q) ** (1.0 / q)
    return out


def _brow_forehead(x: F64, y: F64, z: F64) -> F64:
    """Signed distance to the forehead below the hairline as the face was designed on (one ellipsoid pushed
    forward over the frontal eminences): the brow ridge, the temples and the muscles' attachments there, which
    the rig template was tuned on, stay where they were."""
    cc = (0.0, 0.030, -0.012)
    r = (0.0740, 0.097, 0.098)
    push = 0.0042 * np.exp(-(((y - 0.050) / 0.040) ** 2) - (x / 0.050) ** 2) * np.clip((z - 0.02) / 0.05, 0, 1)
    lx, ly, lz = (x - cc[0]) / r[0], (y - cc[1]) / r[1], (z - push - cc[2]) / r[2]
    k0 = np.sqrt(lx * lx + ly * ly + lz * lz)
    k1 = np.sqrt((lx / r[0]) ** 2 + (ly / r[1]) ** 2 + (lz / r[2]) ** 2)
    out: F64 = k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)
    return out


def skull_distance(x: F64, y: F64, z: F64) -> F64:
    """Approximate signed distance (m) to the skull: the level function over its gradient's length (forward
    differences), exact on the surface to first order, which is all the blends and the hair need."""
    h = 1e-4
    k = _skull_level(x, y, z)
    gx = (_skull_level(x + h, y, z) - k) / h
    gy = (_skull_level(x, y + h, z) - k) / h
    gz = (_skull_level(x, y, z + h) - k) / h
    d = (k - 1.0) / np.maximum(np.sqrt(gx * gx + gy * gy + gz * gz), 1.0)
    # The forehead, from the brows to a little above the hairline, is the face's own (``_brow_forehead``),
    # blended into the skull over the temples and the hairline.
    w = _smoothstep(0.015, 0.05, z) * (1.0 - _smoothstep(0.075, 0.105, y))
    out: F64 = d + w * (_brow_forehead(x, y, z) - d)
    return out


@lru_cache(maxsize=1)
def _hairline_table() -> tuple[F64, F64, NDArray[np.float32]]:
    """Signed distance (m, + inside the hair) to the hairline in the (arc along the azimuth, height) plane,
    tabulated at 0.5 mm: the hairline's steep stretches (the sideburn's front edge) get a true distance,
    not a vertical one."""
    from scipy.ndimage import distance_transform_edt

    step = 0.0005
    arc = np.arange(-0.02, np.pi * _RADIUS + 0.02, step)
    ys = np.arange(-0.10, 0.16, step)
    knots = np.array(HAIRLINE)
    th = np.abs(arc) / _RADIUS  # the table runs a little past the midlines, mirrored
    th = np.where(th > np.pi, 2.0 * np.pi - th, th)
    line = np.interp(np.degrees(th), knots[:, 0], knots[:, 1])
    inside = ys[None, :] > line[:, None]
    d_in = distance_transform_edt(inside) * step
    d_out = distance_transform_edt(~inside) * step
    table = (d_in - d_out).astype(np.float32)
    return arc, ys, table


def hair_depth(x: F64, y: F64, z: F64) -> F64:
    """Signed distance (m) inside the hairline (> 0 in the hair), measured over the head's surface."""
    from scipy.ndimage import map_coordinates

    arc, ys, table = _hairline_table()
    x, y, z = np.broadcast_arrays(x, y, z)
    th = np.arctan2(np.abs(x), z - HAIR_AXIS_Z)
    ia = (th * _RADIUS - arc[0]) / (arc[1] - arc[0])
    iy = (y - ys[0]) / (ys[1] - ys[0])
    out = map_coordinates(table, [ia.ravel(), iy.ravel()], order=1, mode="nearest")
    res: F64 = out.reshape(x.shape).astype(np.float64)
    return res


def hair_thickness(x: F64, y: F64, z: F64) -> F64:
    """The hair cap's thickness (m) over the skull: full on top, shorter on the sides and at the nape, and
    ramping up from nothing inside the hairline."""
    top = _smoothstep(0.035, 0.095, y)
    base = HAIR_SIDE + (HAIR_TOP - HAIR_SIDE) * top
    base = base - (HAIR_SIDE - HAIR_NAPE) * _smoothstep(0.005, -0.045, y)
    # Over the forehead the hair lies flat for the first few centimetres (combed back), so the cap does
    # not stand out over the frontalis, whose attachment a rig finds on the nearest skin to the forehead.
    front = 1.0 - _smoothstep(40.0, 65.0, np.degrees(np.arctan2(np.abs(x), z - HAIR_AXIS_Z)))
    ramp = HAIR_RAMP + (HAIR_FRONT_RAMP - HAIR_RAMP) * front
    out: F64 = base * _smoothstep(0.0, 1.0, hair_depth(x, y, z) / ramp)
    return out


def scalp() -> Shape:
    """The skull with the hair cap over it, as one shape."""

    def fn(x: F64, y: F64, z: F64) -> F64:
        d = skull_distance(x, y, z)
        # The hair is only worth computing near the surface (the block is most of the grid).
        near = np.abs(d) < 0.02
        out = d.copy()
        if near.any():
            xb, yb, zb = (np.broadcast_to(a, d.shape)[near] for a in (x, y, z))
            out[near] = d[near] - hair_thickness(xb, yb, zb)
        return out

    half = np.array([HALF_X, max(HALF_UP, HALF_DOWN), max(HALF_FRONT, HALF_BACK) * 1.04])
    return Shape(fn, CENTRE - half - 0.02, CENTRE + half + 0.02)
