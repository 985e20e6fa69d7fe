"""Partial redraw: which pixels of the last picture a change of the face can have touched, and which
triangles must be drawn again to repaint them. Plain numpy, no GL (:class:`~app.render.renderer.FaceRenderer`
draws with it).

Why: on a software rasteriser every triangle costs its vertex shading and every covered pixel its
fragment shading, and a teach drag or a slider moves a few square centimetres of the face. Repainting
only the rectangle those vertices moved through, with only the triangles that reach into it, makes the
studio's frame during such a gesture a fraction of a full redraw (docs/rendering.md gives the numbers).

What makes it exact. A vertex is *changed* when anything the drawing pass reads of it differs from the
last drawn frame: its position, normal, crease or wrinkle amplitudes (the CPU passes have them all in
memory). A pixel's colour can only change if a triangle with a changed corner covers it now or covered
it before, so the dirty rectangle is the union of those triangles' screen boxes at both frames, widened
by :data:`MARGIN` pixels (rounding of the projection). Inside it the picture is cleared and every drawn
triangle whose box reaches into it is drawn again, in the index buffer's order (blending and depth ties
come out as in a full draw); outside it nothing changed. tests/test_render_partial.py holds the result
against a full redraw bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .jit import kernels

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Rect = tuple[int, int, int, int]  # (x, y, w, h) in GL pixels, y from the bottom row

#: Pixels added on each side of the dirty rectangle: the projection here is float64, GL's float32 on the
#: vertices' float32 positions (a difference of about 1e-4 pixel), and a rasterised pixel's centre lies
#: inside its triangle's box; two pixels leave a wide margin for both.
MARGIN = 2
#: Above this fraction of the viewport a partial redraw saves too little for its bookkeeping: draw it all.
MAX_FRACTION = 0.6
#: A triangle counts as clearly facing away when twice its signed screen area is below -(a span² + b), span
#: the width plus the height of its box: GL's float32 projection differs from this one by ~1e-4 pixel, so
#: anything within a generous bound of edge-on is kept (and culled by GL or not, as in a full draw).
EDGE_ON = (1e-3, 1e-2)
#: Clip-space w below which a corner counts as at or behind the eye: the screen box is not bounded there.
MIN_W = 1e-6


@dataclass(frozen=True)
class Screen:
    """Every vertex projected at one frame: ``xy`` (V, 2) GL pixel coordinates (x from the left, y from
    the bottom) and ``front`` (V,) whether it lies in front of the eye."""

    xy: F64
    front: NDArray[np.bool_]


def project(p: F64, mvp: F64, size: tuple[int, int]) -> Screen:
    """Positions ``p`` (V, 3) through the view-projection ``mvp`` (4, 4) onto a viewport of ``size``
    (w, h) pixels, as GL's viewport transform places them."""
    w, h = size
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    # Column by column: a (V, 3) x (3, 3) product goes to BLAS, whose threads cost more than they save here.
    cw = x * mvp[3, 0] + y * mvp[3, 1] + z * mvp[3, 2] + mvp[3, 3]
    front = cw > MIN_W
    inv = np.where(front, 1.0 / np.where(front, cw, 1.0), 0.0)
    xy = np.empty((len(p), 2))
    for k, half in ((0, 0.5 * w), (1, 0.5 * h)):
        xy[:, k] = ((x * mvp[k, 0] + y * mvp[k, 1] + z * mvp[k, 2] + mvp[k, 3]) * inv + 1.0) * half
    return Screen(xy, front)


def changed_vertices(before: NDArray[np.float32] | None, after: NDArray[np.float32]) -> NDArray[np.bool_] | None:
    """(V,) the vertices whose drawn data (one row of float32 each, an even number of them) differ bit
    for bit between two frames; None when there is no earlier frame of the same shape (everything
    changed). Compared as 64-bit words, a few passes over the arrays instead of a reduction along rows."""
    if before is None or before.shape != after.shape:
        return None
    n = len(after)
    a = np.ascontiguousarray(before).reshape(n, -1).view(np.int64)
    b = np.ascontiguousarray(after).reshape(n, -1).view(np.int64)
    out: NDArray[np.bool_] = a[:, 0] != b[:, 0]
    for k in range(1, a.shape[1]):
        out |= a[:, k] != b[:, k]
    return out


def dirty_rect(corners: I64, changed: NDArray[np.bool_], old: Screen, new: Screen,
               size: tuple[int, int], *, numpy: bool = False) -> Rect | None | str:
    """The rectangle to repaint for the drawn triangles ``corners`` (T, 3, vertex ids) when ``changed``
    (V,) vertices moved from ``old`` to ``new``: (x, y, w, h) clipped to the viewport, None when no
    pixel can have changed, or "all" when the whole picture must be drawn again (a changed triangle at
    or behind the eye, or a rectangle over :data:`MAX_FRACTION` of the viewport). Compiled where numba
    is (:func:`_kernel`); ``numpy=True`` runs the reference."""
    w, h = size
    k = _kernel()
    if k is not None and not numpy:
        box = np.empty(4)
        got = k.changed_box(corners, changed, old.xy, new.xy, old.front, new.front, box)
        if got == 0:
            return None
        if got == 2:
            return "all"
        lo, hi = np.floor(box[:2]) - MARGIN, np.ceil(box[2:]) + MARGIN
    else:
        hit = changed[corners[:, 0]] | changed[corners[:, 1]] | changed[corners[:, 2]]
        if not hit.any():
            return None
        touched = np.zeros(len(changed), dtype=bool)
        touched[corners[hit]] = True
        c = np.flatnonzero(touched)
        if not (old.front[c].all() and new.front[c].all()):
            return "all"
        both = np.concatenate([old.xy[c], new.xy[c]])
        lo = np.floor(both.min(axis=0)) - MARGIN
        hi = np.ceil(both.max(axis=0)) + MARGIN
    x0, y0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
    x1, y1 = min(int(hi[0]), w), min(int(hi[1]), h)
    if x1 <= x0 or y1 <= y0:
        return None  # moved entirely off screen
    if (x1 - x0) * (y1 - y0) > MAX_FRACTION * w * h:
        return "all"
    return (x0, y0, x1 - x0, y1 - y0)


def triangles_in(corners: I64, screen: Screen, rect: Rect, *, cull_back: bool = False, numpy: bool = False) -> I64:
    """The positions (in ``corners``' order) of the triangles whose screen box reaches into ``rect``:
    every triangle that can cover a pixel there. A triangle with a corner at or behind the eye is always
    kept (its box is unbounded). ``cull_back``: also leave out the triangles GL's back-face culling
    (counter-clockwise front faces) discards, those clearly clockwise on screen; a triangle within
    rounding of edge-on is kept, and culled by GL or not as in a full draw. Compiled where numba is
    (:func:`_kernel`); ``numpy=True`` runs the reference."""
    x, y, w, h = rect
    m = MARGIN
    k = _kernel()
    if k is not None and not numpy:
        keep = np.empty(len(corners), dtype=np.bool_)
        k.reach(corners, screen.xy, screen.front, float(x - m), float(y - m), float(x + w + m), float(y + h + m),
                cull_back, EDGE_ON[0], EDGE_ON[1], keep)
        return np.flatnonzero(keep).astype(np.int64)
    xs, ys = screen.xy[:, 0], screen.xy[:, 1]
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    xa, xb, xc = xs[a], xs[b], xs[c]
    ya, yb, yc = ys[a], ys[b], ys[c]
    lx, hx = np.minimum(np.minimum(xa, xb), xc), np.maximum(np.maximum(xa, xb), xc)
    ly, hy = np.minimum(np.minimum(ya, yb), yc), np.maximum(np.maximum(ya, yb), yc)
    inside = (hx >= x - m) & (lx <= x + w + m) & (hy >= y - m) & (ly <= y + h + m)
    if cull_back:
        area2 = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)  # twice the signed area, > 0 counter-clockwise
        span = (hx - lx) + (hy - ly)
        inside &= area2 >= -(EDGE_ON[0] * span * span + EDGE_ON[1])
    front = screen.front
    inside |= ~(front[a] & front[b] & front[c])
    out: I64 = np.flatnonzero(inside).astype(np.int64)
    return out


def _kernel() -> Any:
    """The compiled walks (:mod:`app.render._partial_kernel`), or None without numba (the numpy code here
    runs, the same tests)."""
    return kernels("_partial_kernel")


__all__ = ["EDGE_ON", "MARGIN", "MAX_FRACTION", "Rect", "Screen", "changed_vertices", "dirty_rect", "project",
           "triangles_in"]
