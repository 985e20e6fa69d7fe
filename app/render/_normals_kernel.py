"""The normal pass's walk over each vertex's fans (``shaders/normals.vert``) compiled with numba, for the
renderer's CPU passes (:mod:`app.render.cpu_passes`, whose ``RingNormals.numpy`` is its reference)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, nogil=True)
def walk(p, adj, ring, out):
    """(V, 4) float32 ``out``: unit normal and crease per vertex of positions ``p`` (V, 3), from the fans
    ``adj`` (V, 2) and ``ring`` (E,) of app.render.topology.fan_lists, as normals.vert computes them, but
    for one case: a vertex whose triangles cancel (their sum below 1e-9 of their areas' sum), where the
    shader normalises rounding noise, gets zeros here, as a vertex without triangles does in both."""
    for v in range(adj.shape[0]):
        _vertex(v, p, adj, ring, out)


@njit(cache=True, nogil=True)
def walk_some(p, adj, ring, out, verts):
    """:func:`walk` for the vertices ``verts`` alone; the other rows of ``out`` are left as they are."""
    for k in range(verts.shape[0]):
        _vertex(verts[k], p, adj, ring, out)


@njit(cache=True, nogil=True)
def one_ring(corners, moved, out):
    """``out[v]``: whether vertex v shares a triangle of ``corners`` (T, 3) with a ``moved`` vertex (or is
    one): the vertices whose fan, and so whose normal and crease, can have changed."""
    for t in range(corners.shape[0]):
        a, b, c = corners[t, 0], corners[t, 1], corners[t, 2]
        if moved[a] or moved[b] or moved[c]:
            out[a] = out[b] = out[c] = True


@njit(cache=True, nogil=True, inline="always")
def _vertex(v, p, adj, ring, out):
    n0 = n1 = n2 = 0.0
    t0 = t1 = t2 = 0.0
    ring_len = 0.0
    area = 0.0
    have_prev = False
    a0 = a1 = a2 = 0.0
    for e in range(adj[v, 0], adj[v, 0] + adj[v, 1]):
        u = ring[e]
        if u < 0:
            have_prev = False
            continue
        b0, b1, b2 = p[u, 0] - p[v, 0], p[u, 1] - p[v, 1], p[u, 2] - p[v, 2]
        if have_prev:
            c0 = a1 * b2 - a2 * b1
            c1 = a2 * b0 - a0 * b2
            c2 = a0 * b1 - a1 * b0
            n0 += c0
            n1 += c1
            n2 += c2
            area += math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            t0 += b0
            t1 += b1
            t2 += b2
            ring_len += math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        a0, a1, a2 = b0, b1, b2
        have_prev = True
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if norm > 1e-9 * area and norm > 0.0:
        n0, n1, n2 = n0 / norm, n1 / norm, n2 / norm
        out[v, 0], out[v, 1], out[v, 2] = n0, n1, n2
        out[v, 3] = (t0 * n0 + t1 * n1 + t2 * n2) / ring_len if ring_len > 0.0 else 0.0
    else:
        out[v, 0] = out[v, 1] = out[v, 2] = out[v, 3] = 0.0
