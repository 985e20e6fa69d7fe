"""Signed distance primitives and a block-sliced rectilinear grid to combine them on.

Every primitive is exact or a conservative approximation of the Euclidean distance (negative inside) and
knows its bounding box, so the grid evaluates it only on the block of samples it can change: a primitive
combined with blend radius ``k`` changes nothing farther than ``k`` outside its own surface. That keeps a
~1.5 M-sample head at well under a second of numpy.

The grid is rectilinear (each axis has its own, possibly uneven, sample positions) so the face can be sampled
finer than the scalp and neck; marching cubes runs in index space and :func:`index_to_world` maps its vertices
back exactly, because a marching-cubes vertex lies on one grid edge, along one axis only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
Coords = tuple[F64, F64, F64]  # broadcastable x, y, z sample blocks
DistFn = Callable[[F64, F64, F64], F64]


@dataclass(frozen=True)
class Shape:
    """A signed distance function ``fn(x, y, z) -> d`` (arrays broadcast together) and its bounding box
    ``lo``, ``hi`` (3,) outside which ``d`` is positive and at least the distance to the box."""

    fn: DistFn
    lo: F64
    hi: F64

    def __call__(self, x: F64, y: F64, z: F64) -> F64:
        return self.fn(x, y, z)

    def at(self, p: F64) -> F64:
        """Distances at points ``p`` (N, 3)."""
        return np.asarray(self.fn(p[:, 0], p[:, 1], p[:, 2]), dtype=np.float64)


def _box(c: F64, r: float | F64) -> tuple[F64, F64]:
    c = np.asarray(c, dtype=np.float64)
    return c - r, c + r


def sphere(c: object, r: float) -> Shape:
    cc = np.asarray(c, dtype=np.float64)

    def fn(x: F64, y: F64, z: F64) -> F64:
        out: F64 = np.sqrt((x - cc[0]) ** 2 + (y - cc[1]) ** 2 + (z - cc[2]) ** 2) - r
        return out

    lo, hi = _box(cc, r)
    return Shape(fn, lo, hi)


def _rotation(yaw_deg: float = 0.0, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> F64:
    """World-from-local rotation R = Ry(yaw) Rx(pitch) Rz(roll)."""
    a, b, c = np.radians([yaw_deg, pitch_deg, roll_deg])
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    out: F64 = ry @ rx @ rz
    return out


def ellipsoid(c: object, radii: object, yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> Shape:
    """An ellipsoid with semi-axes ``radii`` along its local axes, turned by yaw/pitch/roll (degrees).

    Distance by Quilez' bound k0 (k0 - 1) / k1: exact on the surface and close near it, which is all a blend
    radius of a few millimetres needs.
    """
    cc = np.asarray(c, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    rot = _rotation(yaw, pitch, roll)
    inv = rot.T

    def fn(x: F64, y: F64, z: F64) -> F64:
        dx, dy, dz = x - cc[0], y - cc[1], z - cc[2]
        lx = inv[0, 0] * dx + inv[0, 1] * dy + inv[0, 2] * dz
        ly = inv[1, 0] * dx + inv[1, 1] * dy + inv[1, 2] * dz
        lz = inv[2, 0] * dx + inv[2, 1] * dy + inv[2, 2] * dz
        k0 = np.sqrt((lx / r[0]) ** 2 + (ly / r[1]) ** 2 + (lz / r[2]) ** 2)
        k1 = np.sqrt((lx / r[0] ** 2) ** 2 + (ly / r[1] ** 2) ** 2 + (lz / r[2] ** 2) ** 2)
        out: F64 = k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)
        return out

    ext = np.abs(rot) @ r  # half-extent of the rotated ellipsoid's bounding box
    lo, hi = _box(cc, ext)
    return Shape(fn, lo, hi)


def capsule(a: object, b: object, ra: float, rb: float | None = None) -> Shape:
    """A (tapered) capsule from ``a`` (radius ``ra``) to ``b`` (radius ``rb``)."""
    pa = np.asarray(a, dtype=np.float64)
    pb = np.asarray(b, dtype=np.float64)
    rb_ = ra if rb is None else rb
    ba = pb - pa
    bb = max(float(ba @ ba), 1e-18)

    def fn(x: F64, y: F64, z: F64) -> F64:
        dx, dy, dz = x - pa[0], y - pa[1], z - pa[2]
        h = np.clip((dx * ba[0] + dy * ba[1] + dz * ba[2]) / bb, 0.0, 1.0)
        out: F64 = np.sqrt((dx - ba[0] * h) ** 2 + (dy - ba[1] * h) ** 2 + (dz - ba[2] * h) ** 2) - (
            ra + (rb_ - ra) * h)
        return out

    rmax = max(ra, rb_)
    lo = np.minimum(pa, pb) - rmax
    hi = np.maximum(pa, pb) + rmax
    return Shape(fn, lo, hi)


def smin(a: F64, b: F64, k: float) -> F64:
    """Polynomial smooth minimum (union) with blend radius ``k`` (0: plain min)."""
    if k <= 0.0:
        return np.minimum(a, b)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    out: F64 = np.minimum(a, b) - h * h * k * 0.25
    return out


def smax(a: F64, b: F64, k: float) -> F64:
    """Smooth maximum (intersection / subtraction) with blend radius ``k``."""
    out: F64 = -smin(-a, -b, k)
    return out


def union(*shapes: Shape, k: float = 0.0) -> Shape:
    """Smooth union of several shapes as one shape (evaluated everywhere in the joint box)."""
    lo = np.min([s.lo for s in shapes], axis=0)
    hi = np.max([s.hi for s in shapes], axis=0)

    def fn(x: F64, y: F64, z: F64) -> F64:
        d = shapes[0](x, y, z)
        for s in shapes[1:]:
            d = smin(d, s(x, y, z), k)
        return d

    return Shape(fn, lo, hi)


def intersect(a: Shape, b: Shape, k: float = 0.0) -> Shape:
    """Smooth intersection; the box is the overlap of the two boxes."""

    def fn(x: F64, y: F64, z: F64) -> F64:
        return smax(a(x, y, z), b(x, y, z), k)

    return Shape(fn, np.maximum(a.lo, b.lo), np.minimum(a.hi, b.hi))


def _reach(k: float) -> float:
    """How far outside a shape's box a blend of radius ``k`` can still change samples near the surface.

    On the surface itself it is ``k``; samples a few voxels off the surface (which marching cubes also
    interpolates between) feel the blend a little farther out, and the ellipsoid distance is only
    approximate far from its surface. Cutting the block too tight leaves a faint shading seam along the
    block's edge, so the margin is generous.
    """
    return 2.0 * k + 0.004


class Grid:
    """Samples of one signed distance field on a rectilinear grid ``xs`` x ``ys`` x ``zs`` (float32 values).

    Operations apply a shape only to the block of samples inside its box grown by the blend radius.
    """

    def __init__(self, xs: F64, ys: F64, zs: F64) -> None:
        self.xs, self.ys, self.zs = (np.asarray(a, dtype=np.float64) for a in (xs, ys, zs))
        self.values: F32 = np.full((len(xs), len(ys), len(zs)), 1.0, dtype=np.float32)

    def _block(self, lo: F64, hi: F64) -> tuple[tuple[slice, slice, slice], Coords] | None:
        sl = []
        for axis, arr in enumerate((self.xs, self.ys, self.zs)):
            i0 = int(np.searchsorted(arr, lo[axis], side="left"))
            i1 = int(np.searchsorted(arr, hi[axis], side="right"))
            if i1 <= i0:
                return None
            sl.append(slice(i0, i1))
        x = self.xs[sl[0]][:, None, None]
        y = self.ys[sl[1]][None, :, None]
        z = self.zs[sl[2]][None, None, :]
        return (sl[0], sl[1], sl[2]), (x, y, z)

    def add(self, s: Shape, k: float = 0.0) -> None:
        """Smooth union with ``s``."""
        got = self._block(s.lo - _reach(k), s.hi + _reach(k))
        if got is None:
            return
        sl, (x, y, z) = got
        self.values[sl] = smin(self.values[sl].astype(np.float64), s(x, y, z), k)

    def cut(self, s: Shape, k: float = 0.0) -> None:
        """Smooth subtraction of ``s``."""
        got = self._block(s.lo - _reach(k), s.hi + _reach(k))
        if got is None:
            return
        sl, (x, y, z) = got
        self.values[sl] = smax(self.values[sl].astype(np.float64), -s(x, y, z), k)

    def keep(self, s: Shape, k: float = 0.0) -> None:
        """Smooth intersection with ``s`` everywhere (``s`` must be negative where the result is kept)."""
        x = self.xs[:, None, None]
        y = self.ys[None, :, None]
        z = self.zs[None, None, :]
        self.values[...] = smax(self.values.astype(np.float64), s(x, y, z), k)


def axis_samples(knots: list[tuple[float, float]], end: float) -> F64:
    """Sample positions from ``knots[0][0]`` to ``end`` (inclusive) whose spacing varies smoothly: the step
    at position s is the piecewise-linear interpolation of the ``(position, step)`` knots. Gradual changes
    matter: an abrupt change of spacing shows as a shading seam after marching cubes and smoothing."""
    kp = np.array([k[0] for k in knots], dtype=np.float64)
    ks = np.array([k[1] for k in knots], dtype=np.float64)
    out = [float(kp[0])]
    while out[-1] < end:
        out.append(out[-1] + float(np.interp(out[-1], kp, ks)))
    # Stretch uniformly so the last sample lands exactly on ``end``.
    a = np.array(out, dtype=np.float64)
    res: F64 = kp[0] + (a - kp[0]) * (end - kp[0]) / (a[-1] - kp[0])
    return res


def index_to_world(verts_idx: F64, xs: F64, ys: F64, zs: F64) -> F64:
    """Map marching-cubes vertices in fractional index space (N, 3) to world coordinates (N, 3)."""
    out = np.empty_like(verts_idx, dtype=np.float64)
    for axis, arr in enumerate((xs, ys, zs)):
        out[:, axis] = np.interp(verts_idx[:, axis], np.arange(len(arr), dtype=np.float64), arr)
    return out
