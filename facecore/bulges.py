"""The skin's secondary motion as geometry (issue 13 item 2): the soft tissue that linear muscles push
ahead of them, as displacement fields the forward model adds to their own.

A Waters muscle slides the skin toward its bone origin but never piles it up. Real tissue bunches: under
the zygomatic and levator muscles (AU12, AU10) the cheek mass rides up and *forward* above the nasolabial
fold, which deepens because the lip side of the fold stays; the raised cheek (AU6) pushes the lower lid
up; mentalis (AU17) raises and bulges the chin boss; corrugator (AU4) bunches the skin over the inner
brow. Each of these is a :data:`BULGES` region: a smooth mask placed on the rest mesh from the feature
points (the same :class:`facecore.wrinkles.FaceLayout` the wrinkle shading is placed from), times a
per-vertex direction (out along the skin normal and up along the skin), in eye separations so it scales
with the head.

The motion is linear in the controls, so it lives in the forward model's linear basis:

1. :func:`bulge_rig` (once per face): every region's displacement at weight 1, ``fields`` (R, V, 3).
2. A region's weight is w_r = sum_k gain_k * c_k over its drivers (linear controls, clamped as the
   deformation clamps them; not saturated, which would break linearity); 0 at rest.
3. :func:`secondary_fields`: control k's extra field, sum_r gain_rk * s_r * fields[r], with s_r the rig's
   scale for the region (:class:`facecore.rig.Secondary`). :func:`facecore.deform.linear_fields` adds it
   to the control's own field, so the basis, the compiled frame, export, the solvers and teach all see it.
4. The GPU (``shaders/deform.glsl``) gets each vertex's (at most :data:`SLOTS`) region displacements as
   attributes and the driver tables as uniforms (``app/render/packing.py``) and sums the same thing.

Turning it off: a rig's ``secondary: {gain: 0}`` (per region: ``regions: {cheek: 0.5}``), or
:func:`with_secondary` for one render (``mien render --no-secondary``).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .controls import INDEX, LO, MUSCLE_NAMES, SPHINCTER_NAMES, clamp
from .face import PARTS, Face
from .rig import SECONDARY_GROUPS, Secondary
from .template.fitter import smoothstep
from .wrinkles import FaceLayout, _polyline_distance, _win, face_layout, layout_of

F64 = NDArray[np.float64]

__all__ = ["BULGES", "MAX_BULGES", "MAX_DRIVERS", "SLOTS", "Bulge", "BulgeRig", "bulge_rig", "driver_tables",
           "region_weights", "secondary_fields", "share_with_subset", "with_secondary"]

#: Regions the shader holds (its uniform arrays), drivers per region, and regions one vertex may be in.
MAX_BULGES = 8
MAX_DRIVERS = 4
SLOTS = 2


@dataclass(frozen=True)
class Bulge:
    """One region of secondary motion: its ``group`` (the rig scales groups, both sides at once) and its
    drivers, (linear control, gain per unit of the control) pairs."""

    name: str
    group: str
    drive: tuple[tuple[str, float], ...]


_M = 1.0 / 0.3  # a linear muscle at its maximum contraction (0.3) gives its region weight 1

#: Every region, in the order of :attr:`BulgeRig.fields` and of the shader's arrays (slot ids are 1 + this).
BULGES: tuple[Bulge, ...] = (
    Bulge("cheek_l", "cheek", (("zygomatic_major_l", _M), ("levator_labii_l", 0.5 * _M))),
    Bulge("cheek_r", "cheek", (("zygomatic_major_r", _M), ("levator_labii_r", 0.5 * _M))),
    # The cheek raise (AU6, orbicularis oculi's orbital part) pushes the lower lid up beyond the lid's own
    # squeeze. Not zygomatic major: the lid lies 4-5 cm from the mouth corner, and a teach drag of the
    # corner must leave points that far alone (tests/test_teach_drag.py); AU6+12 together push it.
    Bulge("lower_lid_l", "lower_lid", (("orbicularis_oculi_l", 0.35),)),
    Bulge("lower_lid_r", "lower_lid", (("orbicularis_oculi_r", 0.35),)),
    Bulge("chin_l", "chin", (("mentalis_l", _M),)),
    Bulge("chin_r", "chin", (("mentalis_r", _M),)),
    Bulge("brow_l", "brow", (("corrugator_l", _M),)),
    Bulge("brow_r", "brow", (("corrugator_r", _M),)),
)
_LINEAR = set(MUSCLE_NAMES) | set(SPHINCTER_NAMES)
assert len(BULGES) <= MAX_BULGES and all(len(b.drive) <= MAX_DRIVERS for b in BULGES)
# Linear controls only (the basis has no column for the rest), each starting at 0 (so 0 is the rest pose).
assert all(n in _LINEAR and LO[INDEX[n]] == 0.0 for b in BULGES for n, _ in b.drive)
assert {b.group for b in BULGES} == set(SECONDARY_GROUPS)

# Peak displacement at weight 1, in eye separations (64 mm: x 64 for millimetres): (out along the normal,
# up along the skin). Cheek: ~3 mm forward, 2 mm up, the size of the malar fat pad's ride in a broad smile.
_CHEEK = (0.046, 0.030)
_CHIN = (0.034, 0.018)
_BROW = (0.022, 0.0)
# The lower lid slides up over the eyeball: a fixed direction (up, and forward so it does not sink into
# the eye) rather than its normal, which turns over at the lid margin.
_LID_UP, _LID_FWD = 0.026, 0.011

# Parts that never move with the soft tissue (the rest move where a mask reaches them; masks fade out
# before lips and nostrils, so no seam opens at a label border).
_RIGID_PARTS = ("eye_l", "eye_r", "upper_teeth", "lower_teeth", "gums", "mouth", "tongue", "sclera", "iris",
                "pupil", "cornea", "shell")


@dataclass(eq=False)
class BulgeRig:
    """What :func:`bulge_rig` measures on a rest face: ``fields`` (R, V, 3) float64, region r's
    displacement at weight 1 (metres), R = len(BULGES); all zero for a face without feature points."""

    fields: F64

    def slots(self) -> tuple[NDArray[np.uint32], F64]:
        """Per vertex, the (at most :data:`SLOTS`) regions that move it: ids (V, SLOTS) uint32, 1 + the
        region's index, 0 for none, and their displacements (V, SLOTS, 3). Raises ``ValueError`` if a
        vertex lies in more regions (the masks are placed so that none does)."""
        moving = np.any(self.fields != 0.0, axis=2)  # (R, V)
        count = moving.sum(axis=0)
        if count.size and int(count.max()) > SLOTS:
            raise ValueError(f"vertex {int(np.argmax(count))} lies in {int(count.max())} secondary-motion "
                             f"regions; the shader holds {SLOTS}")
        n = self.fields.shape[1]
        ids = np.zeros((n, SLOTS), dtype=np.uint32)
        disp = np.zeros((n, SLOTS, 3))
        filled = np.zeros(n, dtype=np.int64)
        for r in range(len(BULGES)):
            v = np.flatnonzero(moving[r])
            k = filled[v]
            ids[v, k] = r + 1
            disp[v, k] = self.fields[r, v]
            filled[v] += 1
        return ids, disp


def region_scales(sec: Secondary) -> F64:
    """(R,) each region's scale from a rig's :class:`Secondary` settings: gain times its group's scale."""
    return np.array([sec.gain * sec.regions.get(b.group, 1.0) for b in BULGES])


def driver_tables(sec: Secondary) -> tuple[NDArray[np.int32], F64]:
    """The regions' drivers as the shader reads them, with the rig's scales folded into the gains: control
    indices (MAX_BULGES, MAX_DRIVERS) int32 (-1: none) and gains (MAX_BULGES, MAX_DRIVERS) float64."""
    idx = np.full((MAX_BULGES, MAX_DRIVERS), -1, dtype=np.int32)
    gain = np.zeros((MAX_BULGES, MAX_DRIVERS))
    for i, (b, s) in enumerate(zip(BULGES, region_scales(sec), strict=True)):
        for k, (name, g) in enumerate(b.drive):
            idx[i, k], gain[i, k] = INDEX[name], g * s
    return idx, gain


def region_weights(r: object, sec: Secondary | None = None) -> F64:
    """(R,) float64: each region's weight in face state ``r`` (39,), clamped to the control ranges first
    and scaled by the rig's settings ``sec`` (default: as modelled); 0 at rest, linear in the controls."""
    c = clamp(r)
    s = region_scales(sec or Secondary())
    return np.array([s[i] * sum(g * c[INDEX[n]] for n, g in b.drive) for i, b in enumerate(BULGES)])


def secondary_fields(face: Face) -> dict[str, F64]:
    """Linear control name -> its secondary-motion field (V, 3) at unit contraction, scaled by the rig's
    :class:`Secondary` settings: what :func:`facecore.deform.linear_fields` adds to the control's own
    field. Empty when the rig turns the motion off or the face has no feature points."""
    scales = region_scales(face.rig.secondary)
    if not scales.any():
        return {}
    fields = bulge_rig(face).fields
    out: dict[str, F64] = {}
    for b, s, f in zip(BULGES, scales, fields, strict=True):
        if s == 0.0 or not f.any():
            continue
        for name, g in b.drive:
            out[name] = out.get(name, 0.0) + (g * s) * f
    return out


def with_secondary(face: Face, gain: float) -> Face:
    """A new :class:`Face` sharing ``face``'s arrays whose rig applies the secondary motion at ``gain``
    (0: off, as ``mien render --no-secondary`` draws), leaving ``face`` as it is."""
    rig = replace(face.rig, secondary=replace(face.rig.secondary, gain=float(gain)))
    return Face(face.rest, face.faces, rig, dict(face.landmarks), face.labels, face.name, face.surface)


_cache: weakref.WeakKeyDictionary[Face, BulgeRig] = weakref.WeakKeyDictionary()


def bulge_rig(face: Face) -> BulgeRig:
    """The unit displacement fields of ``face`` (cached per face object), from its rest mesh, part labels
    and feature points (never vertex ids), so any rigged head gets them."""
    got = _cache.get(face)
    if got is None:
        got = bulge_rig_from(face.n_vertices, layout_of(face))  # the wrinkle rig's layout, measured once
        _cache[face] = got
    return got


def share_with_subset(source: Face, subset: Face, keep: NDArray[np.integer]) -> None:
    """Give ``subset``, a face whose vertex i is ``source``'s vertex ``keep[i]`` (a level-of-detail proxy,
    :mod:`facecore.lod`), ``source``'s secondary motion on those vertices instead of its own measurement:
    the subset's smoothed normals and outer surface differ from the full mesh's, and a proxy must move its
    vertices exactly as the full face moves them."""
    _cache[subset] = BulgeRig(np.ascontiguousarray(bulge_rig(source).fields[:, np.asarray(keep)]))


def _smooth_normals(lay: FaceLayout, at: NDArray[np.bool_], source: F64, radius_es: float = 0.12) -> F64:
    """(K, 3) unit normals smoothed over a ball of ``radius_es`` (a Gaussian) at the box vertices ``at``
    (0 elsewhere), from the normals of the vertices with ``source`` > 0. Why: a bulge pushed along each
    vertex's own normal copies the mesh's small-scale normal noise into its surface, magnified by the
    displacement (on ICT's dense, irregular nasolabial triangles a 3 mm push crumples the skin).

    The sources are first pooled into cells of a sixth of the radius (one mean normal a cell, so a densely
    meshed patch does not outweigh a coarse one, and the neighbour search stays small); a cell counts
    only as far as its normal agrees with the vertex's own (a smooth weight), so the inside of a mouth
    corner or a lip's far side, facing away, does not turn the normal of the skin in front of it."""
    from scipy.spatial import cKDTree

    out = np.zeros_like(lay.nrm_world)
    idx = np.flatnonzero(at)
    if idx.size == 0:
        return out
    r = radius_es * lay.es
    lo, hi = lay.rest[idx].min(axis=0) - r, lay.rest[idx].max(axis=0) + r
    use = np.flatnonzero((source > 0.0) & np.all((lay.rest >= lo) & (lay.rest <= hi), axis=1))
    if use.size == 0:
        out[idx] = lay.nrm_world[idx]
        return out
    # Cells on a grid in the face frame with a cell centred on the midline, so that a symmetric head pools
    # its two halves alike and its midline vertices in one cell (the rig's mirror property holds to rounding).
    cells = np.floor(((lay.rest[use] - lay.fr.origin) @ lay.fr.rot.T) / (r / 6.0) + 0.5).astype(np.int64)
    cells -= cells.min(axis=0)
    key = np.ravel_multi_index(tuple(cells.T), tuple(cells.max(axis=0) + 1))
    _, group = np.unique(key, return_inverse=True)
    group = group.ravel()
    n_groups = int(group.max()) + 1
    count = np.bincount(group, minlength=n_groups).astype(np.float64)
    centre: F64 = np.stack([np.bincount(group, weights=lay.rest[use, k], minlength=n_groups)
                            for k in range(3)], 1) / count[:, None]
    normal: F64 = np.stack([np.bincount(group, weights=source[use] * lay.nrm_world[use, k], minlength=n_groups)
                            for k in range(3)], 1)
    normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    pairs = cKDTree(lay.rest[idx]).sparse_distance_matrix(cKDTree(centre), r, output_type="ndarray")
    i, j = idx[pairs["i"]], pairs["j"]
    agree = np.sum(lay.nrm_world[i] * normal[j], axis=1)
    w = np.exp(-2.0 * (pairs["v"] / r) ** 2) * smoothstep(0.3, 0.7, agree)
    for k in range(3):
        out[:, k] = np.bincount(i, weights=w * normal[j, k], minlength=len(out))
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    lonely = at & (norm[:, 0] <= 1e-12)
    out[lonely] = lay.nrm_world[lonely]
    norm[lonely] = 1.0
    res: F64 = np.divide(out, norm, out=np.zeros_like(out), where=norm > 1e-12)
    return res


def _up_along(nrm: F64, ey: F64) -> F64:
    """(K, 3) the face's up direction ``ey`` projected into the tangent plane of unit normals ``nrm``, unit
    (0 where the skin faces straight up or down)."""
    t = ey[None, :] - (nrm @ ey)[:, None] * nrm
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    out: F64 = np.divide(t, norm, out=np.zeros_like(t), where=norm > 1e-6)
    return out


def _outer(lay: FaceLayout, cell_es: float = 0.04) -> F64:
    """(K,) 1 on the face's outer surface, fading to 0 5-10 mm behind it: the frontmost depth
    (frame z) over a grid of ``cell_es`` in (x, y), averaged over neighbouring cells and interpolated so it
    is smooth. Keeps a mouth bag, the inside of the cheek or a socket shell that a mesh labels skin (ICT's
    does) from moving with the cheek in front of it."""
    gx = lay.loc[:, 0] / cell_es
    gy = lay.loc[:, 1] * lay.eh / lay.es / cell_es
    # Each vertex also stands in for its mirror image: a symmetric head gets a symmetric front to rounding
    # (a vertex on the midline falls in the cells on both sides of it), an asymmetric one a fuller front.
    ix, iy = np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)
    mx = -ix - 1  # the mirror of its cell (on the midline, the cell across it)
    x0, y0 = int(min(ix.min(), mx.min())) - 1, int(iy.min()) - 1
    shape = (int(max(ix.max(), mx.max())) - x0 + 3, int(iy.max()) - y0 + 3)
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (ix - x0, iy - y0), lay.loc[:, 2])
    np.maximum.at(top, (mx - x0, iy - y0), lay.loc[:, 2])
    # Empty cells take their neighbours' front; the 3x3 mean smooths the steps between cells.
    filled = np.where(np.isfinite(top), top, np.nan)
    pad = np.pad(filled, 1, constant_values=np.nan)
    stack = np.stack([pad[i:i + shape[0], j:j + shape[1]] for i in range(3) for j in range(3)])
    have = np.isfinite(stack)
    count = have.sum(axis=0)
    total = np.where(have, stack, 0.0).sum(axis=0)
    smooth = np.where(count > 0, total / np.maximum(count, 1), float(lay.loc[:, 2].max()))
    # Bilinear between cell centres.
    fx, fy = gx - 0.5 - x0, gy - 0.5 - y0
    jx, jy = np.clip(np.floor(fx).astype(np.int64), 0, shape[0] - 2), np.clip(np.floor(fy).astype(np.int64), 0,
                                                                             shape[1] - 2)
    tx, ty = np.clip(fx - jx, 0.0, 1.0), np.clip(fy - jy, 0.0, 1.0)
    front = ((1 - tx) * (1 - ty) * smooth[jx, jy] + tx * (1 - ty) * smooth[jx + 1, jy]
             + (1 - tx) * ty * smooth[jx, jy + 1] + tx * ty * smooth[jx + 1, jy + 1])
    # Lenient: where the face turns away (its side) one cell spans a centimetre of depth.
    out: F64 = 1.0 - smoothstep(0.18, 0.30, front - lay.loc[:, 2])
    return out


def _face_skin(lay: FaceLayout, soft: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """(V,) the soft vertices (``soft`` (V,)) of the mesh pieces that carry the face's own skin: the
    connected pieces holding the soft vertex nearest each skin feature point (chin, brows, nose wings, mouth
    corners, lid margins: ICT's lids are pieces of their own). A mouth bag, tongue or gums that a mesh labels
    skin (ICT's are separate pieces) is left out."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = np.concatenate([lay.tris[:, [0, 1]], lay.tris[:, [1, 2]], lay.tris[:, [2, 0]]])
    e = e[soft[e].all(axis=1)]
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(lay.n, lay.n))
    _, comp = connected_components(graph, directed=False)
    cand = np.flatnonzero(soft)
    keep: set[int] = set()
    for k in ("2.1", "4.1", "4.2", "9.1", "9.2", "8.3", "8.4", "3.1", "3.2", "3.3", "3.4"):
        if k in lay.points and cand.size:
            keep.add(int(comp[cand[np.argmin(np.linalg.norm(lay.full_rest[cand] - lay.points[k], axis=1))]]))
    out: NDArray[np.bool_] = soft & np.isin(comp, list(keep))
    return out


def build_bulge_rig(rest: F64, faces: NDArray[np.integer], labels: NDArray[np.integer] | None,
                    points: dict[str, F64]) -> BulgeRig:
    """:class:`BulgeRig` from rest positions (V, 3), triangles (F, 3), part labels (V,) or None and feature
    point positions (FDP id -> (3,)): :func:`bulge_rig_from` their layout."""
    return bulge_rig_from(len(rest), face_layout(rest, faces, labels, points))


def bulge_rig_from(n: int, lay: FaceLayout | None) -> BulgeRig:
    """:class:`BulgeRig` of a mesh of ``n`` vertices laid out as ``lay`` (None: no fields). Each region in
    numbered steps; offsets in face frame units."""
    fields = np.zeros((len(BULGES), n, 3))
    if lay is None:
        return BulgeRig(fields)
    es, eh = lay.es, lay.eh
    x, y, z = lay.loc[:, 0], lay.loc[:, 1], lay.loc[:, 2]
    col = {b.name: i for i, b in enumerate(BULGES)}
    rigid = [PARTS.index(k) for k in _RIGID_PARTS if k in PARTS]
    soft = np.ones(len(x)) if lay.labels is None else (~np.isin(lay.labels, rigid)).astype(np.float64)
    # Out along the normal only where the skin faces forward-ish: the side of the head and the back of the
    # lips' shell do not bulge (a smooth factor of the normal, so no seam).
    soft_all = np.zeros(lay.n, dtype=bool)
    soft_all[lay.idx] = soft > 0.0
    soft = soft * _outer(lay) * _face_skin(lay, soft_all)[lay.idx]
    # The regions pushed along the skin's normal (cheek, chin, brow) use normals smoothed over ~8 mm, for
    # their direction and for how far they face forward; only their neighbourhoods need them.
    near = np.zeros(len(x), dtype=bool)
    ax = np.abs(x)
    near |= (ax > 0.15) & (ax < 1.3) & (y > -0.75) & (y < -0.0)  # cheeks
    near |= (ax < 0.6) & (y < -0.55)  # chin
    near |= (ax > 0.0) & (ax < 0.6) & (y > 0.05) & (y < 0.5)  # inner brows
    nrm = _smooth_normals(lay, near & (soft > 0.0), soft)
    up = _up_along(nrm, lay.fr.ey)
    facing = smoothstep(-0.2, 0.3, nrm @ lay.fr.ez) * soft

    def put(name: str, mask: F64, disp_es: F64) -> None:
        fields[col[name], lay.idx] = np.clip(mask, 0.0, 1.0)[:, None] * disp_es * es

    def normal_and_up(out_up: tuple[float, float]) -> F64:
        d: F64 = out_up[0] * nrm + out_up[1] * up
        return d

    for side, sgn in (("l", 1.0), ("r", -1.0)):
        xx = sgn * x
        half = smoothstep(0.0, 0.06, xx)  # this side only, fading to 0 before the midline
        below, x_in, x_out = lay.below_lid(sgn)

        # 1. Cheek: an oval over the malar fat pad, between the nose wing's height and the lower lid,
        # cut sharply on the lip side of the nasolabial fold (the fold deepens because that side stays)
        # and faded toward the lid (step 2 moves the lid).
        pts = lay.nasolabial(sgn)
        # Continued up beside the nose: past its upper end the side of the fold would flip across the
        # line's extension (a crease beside the nose wing), and the cheek's dome reaches above it.
        pts = np.vstack([pts[0] + 3.0 * (pts[0] - pts[1]), pts])
        dist, _arc, walk = _polyline_distance(x * es, y * eh, pts)
        across = walk * sgn * dist / es  # eye separations, + toward the cheek
        ala = lay.P("9.1" if sgn > 0 else "9.2")
        xc, yc = abs(float(ala[0])) + 0.26, float(ala[1]) + 0.06
        # A dome (smoothstep of the radius from the centre: no flat top, no rim) wide enough that the
        # skin tilts by under 10 degrees: a narrower one reads as a pad stuck on the cheek.
        rad = np.hypot((xx - xc) / 0.40, (y - yc) * eh / es / 0.34)
        cheek = (smoothstep(-0.02, 0.14, across) * (1.0 - smoothstep(0.0, 1.0, rad))
                 * smoothstep(0.05, 0.30, below) * facing * half)
        put(f"cheek_{side}", cheek, normal_and_up(_CHEEK))

        # 2. Lower lid: from the lid margin into the top of the cheek, between the eye corners; the lid's
        # inner face moves with it (no normal factor), and the depth window keeps the socket behind still.
        span = x_out - x_in
        z33 = float(lay.P("3.3" if sgn > 0 else "3.4")[2])
        lid = (_win(xx, x_in - 0.05 * span, x_in + 0.25 * span, x_out - 0.1 * span, x_out + 0.25 * span)
               * _win(below, -0.10, -0.03, 0.10, 0.32) * smoothstep(-0.28, -0.14, z - z33) * soft * half)
        lid_dir = np.broadcast_to(_LID_UP * lay.fr.ey + _LID_FWD * lay.fr.ez, lid.shape + (3,))
        put(f"lower_lid_{side}", lid, lid_dir)

        # 4. Brow: the skin over the inner brow head bunches forward as corrugator draws the brows in.
        brow_in = lay.P("4.1" if sgn > 0 else "4.2")
        bx, by = 0.85 * abs(float(brow_in[0])), float(brow_in[1]) + 0.03
        rb = np.hypot((xx - bx) / 0.17, (y - by) * eh / es / 0.12)
        put(f"brow_{side}", (1.0 - smoothstep(0.2, 1.0, rb)) * facing * half, normal_and_up(_BROW))

    # 3. Chin boss: the mentalis pad around 2.10, up and out, each half driven by its own side (the two
    # masks sum to the whole pad); it fades out before the lower lip.
    c2 = lay.P("2.10")
    ry = 0.55 * (lay.P("8.2")[1] - lay.P("2.1")[1])
    ell = np.hypot(x / 0.34, (y - c2[1]) / max(float(ry), 1e-6))
    # Not under the jaw: the underside at the same (x, y) runs back toward the neck.
    chin = (1.0 - smoothstep(0.15, 0.9, ell)) * facing * smoothstep(-0.35, -0.2, z - float(c2[2]))
    left = smoothstep(-0.08, 0.08, x)
    put("chin_l", chin * left, normal_and_up(_CHIN))
    put("chin_r", chin * (1.0 - left), normal_and_up(_CHIN))
    return BulgeRig(fields)
