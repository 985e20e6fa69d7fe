"""An interactive level of detail: a proxy of a face with far fewer vertices, for live gestures.

While the animator drags a slider or a feature point (or plays back), the studio deforms and draws a
proxy of the head instead of the full mesh, and goes back to the full mesh when the gesture ends. The
proxy is a SUBSET of the original vertices (vertex-clustering decimation that keeps one original vertex
per cell and remaps the triangles onto the kept ones), so the proxy :class:`~facecore.face.Face` is the
full rig restricted to those vertices: muscles, sphincters and axes are geometry and stay as they are,
per-vertex weights and masks are indexed. Each proxy vertex therefore deforms exactly like the same vertex
of the full mesh, on the CPU (:func:`facecore.deform.deform`) and in the GPU shader alike, with the same
packing.

How the clusters are made, and why (:func:`build_proxy`):

1. Parts never share a cluster (skin, lips, lids, teeth, ...), so eyes, teeth, lids and lips stay
   separate meshes. Thin or small parts that carry expression (lids, lips, brows, iris, pupil) get finer
   cells than the skin (:data:`PART_SCALE`); the mouth interior and the teeth, mostly hidden, coarser.
2. Clusters are split by the direction of the rest normal (six axis cones), so the two sides of a thin
   sheet (a lid's outer and inner surface, the lip's skin and its inner side) are never merged into one
   vertex: the sheet keeps its thickness instead of collapsing into a fold.
3. Clusters are split by how their vertices move: the jaw, lid, eye, tongue and head weights in bins
   (:func:`motion_weights`). The upper and lower lip (and lid) lie within a cell of each other across the
   closed slit but move apart; merging them would stretch triangles across the mouth and the lid opening.
   With the bins the slit stays a slit, the mouth still parts and the lid margin still meets its partner
   when it closes (1-3 are :func:`group_keys`).
4. Every feature point (``face.landmarks``) is kept, so the proxy has every landmark exactly.
5. Seeds: a grid per group at the part's scale (:func:`cell_keys`), its cell size bisected until there
   are about ``target`` cells; per cell the member nearest the members' mean (:func:`representatives`).
6. Lloyd relaxation (:func:`relax`): every vertex joins its nearest seed of its own group, seeds move to
   their cluster's most central member, twice more. Compact, evenly sized clusters make well-shaped
   triangles (grid cells cut the surface at random and leave slivers that shade badly).
7. The seeds are the kept vertices (original ones, never new positions); triangles are remapped onto them
   through the clusters, and those with a repeated corner, zero area, or a duplicate of another triangle
   are dropped (:func:`remap_triangles`), as are those that would join corners whose rigid-motion weights
   differ across an opening where the full mesh's triangle does not (:func:`_without_new_bridges`); a kept
   vertex no triangle uses then joins its nearest neighbour's cluster (:func:`_drop_orphans`).

The build is a few array passes and k-d tree queries (under a second for the 76k-vertex head) and is
cached per face (:func:`proxy_for`). A renderer drawing the proxy should scale any curvature it measures
over one-ring edges by :attr:`Proxy.edge_scale`, the proxy's edges being that much longer.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .deform import vertex_normals
from .face import PARTS, Face
from .kinematics import rigid_chain
from .rig import Eye, Head, Hinge, Jaw, Rig

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Cell size of a part relative to the skin's. Lids, lips and brows carry expression in a few millimetres;
#: the iris and pupil are small; the teeth, gums and mouth cavity are mostly hidden behind the lips.
PART_SCALE: dict[str, float] = {
    "skin": 1.0, "lips": 0.55, "lids": 0.55, "brows": 0.7, "iris": 0.6, "pupil": 0.6, "sclera": 0.9,
    "eye_l": 0.8, "eye_r": 0.8, "tongue": 1.2, "mouth": 1.5, "gums": 1.5, "upper_teeth": 1.4,
    "lower_teeth": 1.4, "eyelashes": 0.3,  # lashes: clumps a millimetre apart, each with its own lid weight
}
#: Width of a motion-weight bin (step 3 of the module docstring): vertices whose jaw / lid / eye / tongue
#: / head weights differ by more than about this never share a cluster.
WEIGHT_BIN = 0.25
#: The default proxy size (vertices): about a quarter of the built-in head, which still reads as the same
#: face in the viewport (the studio's ViewSettings.lod_vertices).
DEFAULT_TARGET = 20000


@dataclass(eq=False)
class Proxy:
    """A face's level-of-detail proxy.

    face : the proxy :class:`Face` (the full rig restricted to the kept vertices)
    vertices : (K,) int64, the full-mesh index of each proxy vertex, ascending: proxy vertex k is full
        vertex ``vertices[k]`` and deforms exactly like it
    cluster : (V,) int64, for each full-mesh vertex the proxy vertex that stands for it
    edge_scale : median edge length of the proxy over the full mesh's (skin edges where labelled): what a
        per-vertex curvature measure taken over one-ring edges (the renderer's crease term) grows by
    """

    face: Face
    vertices: I64
    cluster: I64
    edge_scale: float = 1.0

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)


# ------------------------------------------------------------------------------------------ clustering


def motion_weights(rig: Rig) -> F64:
    """(V, k) the per-vertex weights of the rig's rigid motions (jaw, lids, eyes, tongue, head, the stages
    of :func:`facecore.kinematics.rigid_chain`): what makes two nearby vertices move differently without
    any muscle."""
    chain = rigid_chain(rig)
    if not chain.stages:
        return np.zeros((rig.n_vertices, 0))
    return np.stack([chain.weights(st) for st in chain.stages], axis=1)


def group_keys(face: Face, *, normals: F64 | None = None, weights: F64 | None = None) -> I64:
    """(V,) int64 group per vertex: the part, the normal cone and the motion-weight bins (steps 1-3 of
    the module docstring). Vertices of different groups never share a cluster."""
    n = face.n_vertices
    assert face.labels is not None
    labels = np.asarray(face.labels, dtype=np.int64)
    nrm = vertex_normals(face.rest, face.faces) if normals is None else normals
    w = motion_weights(face.rig) if weights is None else weights
    axis = np.argmax(np.abs(nrm), axis=1)
    cone = axis * 2 + (nrm[np.arange(n), axis] > 0).astype(np.int64)
    wbin = np.floor(np.clip(w, -4.0, 4.0) / WEIGHT_BIN + 0.5).astype(np.int64) + 32
    _, ids = np.unique(np.column_stack([labels, cone, wbin]), axis=0, return_inverse=True)
    return np.asarray(ids, dtype=np.int64).ravel()


def cell_keys(face: Face, cell: float, groups: I64 | None = None) -> I64:
    """(V,) int64 cell id per vertex for base cell size ``cell`` (metres): a grid per part at the part's
    scale (:data:`PART_SCALE`) within each :func:`group_keys` group, every feature point a cell of its
    own (steps 4-5). Ids are dense (0..n-1) and deterministic (ordered by the cell's key)."""
    if cell <= 0:
        raise ValueError(f"cell size must be positive, got {cell}")
    rest = face.rest
    n = face.n_vertices
    assert face.labels is not None
    g = group_keys(face) if groups is None else groups
    scale = np.array([PART_SCALE.get(p, 1.0) for p in PARTS] + [1.0], dtype=np.float64)
    size = cell * scale[np.clip(np.asarray(face.labels, dtype=np.int64), 0, len(PARTS))]
    ijk = np.floor((rest - rest.min(axis=0)) / size[:, None]).astype(np.int64)
    solo = np.zeros(n, dtype=np.int64)
    for k, vi in enumerate(sorted(face.landmarks.values())):
        solo[vi] = k + 1
    _, ids = np.unique(np.column_stack([g, ijk, solo]), axis=0, return_inverse=True)
    return np.asarray(ids, dtype=np.int64).ravel()


def representatives(rest: F64, ids: I64, landmarks: dict[str, int] | None = None,
                    n_clusters: int | None = None) -> I64:
    """(n_clusters,) int64: per cluster the member vertex nearest the members' mean (step 5), or its
    feature point (given ``landmarks``, each alone in its cluster); -1 for a cluster without members.
    Ties go to the lower vertex index."""
    n_c = (int(ids.max()) + 1 if len(ids) else 0) if n_clusters is None else int(n_clusters)
    count = np.bincount(ids, minlength=n_c).astype(np.float64)
    sums: F64 = np.stack([np.bincount(ids, weights=rest[:, a], minlength=n_c) for a in range(3)], axis=1)
    mean = sums / np.maximum(count, 1.0)[:, None]
    d = np.linalg.norm(rest - mean[ids], axis=1)
    # Sort by (cluster, distance, index) and take the first of each cluster.
    order = np.lexsort((np.arange(len(ids)), d, ids))
    first = np.r_[True, ids[order][1:] != ids[order][:-1]]
    rep = np.full(n_c, -1, dtype=np.int64)
    rep[ids[order][first]] = order[first]
    if landmarks:
        for vi in landmarks.values():
            rep[ids[vi]] = vi
    return rep


def relax(rest: F64, groups: I64, seeds: I64, fixed: I64, iterations: int = 3) -> tuple[I64, I64]:
    """Lloyd relaxation of clusters over the original vertices (step 6): every vertex joins its nearest
    seed of its own group, each seed moves to the member nearest its cluster's mean, and again. The
    clusters become compact, evenly sized regions, so the remapped triangles are well shaped and the
    surface shades smoothly (grid cells cut the surface at random and leave slivers). ``fixed`` seeds
    (feature points) stay. Returns (seeds (n,) ascending, cluster of each vertex (V,) indexing seeds)."""
    from scipy.spatial import cKDTree

    # The group as a fourth coordinate, far apart: a vertex's nearest seed is always one of its group.
    far = 4.0 * (float(np.ptp(rest, axis=0).max()) + 1.0)
    pts = np.column_stack([rest, groups.astype(np.float64) * far])
    fixed_set = np.unique(np.asarray(fixed, dtype=np.int64))
    seeds = np.unique(np.asarray(seeds, dtype=np.int64))
    ids = np.zeros(len(rest), dtype=np.int64)
    for it in range(iterations + 1):
        _, got = cKDTree(pts[seeds]).query(pts)
        ids = np.asarray(got, dtype=np.int64)
        if it == iterations:
            break
        moved = representatives(rest, ids, n_clusters=len(seeds))
        keep_fixed = np.isin(seeds, fixed_set)
        # Two seeds may move onto one vertex: they merge (np.unique), and the next query re-partitions; a
        # seed left without members (a duplicate position) is dropped.
        nxt = np.where(keep_fixed, seeds, moved)
        seeds = np.unique(nxt[nxt >= 0])
    return seeds, ids


def remap_triangles(faces: I64, cluster: I64, rest_kept: F64, min_area: float = 0.0) -> I64:
    """Triangles (F, 3) of the full mesh onto proxy vertices through ``cluster`` (V,), without those with
    a repeated corner, with (rest) area <= ``min_area``, or repeating an earlier triangle (same corners in
    the same cyclic order). The survivors keep their order."""
    t = cluster[faces]
    ok = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])
    t = t[ok]
    p = rest_kept
    area2 = np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1)
    t = t[area2 > 2.0 * min_area]
    if len(t) == 0:
        empty: I64 = t.reshape(0, 3)
        return empty
    # Rotate each triangle so its smallest index comes first: equal rows are the same oriented triangle.
    r = np.argmin(t, axis=1)
    canon = np.stack([t[np.arange(len(t)), (r + k) % 3] for k in range(3)], axis=1)
    _, first = np.unique(canon, axis=0, return_index=True)
    out: I64 = t[np.sort(first)]
    return out


# ------------------------------------------------------------------------------------------ the proxy


def restrict_rig(rig: Rig, keep: I64) -> Rig:
    """The rig for the vertices ``keep`` (K,) of its mesh: every per-vertex array indexed, the geometry
    (muscles, sphincters, pivots, axes) as it is."""
    def h(x: Hinge) -> Hinge:
        return replace(x, weights=np.asarray(x.weights)[keep])

    jaw: Jaw | None = None if rig.jaw is None else replace(rig.jaw, hinge=h(rig.jaw.hinge))
    eyes: dict[str, Eye] = {k: replace(e, weights=np.asarray(e.weights)[keep]) for k, e in rig.eyes.items()}
    head: Head | None = None if rig.head is None else replace(rig.head, weights=np.asarray(rig.head.weights)[keep])
    return Rig(n_vertices=len(keep), muscles=dict(rig.muscles), sphincters=dict(rig.sphincters), jaw=jaw,
               eyelids={k: h(x) for k, x in rig.eyelids.items()}, eyes=eyes,
               tongue=None if rig.tongue is None else h(rig.tongue), head=head,
               masks={k: np.asarray(m)[keep] for k, m in rig.masks.items()}, secondary=rig.secondary)


#: A triangle whose corners' rigid-motion weights (jaw, lids, ...) differ by more than this stretches
#: across an opening as the part moves.
BRIDGE = 0.6


def _without_new_bridges(faces: I64, weights: F64, keep: I64, cluster: I64) -> I64:
    """The full mesh's triangles less those that, remapped onto the proxy, would join corners whose
    rigid-motion weights differ by more than :data:`BRIDGE` where the original triangle's corners do not.
    Near a lid's corner the weight changes within a few millimetres; a proxy triangle spanning that change
    is dragged across the opening when the lid closes, while leaving it out leaves a gap on the inside of the
    eye pocket that no view shows."""
    if weights.shape[1] == 0:
        return faces
    w_full = weights[faces]  # (F, 3, k)
    w_prox = weights[keep[cluster[faces]]]
    spread_full = (w_full.max(axis=1) - w_full.min(axis=1)).max(axis=1)
    spread_prox = (w_prox.max(axis=1) - w_prox.min(axis=1)).max(axis=1)
    out: I64 = faces[~((spread_prox > BRIDGE) & (spread_full <= BRIDGE))]
    return out


def _drop_orphans(faces: I64, rest: F64, groups: I64, keep: I64, cluster: I64, fixed: I64) -> tuple[I64, I64]:
    """Seeds that no remapped triangle uses (a cluster all of whose triangles collapse: a lone vertex in a
    thin spot of the surface) would be drawn as nothing: their members join the nearest seed of their own
    group that is used (feature points are always kept). Returns the new (keep, cluster)."""
    from scipy.spatial import cKDTree

    tris = remap_triangles(faces, cluster, rest[keep])
    used = np.zeros(len(keep), dtype=bool)
    used[tris.ravel()] = True
    used |= np.isin(keep, fixed)
    if used.all():
        return keep, cluster
    far = 4.0 * (float(np.ptp(rest, axis=0).max()) + 1.0)
    pts = np.column_stack([rest, groups.astype(np.float64) * far])
    alive = np.flatnonzero(used)
    orphan_member = ~used[cluster]
    _, got = cKDTree(pts[keep[alive]]).query(pts[orphan_member])
    new_cluster = cluster.copy()
    new_cluster[orphan_member] = alive[np.asarray(got, dtype=np.int64)]
    # Re-index onto the surviving seeds (still ascending).
    index = np.full(len(keep), -1, dtype=np.int64)
    index[alive] = np.arange(len(alive))
    return keep[alive], index[new_cluster]


def build_proxy(face: Face, target: int = DEFAULT_TARGET, *, iterations: int = 14,
                relax_iterations: int = 3) -> Proxy:
    """A proxy of ``face`` with about ``target`` vertices (never more than the face has).

    The base cell size is bisected (on a log scale) until the cluster count is within 3 % of the target
    or ``iterations`` run out; the proxy is then made from the closest size found."""
    if target <= 0:
        raise ValueError(f"target must be a positive vertex count, got {target}")
    n = face.n_vertices
    rest = face.rest
    groups = group_keys(face)
    # 1. The cell size: edge length scale from the mesh, bisected on the cluster count.
    e = face.faces[:, :2]
    edge = float(np.median(np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1))) if len(e) else 1e-3
    if target >= n:
        keep = np.arange(n, dtype=np.int64)
        cluster = keep.copy()
    else:
        lo_c, hi_c = np.log(edge * 0.25), np.log(edge * 64.0)
        best: tuple[float, I64] | None = None
        for _ in range(iterations):
            mid = 0.5 * (lo_c + hi_c)
            cand = cell_keys(face, float(np.exp(mid)), groups)
            count = int(cand.max()) + 1
            err = abs(count - target) / target
            if best is None or err < best[0]:
                best = (err, cand)
            if err < 0.03:
                break
            if count > target:
                lo_c = mid
            else:
                hi_c = mid
        assert best is not None
        # 2. Seeds from the grid, relaxed into compact clusters; the seeds are the kept vertices.
        fixed = np.array(sorted(face.landmarks.values()), dtype=np.int64)
        seeds = representatives(rest, best[1], face.landmarks)
        keep, cluster = relax(rest, groups, seeds, fixed, iterations=relax_iterations)
    # 3. Triangles (none that would stretch across a lid or lip opening the full mesh does not: step 7),
    # the restricted rig, labels and landmarks.
    src = face.faces
    if len(keep) < n:
        weights = motion_weights(face.rig)
        for _ in range(2):
            src = _without_new_bridges(face.faces, weights, keep, cluster)
            keep, cluster = _drop_orphans(src, rest, groups, keep, cluster, fixed)
        src = _without_new_bridges(face.faces, weights, keep, cluster)
    proxy_of_vertex = np.full(n, -1, dtype=np.int64)
    proxy_of_vertex[keep] = np.arange(len(keep))
    tris = remap_triangles(src, cluster, rest[keep], min_area=1e-14 * face.height ** 2)
    assert face.labels is not None
    pf = Face(rest[keep], tris, restrict_rig(face.rig, keep),
              {k: int(proxy_of_vertex[v]) for k, v in face.landmarks.items()}, face.labels[keep],
              f"{face.name} (proxy)")
    # The skin's secondary motion is measured on a mesh; the proxy takes the full mesh's on its vertices.
    from .bulges import share_with_subset

    share_with_subset(face, pf, keep)
    return Proxy(pf, keep, cluster, median_edge(pf) / max(median_edge(face), 1e-300))


def median_edge(face: Face) -> float:
    """Median length (m) of the rest mesh's edges that start on skin (all edges if no vertex is skin)."""
    e = np.concatenate([face.faces[:, [0, 1]], face.faces[:, [1, 2]], face.faces[:, [2, 0]]])
    if len(e) == 0:
        return 0.0
    length = np.linalg.norm(face.rest[e[:, 0]] - face.rest[e[:, 1]], axis=1)
    assert face.labels is not None
    skin = face.labels[e[:, 0]] == 0
    return float(np.median(length[skin] if skin.any() else length))


_CACHE: weakref.WeakKeyDictionary[Face, dict[int, Proxy]] = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def proxy_for(face: Face, target: int = DEFAULT_TARGET) -> Proxy:
    """:func:`build_proxy`, built once per face and target and cached for as long as the face lives
    (safe to call from a worker thread)."""
    with _LOCK:
        got = _CACHE.get(face, {}).get(int(target))
    if got is not None:
        return got
    made = build_proxy(face, target)
    with _LOCK:
        return _CACHE.setdefault(face, {}).setdefault(int(target), made)


__all__ = ["DEFAULT_TARGET", "PART_SCALE", "Proxy", "build_proxy", "cell_keys", "motion_weights", "proxy_for",
           "group_keys", "median_edge", "relax", "remap_triangles", "representatives", "restrict_rig"]
