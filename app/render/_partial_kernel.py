"""The partial redraw's two walks over the drawn triangles (:mod:`app.render.partial`) compiled with numba:
each is a dozen numpy passes over every triangle's corners there (about 1.3 ms a frame for the proxy's
39k triangles), one loop here. The numpy functions in :mod:`app.render.partial` are their reference."""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def changed_box(corners, changed, old_xy, new_xy, old_front, new_front, box):
    """Over the triangles with a changed corner: the screen box of their corners at both frames into
    ``box`` (x0, y0, x1, y1). Returns 0 when there is no such triangle, 2 when one of their corners lies at
    or behind the eye at either frame, else 1."""
    hit = False
    x0 = y0 = 1e300
    x1 = y1 = -1e300
    for t in range(corners.shape[0]):
        a, b, c = corners[t, 0], corners[t, 1], corners[t, 2]
        if not (changed[a] or changed[b] or changed[c]):
            continue
        hit = True
        for v in (a, b, c):
            if not (old_front[v] and new_front[v]):
                return 2
            for xy in (old_xy, new_xy):
                x0 = min(x0, xy[v, 0])
                x1 = max(x1, xy[v, 0])
                y0 = min(y0, xy[v, 1])
                y1 = max(y1, xy[v, 1])
    box[0], box[1], box[2], box[3] = x0, y0, x1, y1
    return 1 if hit else 0


@njit(cache=True, nogil=True)
def reach(corners, xy, front, x0, y0, x1, y1, cull_back, edge_a, edge_b, out):
    """``out[t]``: whether triangle t's screen box reaches into [x0, x1] x [y0, y1] (the rectangle already
    widened by the margin), less the clearly clockwise ones when ``cull_back`` (twice the signed area below
    -(edge_a span² + edge_b): :data:`app.render.partial.EDGE_ON`), and always when a corner lies at or behind
    the eye: :func:`app.render.partial.triangles_in`'s test."""
    for t in range(corners.shape[0]):
        a, b, c = corners[t, 0], corners[t, 1], corners[t, 2]
        if not (front[a] and front[b] and front[c]):
            out[t] = True
            continue
        xa, xb, xc = xy[a, 0], xy[b, 0], xy[c, 0]
        ya, yb, yc = xy[a, 1], xy[b, 1], xy[c, 1]
        lx, hx = min(xa, xb, xc), max(xa, xb, xc)
        ly, hy = min(ya, yb, yc), max(ya, yb, yc)
        inside = hx >= x0 and lx <= x1 and hy >= y0 and ly <= y1
        if inside and cull_back:
            area2 = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
            span = (hx - lx) + (hy - ly)
            inside = area2 >= -(edge_a * span * span + edge_b)
        out[t] = inside
