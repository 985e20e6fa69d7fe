"""Mesh helpers for the generated head: symmetric marching cubes, welding, smoothing, topology checks.

Symmetry is built in rather than hoped for (TECH_NOTES, head generation): marching cubes runs on the
x >= 0 half of the grid only, the half is mirrored with its winding reversed, and the two are welded along
the x = 0 seam, whose vertices marching cubes puts exactly on x = 0. The mirror map (each vertex's mirror
image) falls out of the construction and every later step keeps it exact.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .sdf import Grid, index_to_world

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_FLIP = np.array([-1.0, 1.0, 1.0])


def march_half(grid: Grid) -> tuple[F64, I64, I64]:
    """Polygonise the zero level of a half grid (``grid.xs[0] == 0``) and mirror it into a closed mesh.

    Returns positions (V, 3), faces (F, 3) wound counter-clockwise seen from outside (negative values are
    inside), and ``mirror`` (V,): the index of each vertex's mirror image.
    """
    from skimage.measure import marching_cubes

    assert grid.xs[0] == 0.0, "the half grid must start at x = 0"
    vals = grid.values.copy()
    vals[vals == 0.0] = 1e-9  # a sample exactly on the surface makes degenerate triangles
    # The x = 0 plane must be open so the seam is a boundary: pad with nothing on that side.
    vi, fi, _, _ = marching_cubes(vals, level=0.0, allow_degenerate=False)  # type: ignore[no-untyped-call]
    pos = index_to_world(vi.astype(np.float64), grid.xs, grid.ys, grid.zs)
    fi = fi.astype(np.int64)
    on_seam = vi[:, 0] == 0.0
    pos[on_seam, 0] = 0.0
    n = len(pos)
    # Mirror: seam vertices map to themselves, the others get a new copy.
    off = np.cumsum(~on_seam) - 1 + n
    mirror_of = np.where(on_seam, np.arange(n), off)
    mpos = pos[~on_seam] * _FLIP
    mfaces = mirror_of[fi][:, ::-1]
    allpos = np.vstack([pos, mpos])
    faces = np.vstack([fi, mfaces])
    mirror = np.concatenate([mirror_of, np.flatnonzero(~on_seam)])
    faces = orient_outward(allpos, faces)
    return allpos, faces, mirror


def mirror_part(pos: F64, faces: I64) -> tuple[F64, I64]:
    """The mirror image (x -> -x) of a part with its winding reversed so it still faces outward."""
    return pos * _FLIP, faces[:, ::-1].copy()


def signed_volume(pos: F64, faces: I64) -> float:
    v0, v1, v2 = pos[faces[:, 0]], pos[faces[:, 1]], pos[faces[:, 2]]
    return float(np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0)


def orient_outward(pos: F64, faces: I64) -> I64:
    """Flip every face if the closed mesh has negative signed volume (marching cubes' winding depends on
    the sign convention of the field)."""
    return faces[:, ::-1].copy() if signed_volume(pos, faces) < 0 else faces


def components(n: int, faces: I64) -> I64:
    """Connected-component label of each vertex (V,) through shared faces."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    i = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    j = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    adj = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    _, lab = connected_components(adj, directed=False)
    return np.asarray(lab, dtype=np.int64)


def compact(pos: F64, faces: I64, keep: NDArray[np.bool_], *extra: NDArray[np.generic]
            ) -> tuple[F64, I64, I64, list[NDArray[np.generic]]]:
    """Keep the vertices ``keep`` (V,) and the faces all of whose vertices are kept.

    Returns the new positions, faces, the old-to-new index map (-1 for dropped) and ``extra`` per-vertex
    arrays restricted to the kept vertices.
    """
    remap = np.full(len(pos), -1, dtype=np.int64)
    remap[keep] = np.arange(int(keep.sum()))
    f = faces[keep[faces].all(axis=1)]
    return pos[keep], remap[f], remap, [e[keep] for e in extra]


def keep_largest(pos: F64, faces: I64, mirror: I64) -> tuple[F64, I64, I64]:
    """Drop every connected component but the largest (stray islands marching cubes finds in thin spots).

    The largest component is mirror-symmetric when the mesh is, so the mirror map survives the compaction.
    """
    lab = components(len(pos), faces)
    big = np.argmax(np.bincount(lab))
    keep = lab == big
    newpos, newfaces, remap, _ = compact(pos, faces, keep)
    newmirror = remap[mirror[keep]]
    assert (newmirror >= 0).all()
    return newpos, newfaces, newmirror


def edges_unique(faces: I64) -> tuple[I64, I64]:
    """Unique undirected edges (E, 2) and how many faces use each (E,)."""
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    return uniq, counts


def genus(n_vertices_used: int, faces: I64) -> tuple[int, bool]:
    """(genus, closed) of a connected closed triangle mesh from its Euler characteristic V - E + F = 2 - 2g;
    ``closed`` is True when every edge has exactly two faces."""
    edges, counts = edges_unique(faces)
    chi = n_vertices_used - len(edges) + len(faces)
    return (2 - chi) // 2, bool((counts == 2).all())


def umbrella(n: int, faces: I64) -> object:
    """Row-normalised adjacency (V, V) sparse: neighbour averaging for Laplacian smoothing."""
    from scipy.sparse import coo_matrix, diags

    i = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2], faces[:, 1], faces[:, 2], faces[:, 0]])
    j = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0], faces[:, 0], faces[:, 1], faces[:, 2]])
    a = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    a.data[:] = 1.0  # an edge shared by two faces counts once
    deg = np.asarray(a.sum(axis=1)).ravel()
    return diags(1.0 / np.maximum(deg, 1.0)) @ a


def taubin(pos: F64, faces: I64, mirror: I64, iterations: int = 6, lam: float = 0.5, mu: float = -0.53,
           weight: F64 | None = None) -> F64:
    """Taubin (lambda|mu) smoothing that keeps the mesh's mirror symmetry exact.

    Summation order makes a plain pass drift off symmetric by rounding; re-averaging with the mirror image
    after every pass puts it back exactly (TECH_NOTES). ``weight`` (V,) in [0, 1] scales the step per vertex
    (0 pins a vertex: creases that should stay sharp).
    """
    avg = umbrella(len(pos), faces)
    w = np.ones(len(pos)) if weight is None else weight
    p = pos.copy()
    for _ in range(iterations):
        for f in (lam, mu):
            p = p + (f * w)[:, None] * (avg @ p - p)  # type: ignore[operator]
            p = 0.5 * (p + p[mirror] * _FLIP)
    return p
