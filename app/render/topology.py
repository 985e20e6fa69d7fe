"""Mesh topology for the GPU passes, in plain numpy: each vertex's triangles as fans (the normal pass),
and how many rows of a fixed-width texture an array of vertex data takes.

No GL here; :class:`~app.render.renderer.FaceRenderer` uploads what these return.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: Texture rows for vertex data read in shaders (positions, triangle corners); 4096 fits every GL 3.3.
TEXTURE_WIDTH = 4096


def texture_rows(n: int) -> int:
    """Rows of a TEXTURE_WIDTH-wide texture that hold ``n`` texels (at least one)."""
    return max(1, math.ceil(n / TEXTURE_WIDTH))


def fan_lists(faces: NDArray[np.integer], n_vertices: int) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """Each vertex's triangles as fans, for the normal pass.

    Returns ``adjacency`` (V, 2) int32 = (first entry, number of entries) per vertex and ``ring`` (E,)
    int32: for each vertex, its one-ring in winding order, fan after fan. Consecutive entries (a, b) of a
    fan are the other two corners of one triangle, so ``cross(p[a] - p[v], p[b] - p[v])`` is that
    triangle's area-weighted normal; -1 separates fans. A closed fan of k triangles takes k + 1 entries
    (its first vertex again at the end), so every neighbour is read about once, not twice as a list of
    triangles would. Vertices where the mesh is not a manifold (an edge used twice in the same direction,
    degenerate triangles) get one two-entry fan per triangle, which is always right.
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n = int(n_vertices)
    owner = f.reshape(-1)
    nb = np.roll(f, -1, axis=1).reshape(-1)  # the corner after the owner in winding order
    pc = np.roll(f, -2, axis=1).reshape(-1)  # and the one after that
    n_corners = len(owner)
    # 1. The triangle after corner i around its owner is the one whose `nb` is i's `pc`.
    key = owner * n + nb
    order = np.argsort(key, kind="stable")
    skey = key[order]
    bad = np.zeros(n, dtype=bool)
    same = np.flatnonzero(skey[1:] == skey[:-1])
    bad[owner[order[same]]] = True
    bad[owner[(owner == nb) | (owner == pc) | (nb == pc)]] = True
    qkey = owner * n + pc
    pos = np.clip(np.searchsorted(skey, qkey), 0, max(n_corners - 1, 0))
    found = skey[pos] == qkey if n_corners else np.zeros(0, dtype=bool)
    nxt = np.where(found, order[pos], -1)
    good = ~bad[owner]
    nxt[~good | (nxt >= 0) & ~good[np.maximum(nxt, 0)]] = -1
    # 2. Walk the fans: first the open ones (a corner nothing leads to), then what is left are closed fans.
    has_pred = np.zeros(n_corners, dtype=bool)
    has_pred[nxt[nxt >= 0]] = True
    fan_of = np.full(n_corners, -1, dtype=np.int64)
    rank = np.zeros(n_corners, dtype=np.int64)
    fan_start: list[NDArray[np.int64]] = []
    fan_len: list[NDArray[np.int64]] = []
    n_fans = 0

    def walk(starts: NDArray[np.int64]) -> None:
        nonlocal n_fans
        ids = np.arange(n_fans, n_fans + len(starts))
        n_fans += len(starts)
        length = np.zeros(len(starts), dtype=np.int64)
        cur, live = starts.copy(), np.arange(len(starts))
        step = 0
        while live.size:
            fan_of[cur] = ids[live]
            rank[cur] = step
            length[live] += 1
            step += 1
            cur = nxt[cur]
            keep = (cur >= 0) & (cur != starts[live])
            keep[keep] &= fan_of[cur[keep]] < 0
            cur, live = cur[keep], live[keep]
        fan_start.append(starts)
        fan_len.append(length)

    open_starts = np.flatnonzero(good & ~has_pred)
    if open_starts.size:
        walk(open_starts)
    while True:
        left = np.flatnonzero(good & (fan_of < 0))
        if left.size == 0:
            break
        # One start per vertex per round (a manifold vertex has one closed fan; more rounds otherwise).
        _, first = np.unique(owner[left], return_index=True)
        walk(left[first])
    # Non-manifold vertices: every triangle its own fan of one.
    lone = np.flatnonzero(~good)
    if lone.size:
        ids = np.arange(n_fans, n_fans + lone.size)
        n_fans += lone.size
        fan_of[lone] = ids
        fan_start.append(lone)
        fan_len.append(np.ones(lone.size, dtype=np.int64))
    starts = np.concatenate(fan_start) if fan_start else np.zeros(0, dtype=np.int64)
    lengths = np.concatenate(fan_len) if fan_len else np.zeros(0, dtype=np.int64)
    # 3. Lay the fans out vertex by vertex: [-1 before every fan but a vertex's first] b0, c0, c1, ...
    fan_owner = owner[starts]
    by_vertex = np.argsort(fan_owner, kind="stable")
    new_id = np.empty(n_fans, dtype=np.int64)
    new_id[by_vertex] = np.arange(n_fans)
    fo = fan_owner[by_vertex]
    fl = lengths[by_vertex]
    lead = np.ones(n_fans, dtype=np.int64)
    if n_fans:
        lead[0] = 0
        lead[1:] = fo[1:] == fo[:-1]
        lead[np.r_[True, fo[1:] != fo[:-1]]] = 0
    size = lead + fl + 1
    offset = np.concatenate([[0], np.cumsum(size)[:-1]]) if n_fans else np.zeros(0, dtype=np.int64)
    ring = np.full(int(size.sum()), -1, dtype=np.int64)
    ring[offset + lead] = nb[starts[by_vertex]]
    at = offset[new_id[fan_of]] + lead[new_id[fan_of]] + 1 + rank
    ring[at] = pc
    count = np.bincount(fo, weights=size, minlength=n).astype(np.int64)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    adjacency = np.stack([first, count], axis=1).astype(np.int32)
    return adjacency, ring.astype(np.int32)


__all__ = ["TEXTURE_WIDTH", "fan_lists", "texture_rows"]
