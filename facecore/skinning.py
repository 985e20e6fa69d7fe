"""A skeleton with linear blend skinning (LBS) that stands in for the rig's rigid parts, for engines.

Engines, Blender and three.js animate a jaw, eyes and a head as joints of a skin: each vertex is a weighted
average of a few rigidly moved copies of itself. The rig does something else (SPEC.md section 2, steps
3-7): a vertex of weight w in a part turns by ``w * angle`` (and moves by ``w * translation``), so a
half-weighted cheek vertex travels along the arc. One joint per part with the rig's weights as skin
weights would put that vertex on the chord, ``r (1 - cos(angle / 2))`` off: 1 mm on the jaw at full
opening, over 10 mm on the neck at a 60 degree head turn.

So each part's weight range is **split**: part s gets N_s joints, joint k standing for the part's map at
weight k / N_s, and a vertex of weight w is skinned to the two joints around it, (1 - f) on k and f on
k + 1 with ``w N_s = k + f``. At the nodes the result is exact; between them the chord is shorter by
N_s² (the error bound is ``r (angle / N_s)² / 8``). N_s is the smallest that keeps every band vertex
within the tolerance at the corners of the part's control ranges (:func:`split_for`).

Parts nest (the head carries the jaw, the jaw the tongue) and a vertex can be in two bands at once
(the jaw sits in the neck's band), so a joint is a tuple of nodes, one per part: its map is the rig's
composed map at those weights, taken from :mod:`facecore.kinematics` itself (four points per joint pushed
through the chain), never re-derived. A vertex gets the product of its parts' two-joint blends, at most
four influences (the glTF core limit that three.js and most engines read); the rare vertex with more
keeps its four largest, renormalised (:attr:`Skeleton.clipped` counts them).

Shapes: V vertices, J joints, B states; maps ``(B, J, 3, 4)`` world affine maps (rotation | translation),
the skinning matrix of joint j at bind pose identity.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
from numpy.typing import NDArray

from .controls import HI, LO
from .kinematics import Chain, Stage, apply, make_stage

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

__all__ = ["ORDER", "Skeleton", "build_skeleton", "joint_maps", "skin", "split_for"]

#: Root-most first: the order a joint's nodes are read in for its parent and its name (the head carries
#: everything, the jaw the tongue).
ORDER = ("head", "jaw", "tongue", "eyelid_l", "eyelid_r", "eye_l", "eye_r")
MAX_INFLUENCES = 4
MAX_SPLIT = 16


@dataclass(frozen=True)
class Skeleton:
    """Joints standing in for a chain's stages, and every vertex's skin.

    ``stages`` are the chain's stage names (chain order), ``splits`` (S,) their N_s; joint j is
    ``nodes[j]`` (S,) node per stage (0: the stage does not move it), named ``names[j]``, child of
    ``parents[j]`` (-1: the root, joint 0, which moves nothing), drawn at ``pivots[j]`` (the pivot of its
    last part at rest). ``joints`` / ``weights`` (V, 4): a vertex's influences, weights summing to 1
    (unused slots weight 0 on joint 0). ``clipped``: vertices that had more than four influences.
    """

    stages: tuple[str, ...]
    splits: tuple[int, ...]
    nodes: I64
    names: tuple[str, ...]
    parents: I64
    pivots: F64
    joints: I64
    weights: F64
    clipped: int = 0

    @property
    def n_joints(self) -> int:
        return len(self.names)


def _stage_pivot(st: Stage) -> F64:
    rot = [m for m in st.motions if m.kind == "rotate"]
    return np.asarray(rot[0].pivot if rot else np.zeros(3), dtype=np.float64)


def _corners(st: Stage) -> F64:
    """(2^m, 39) states with the stage's m controls at every combination of their range's ends."""
    ctrl = sorted(set(st.controls))
    out = []
    for ends in product(*[(LO[c], HI[c]) for c in ctrl]):
        r = np.zeros(len(LO))
        r[ctrl] = ends
        out.append(r)
    return np.array(out)


def _maps_at(stages: tuple[Stage, ...], node_w: F64, pivots: F64, r: F64) -> F64:
    """(B, J, 3, 4) the chain's composed affine map for joints with per-stage weights ``node_w`` (J, S),
    from four points per joint (its pivot and the pivot plus each unit axis) pushed through the chain."""
    j = len(node_w)
    pts = np.repeat(pivots, 4, axis=0) + np.tile(np.vstack([np.zeros(3), np.eye(3)]), (j, 1))
    chain = Chain(4 * j, tuple(make_stage(st.name, st.motions, np.repeat(node_w[:, s], 4), st.rides_jaw)
                              for s, st in enumerate(stages)))
    q = apply(chain, pts, np.atleast_2d(r)).reshape(len(np.atleast_2d(r)), j, 4, 3)
    m = np.swapaxes(q[:, :, 1:] - q[:, :, :1], 2, 3)  # columns: images of the unit axes
    t = q[:, :, 0] - np.einsum("bjik,jk->bji", m, pivots)
    out: F64 = np.concatenate([m, t[..., None]], axis=3)
    return out


def split_for(stage: Stage, x: F64, w: F64, tol: float) -> tuple[int, float]:
    """(N, error): the fewest joints for ``stage`` whose skin keeps each of its band vertices (rest positions
    ``x`` (k, 3), weights ``w`` (k,)) within ``tol`` metres of the rig at every corner of the stage's
    control ranges (the stage alone), and that largest error; ``MAX_SPLIT`` joints if none does."""
    if len(x) == 0:
        return 1, 0.0
    states = _corners(stage)
    single = Chain(len(x), (make_stage(stage.name, stage.motions, w, stage.rides_jaw),))
    truth = apply(single, x, states)  # (C, k, 3)
    pivot = _stage_pivot(stage)
    err = np.inf
    n = 1
    while n <= MAX_SPLIT:
        # nodes k0 .. k1 at weights k / n: a band may reach past 1 (a lid margin that overshoots) or below 0
        u = w * n
        k0, k1 = min(0, int(np.floor(u.min()))), max(n, int(np.ceil(u.max())))
        node_w = (np.arange(k0, k1 + 1) / n)[:, None]
        maps = _maps_at((stage,), node_w, np.repeat(pivot[None], len(node_w), axis=0), states)  # (C, nodes, 3, 4)
        lo = np.minimum(np.floor(u).astype(np.int64), k1 - 1)
        f = (u - lo)[None, :, None]
        xh = np.concatenate([x, np.ones((len(x), 1))], axis=1)
        a = np.einsum("cvij,vj->cvi", maps[:, lo - k0], xh)
        b = np.einsum("cvij,vj->cvi", maps[:, lo + 1 - k0], xh)
        err = float(np.max(np.linalg.norm((1 - f) * a + f * b - truth, axis=2)))
        if err <= tol:
            return n, err
        # The chord error falls as 1 / N²: jump to the N that estimate asks for, then step by one.
        n = max(n + 1, min(MAX_SPLIT, int(np.ceil(n * np.sqrt(err / tol)))) if n == 1 else n + 1)
    return MAX_SPLIT, err


def build_skeleton(chain: Chain, rest: F64, tol: float) -> Skeleton:
    """The skeleton and skin for ``chain`` over vertices at ``rest`` (V, 3): each stage split so that its
    band stays within ``tol`` metres of the rig (:func:`split_for`), the joints every vertex needs and
    their ancestors."""
    stages = chain.stages
    s_n = len(stages)
    w_all = np.stack([chain.weights(st) for st in stages], axis=1) if s_n else np.zeros((chain.n, 0))
    splits = tuple(split_for(st, rest[st.part], st.part_w, tol)[0] for st in stages)
    n_arr = np.array(splits, dtype=np.float64)

    # Per vertex and stage: the node below (lo) and above (lo + 1) its weight and the fraction between.
    u = w_all * n_arr[None, :]
    lo = np.floor(u + 1e-12).astype(np.int64)  # a weight of exactly k / N is node k alone
    frac = u - lo
    frac[frac < 1e-12] = 0.0
    partial = frac > 0
    # Every vertex's influences: the product of its partial stages' two-node blends.
    verts, tuples, wts = [], [], []
    n_part = partial.sum(axis=1)
    for k in range(int(n_part.max(initial=0)) + 1):
        vs = np.flatnonzero(n_part == k)
        if vs.size == 0:
            continue
        for bits in product((0, 1), repeat=k):
            nodes = lo[vs].copy()
            wt = np.ones(len(vs))
            if k:
                # the k partial stages of each vertex, in stage order
                pidx = np.argsort(~partial[vs], axis=1, kind="stable")[:, :k]
                for i, bit in enumerate(bits):
                    sidx = pidx[:, i]
                    fr = frac[vs, sidx]
                    nodes[np.arange(len(vs)), sidx] += bit
                    wt *= fr if bit else 1.0 - fr
            keep = wt > 1e-9
            verts.append(vs[keep])
            tuples.append(nodes[keep])
            wts.append(wt[keep])
    v_all = np.concatenate(verts) if verts else np.zeros(0, np.int64)
    t_all = np.concatenate(tuples) if tuples else np.zeros((0, s_n), np.int64)
    w_cat = np.concatenate(wts) if wts else np.zeros(0)

    # Joints: the tuples used, their ancestors (step the last part in ORDER that is not at node 0 one node
    # toward 0), and the root (all zeros).
    rank = [ORDER.index(st.name) if st.name in ORDER else len(ORDER) + i for i, st in enumerate(stages)]
    order = np.argsort(rank, kind="stable")  # stage indices root-most first

    def parent_of(t: tuple[int, ...]) -> tuple[int, ...]:
        for s in order[::-1]:
            if t[s] != 0:
                p = list(t)
                p[s] -= int(np.sign(t[s]))
                return tuple(p)
        raise ValueError("the root has no parent")

    known: set[tuple[int, ...]] = {tuple(int(x) for x in t) for t in np.unique(t_all, axis=0)} if len(t_all) \
        else set()
    root = (0,) * s_n
    known.add(root)
    todo = list(known)
    while todo:
        t = todo.pop()
        if t == root:
            continue
        p = parent_of(t)
        if p not in known:
            known.add(p)
            todo.append(p)

    def depth(t: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(t[s] for s in order)

    joint_list = sorted(known, key=lambda t: (sum(abs(x) for x in t), depth(t)))  # parents before children
    index = {t: i for i, t in enumerate(joint_list)}
    parents = np.array([-1 if t == root else index[parent_of(t)] for t in joint_list], dtype=np.int64)
    names = _names(joint_list, stages, splits, order)
    pivots = np.zeros((len(joint_list), 3))
    for i, t in enumerate(joint_list):
        last = [s for s in order if t[s] != 0]
        if last:
            pivots[i] = _stage_pivot(stages[last[-1]])

    # Skin: the four largest influences per vertex, renormalised.
    jid = np.array([index[tuple(int(x) for x in t)] for t in t_all], dtype=np.int64) if len(t_all) \
        else np.zeros(0, np.int64)
    srt = np.lexsort((-w_cat, v_all))
    v_s, j_s, w_s = v_all[srt], jid[srt], w_cat[srt]
    start = np.searchsorted(v_s, np.arange(chain.n))
    rank_in = np.arange(len(v_s)) - start[v_s]
    keep = rank_in < MAX_INFLUENCES
    joints = np.zeros((chain.n, MAX_INFLUENCES), dtype=np.int64)
    weights = np.zeros((chain.n, MAX_INFLUENCES))
    joints[v_s[keep], rank_in[keep]] = j_s[keep]
    weights[v_s[keep], rank_in[keep]] = w_s[keep]
    counts = np.bincount(v_s, minlength=chain.n)
    clipped = int(np.sum(counts > MAX_INFLUENCES))
    total = weights.sum(axis=1)
    none = total <= 0  # a vertex no stage moves: all on the root
    weights[none, 0], total[none] = 1.0, 1.0
    weights /= total[:, None]
    nodes = np.array(joint_list, dtype=np.int64).reshape(len(joint_list), s_n)
    return Skeleton(tuple(st.name for st in stages), splits, nodes,
                    tuple(names), parents, pivots, joints, weights, clipped)


def _names(joints: list[tuple[int, ...]], stages: tuple[Stage, ...], splits: tuple[int, ...],
           order: NDArray[np.intp]) -> list[str]:
    """``root``; a part at its full weight by the part's name (``jaw``), a split node with its fraction
    (``jaw_1of3``); a joint that also carries other parts part-way names them after an ``@``
    (``jaw@head_5of8``: the jaw as carried by the neck at 5/8 of the head's turn)."""
    def label(s: int, k: int) -> str:
        return stages[s].name if k == splits[s] else f"{stages[s].name}_{k}of{splits[s]}"

    out: list[str] = []
    seen: set[str] = set()
    for t in joints:
        used = [s for s in order if t[s] != 0]
        if not used:
            name = "root"
        else:
            last = used[-1]
            # the parts above the last one that are not at their full weight, and the head also at node 0
            # (the jaw below the neck, which the head does not carry, is not the jaw the head carries)
            above = list(order[: list(order).index(last)])
            others = [label(s, t[s]) for s in above
                      if t[s] != splits[s] and (t[s] != 0 or stages[s].name == "head")]
            name = label(last, t[last]) + ("@" + "+".join(others) if others else "")
        base, i = name, 2
        while name in seen:
            name, i = f"{base}.{i}", i + 1
        seen.add(name)
        out.append(name)
    return out


def joint_maps(chain: Chain, skel: Skeleton, r: object) -> F64:
    """(B, J, 3, 4) every joint's world map (its skinning matrix with an identity bind pose) for states
    ``r`` (39,) or (B, 39), already clamped: the rig's own composed map at the joint's node weights."""
    rs = np.atleast_2d(np.asarray(r, dtype=np.float64))
    node_w = skel.nodes / np.maximum(np.array(skel.splits, dtype=np.float64), 1.0)[None, :]
    return _maps_at(chain.stages, node_w, skel.pivots, rs)


def skin(skel: Skeleton, maps: F64, p: F64) -> F64:
    """Linear blend skinning: positions ``p`` (V, 3) or (B, V, 3) moved by joint ``maps`` (B, J, 3, 4)
    with the skeleton's weights: ``sum_i w_i (M_{j_i} p + t_{j_i})``, (B, V, 3)."""
    maps = np.asarray(maps, dtype=np.float64)
    pb = np.broadcast_to(np.asarray(p, dtype=np.float64), (len(maps), len(skel.joints), 3))
    out = np.empty((len(maps), len(skel.joints), 3))
    for b in range(len(maps)):
        blend = np.einsum("vk,vkij->vij", skel.weights, maps[b][skel.joints])  # (V, 3, 4)
        out[b] = np.einsum("vij,vj->vi", blend[:, :, :3], pb[b]) + blend[:, :, 3]
    return out
