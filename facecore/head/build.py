"""Assemble the built-in head: skin, eyeballs, teeth, gums, tongue; labels, feature points and the rig.

``build_head()`` is deterministic (pure numpy on fixed numbers) and takes about a second; ``facecore.head``
caches its result (see :mod:`facecore.head.cache`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..deform import rotate
from ..face import PARTS, Face
from ..rig import Rig
from ..template import face_frame, fit_rig, jaw_hinge
from . import design as D
from .generate import _muzzle_front, build_skin, lip_profile, skin_shapes
from .landmarks import skin_landmarks
from .parts import eyeball, eyelashes, gum_mesh, mirror_part, teeth_mesh, tongue_mesh
from .scalp import hair_depth

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_FLIP = np.array([-1.0, 1.0, 1.0])


@dataclass
class HeadMesh:
    """Everything the generator makes, before the rig: per-vertex arrays over all parts."""

    rest: F64
    faces: I64
    labels: NDArray[np.int16]
    mirror: I64  # (V,) index of each vertex's mirror image
    landmarks: dict[str, int]
    lashes: I64  # (L,) the eyelash vertices, and ...
    lash_roots: I64  # (L,) ... the lid vertex at each one's root, whose rig weights it takes


def _smoothstep(e0: float, e1: float, x: F64) -> F64:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: F64 = t * t * (3.0 - 2.0 * t)
    return out


def _skin_labels(pos: F64, on_hairline: NDArray[np.bool_] | None = None,
                 on_brow_border: NDArray[np.bool_] | None = None,
                 on_lip_border: NDArray[np.bool_] | None = None) -> NDArray[np.int16]:
    """Part label per skin vertex from the primitive each lies on: lips (vermilion), lids, mouth (inside),
    brows and hair (``on_*``: the vertices ``_snap_borders`` put on those borders, which count as inside)."""
    sh = skin_shapes()
    lab = np.full(len(pos), PARTS.index("skin"), dtype=np.int16)
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    # Inside the mouth: behind the lips' inner edge or within the cavity primitive.
    d_mouth = sh["mouth"].at(pos)
    slit_y = D.STOMION_Y - 0.0012 * (x / D.MOUTH_HALF_WIDTH) ** 2
    in_slit = ((np.abs(y - slit_y) < D.SLIT_HALF + 0.0008) & (np.abs(x) < D.MOUTH_HALF_WIDTH + 0.001)
               & (z > 0.06))
    # The vermilion: between the designed borders above and below the parting line (a smooth line, not a
    # distance threshold on a blended surface, which frays), on the front of the muzzle.
    h_up, _ = lip_profile(x, True)
    h_lo, _ = lip_profile(x, False)
    lips = ((y < slit_y + h_up + 0.0002) & (y > slit_y - h_lo - 0.0002) & (np.abs(x) < D.MOUTH_HALF_WIDTH + 0.0008)
            & (z > _muzzle_front(x) - 0.0035) & (z > 0.072))
    if on_lip_border is not None:
        lips |= on_lip_border
    lab[lips | (in_slit & (z > 0.078) & (np.abs(x) < D.MOUTH_HALF_WIDTH - 0.0015))] = PARTS.index("lips")
    lab[(d_mouth < 0.0012) | (in_slit & (z <= 0.078))] = PARTS.index("mouth")
    # Eyebrows (the band over each brow ridge) and hair (the scalp inside the hairline, not the ears); the
    # vertices the borders were snapped onto (``_snap_borders``) count as inside.
    no = np.zeros(len(pos), dtype=bool)
    brows = (_brow_inside(pos) > 0.0) | (no if on_brow_border is None else on_brow_border)
    lab[brows & (lab == PARTS.index("skin"))] = PARTS.index("brows")
    hair = (_hair_inside(pos) > 0.0) | (no if on_hairline is None else on_hairline)
    lab[hair & (lab == PARTS.index("skin"))] = PARTS.index("hair")
    # Lids: the shell around each eye, in front of the eye centre.
    for s in (1.0, -1.0):
        c = D.EYE_CENTRE * np.array([s, 1.0, 1.0])
        r = np.linalg.norm(pos - c, axis=1)
        shell = (r < D.EYE_RADIUS + D.LID_GAP + D.LID_THICKNESS + 0.0012) & (z > c[2] - 0.004)
        lab[shell] = PARTS.index("lids")
    return lab


def _brow_inside(pos: F64) -> F64:
    """(V,) how far (m, vertically) inside the left or right eyebrow's band a skin point lies (< 0 outside):
    the band of ``design.brow_band``, rounded at the medial head and tapering to a point at the tail."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    ax = np.abs(x)
    centre, half = D.brow_band(ax)
    u = (ax - D.BROW_X[0]) / (D.BROW_X[1] - D.BROW_X[0])
    head = np.sqrt(np.clip(1.0 - (np.maximum(-u, 0.0) / 0.12) ** 2, 0.0, 1.0))
    tail = np.clip((1.0 - u) / 0.06, 0.0, 1.0)
    out: F64 = np.where(z > 0.066, half * head * np.minimum(tail, 1.0) - np.abs(y - centre), -1.0)
    return out


def _lip_inside(pos: F64) -> F64:
    """(V,) how far (m, vertically) inside the vermilion's outer borders a point on the front of the lips
    lies (< 0 outside); NaN away from the front of the lips and near the corners, where no border is drawn
    (the inside of the mouth is told apart by other rules)."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    slit_y = D.STOMION_Y - 0.0012 * (x / D.MOUTH_HALF_WIDTH) ** 2
    h_up, _ = lip_profile(x, True)
    h_lo, _ = lip_profile(x, False)
    f = np.minimum(slit_y + h_up + 0.0002 - y, y - (slit_y - h_lo - 0.0002))
    front = (z > _muzzle_front(x) - 0.0035) & (z > 0.072) & (np.abs(x) < D.MOUTH_HALF_WIDTH - 0.003)
    out: F64 = np.where(front, f, np.nan)
    return out


def _hair_inside(pos: F64) -> F64:
    """(V,) how far (m) inside the hairline a skin point lies (< 0 outside), the ears left out."""
    ear = skin_shapes()["ear"].at(pos)
    out: F64 = np.where(ear > 0.002, hair_depth(pos[:, 0], pos[:, 1], pos[:, 2]), -1.0)
    return out


def _snap_borders(pos: F64, faces: I64, mirror: I64, inside: list[F64]) -> tuple[F64, list[NDArray[np.bool_]]]:
    """Slide vertices along mesh edges onto colour borders, so each border runs along a chain of vertices.

    ``inside`` holds one signed field per border (V,), > 0 on the part's side, NaN where that border is
    not drawn. A label border that follows
    the marching-cubes vertices is a staircase one triangle deep; here, for every edge the border crosses, the
    endpoint nearer the border (at most half the edge away) moves along an edge to where the field,
    interpolated along it, is zero. The vertex stays on the surface (on an edge of it), and every crossing
    edge ends on the border, which is then a smooth polyline. Mirror images move alike (re-averaged).
    Returns the positions and, per border, which vertices now lie on it (the labels count them inside).
    """
    from .meshing import edges_unique

    edges, _ = edges_unique(faces)
    out = pos.copy()
    moved = np.zeros(len(pos), dtype=bool)
    on: list[NDArray[np.bool_]] = []
    for f in inside:
        a, b = edges[:, 0], edges[:, 1]
        cross = ((f[a] > 0.0) != (f[b] > 0.0)) & np.isfinite(f[a]) & np.isfinite(f[b])
        a, b = a[cross], b[cross]
        # Orient each edge from its endpoint nearer the border; t = where the border crosses it (<= 0.5).
        swap = np.abs(f[a]) > np.abs(f[b])
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        t = np.abs(f[a]) / np.maximum(np.abs(f[a]) + np.abs(f[b]), 1e-12)
        keep = ~moved[a]
        a, b, t = a[keep], b[keep], t[keep]
        # One move per vertex: along its crossing edge with the nearest zero (ties: the lower index).
        order = np.lexsort((b, t, a))
        a, b, t = a[order], b[order], t[order]
        first = np.concatenate([[True], a[1:] != a[:-1]])
        a, b, t = a[first], b[first], t[first]
        out[a] = pos[a] + (pos[b] - pos[a]) * t[:, None]
        moved[a] = True
        here = np.zeros(len(pos), dtype=bool)
        here[a] = True
        on.append(here | here[mirror])
    out = 0.5 * (out + out[mirror] * _FLIP)
    return out, on


def _provoke_majority(faces: I64, lab: NDArray[np.int16]) -> I64:
    """Turn each triangle's corners (winding kept) so its last corner, the one GL takes a flat attribute
    from, carries the label most of its corners have: across a colour border the shading model then
    changes along the border, not in a zigzag of whole triangles."""
    la, lb, lc = lab[faces[:, 0]], lab[faces[:, 1]], lab[faces[:, 2]]
    out = faces.copy()
    # The odd one out is the first corner: (b, c, a) when a differs, (c, a, b) when b differs.
    odd_a = (la != lb) & (lb == lc)
    odd_b = (lb != la) & (la == lc)
    out[odd_a] = faces[odd_a][:, [1, 2, 0]]
    out[odd_b] = faces[odd_b][:, [2, 0, 1]]
    return out


def _close_lips(pos: F64, lab: NDArray[np.int16]) -> F64:
    """Bring the lips together across the slit they were meshed with, to ``LIP_CLOSE_GAP``.

    A vertex at height d above the parting line (d from the slit's half-width up) moves toward it by
    m(d) = (t - gap/2) (1 - smoothstep(t, t + 4 mm, |d|)); d - m(d) is increasing, so nothing folds over.
    """
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    w = D.MOUTH_HALF_WIDTH
    yc = D.STOMION_Y - 0.0012 * (x / w) ** 2
    t = D.SLIT_HALF * np.clip(1.0 - (np.abs(x) / w) ** 4, 0.25, 1.0)
    d = y - yc
    m = (t - 0.5 * D.LIP_CLOSE_GAP) * (1.0 - _smoothstep(0.0, 0.004, np.abs(d) - t))
    sel = np.isin(lab, [PARTS.index("lips"), PARTS.index("mouth")]) & (np.abs(x) < w + 0.004) & (z > 0.066)
    # Fade out toward the back of the slit, where it opens into the cavity.
    m = m * _smoothstep(0.066, 0.074, z) * sel
    out = pos.copy()
    out[:, 1] -= np.sign(d) * np.minimum(m, np.abs(d) - 0.5 * D.LIP_CLOSE_GAP).clip(0.0)
    return out


def build_mesh() -> HeadMesh:
    """Generate every part and put them in one vertex array, with labels, mirror map and feature points."""
    # 1. skin
    skin, skin_f, skin_m = build_skin()
    skin, (on_hair, on_brow, on_lip) = _snap_borders(skin, skin_f, skin_m, [_hair_inside(skin), _brow_inside(skin),
                                                                           _lip_inside(skin)])
    skin_lab = _skin_labels(skin, on_hair, on_brow, on_lip)
    skin_f = _provoke_majority(skin_f, skin_lab)
    skin = _close_lips(skin, skin_lab)
    pos_list: list[F64] = [skin]
    face_list: list[I64] = [skin_f]
    lab_list: list[NDArray[np.int16]] = [skin_lab]
    mir_list: list[I64] = [skin_m]
    offset = len(skin)

    def add(p: F64, f: I64, labels: NDArray[np.int16], mirror: I64) -> int:
        nonlocal offset
        start = offset
        pos_list.append(p)
        face_list.append(f + start)
        lab_list.append(labels.astype(np.int16))
        mir_list.append(mirror + start)
        offset += len(p)
        return start

    # 2. eyeballs: the left one and its mirror image
    ev, ef, names = eyeball(D.EYE_CENTRE)
    elab = np.array([PARTS.index(str(nm)) for nm in names], dtype=np.int16)
    ne = len(ev)
    rv, rf = mirror_part(ev, ef)
    left_start = offset
    add(ev, ef, elab, np.arange(ne) + ne)  # its mirror is the right eye, added next
    add(rv, rf, elab, np.arange(ne) - ne)
    # 2b. eyelashes on both lids of both eyes, each vertex tied to the lid vertex at its root
    lid_idx = np.flatnonzero(skin_lab == PARTS.index("lids"))
    lid_tree = cKDTree(skin[lid_idx])
    lash_idx: list[I64] = []
    lash_src: list[I64] = []
    for upper in (True, False):
        lv, lf, roots = eyelashes(D.EYE_CENTRE, upper)
        src = lid_idx[lid_tree.query(roots)[1]]
        n_l = len(lv)
        rv_, rf_ = mirror_part(lv, lf)
        s_l = add(lv, lf, np.full(n_l, PARTS.index("eyelashes")), np.arange(n_l) + n_l)
        s_r = add(rv_, rf_, np.full(n_l, PARTS.index("eyelashes")), np.arange(n_l) - n_l)
        lash_idx += [s_l + np.arange(n_l), s_r + np.arange(n_l)]
        lash_src += [src, skin_m[src]]
    # 3. feature points on the skin so far (they fix the jaw hinge the lower teeth are placed around)
    lm = skin_landmarks(skin, skin_lab, skin_m)
    lm["3.5"] = left_start  # the front pole of each eyeball: the pupil
    lm["3.6"] = left_start + ne
    pts = {k: np.vstack(pos_list)[v] for k, v in lm.items()}
    fr = face_frame(pts)
    hinge = jaw_hinge(fr, pts)
    # 4. teeth and gums; the lower row is modelled in occlusion and opened to its rest about the hinge
    for upper in (True, False):
        tv, tf, tm = teeth_mesh(upper)
        gv, gf, gm = gum_mesh(upper)
        if not upper:
            ang = np.radians(D.REST_OPENING_DEG)
            tv = rotate(tv, hinge, fr.ex, ang)
            gv = rotate(gv, hinge, fr.ex, ang)
        add(tv, tf, np.full(len(tv), PARTS.index("upper_teeth" if upper else "lower_teeth")), tm)
        add(gv, gf, np.full(len(gv), PARTS.index("gums")), gm)
    # 5. tongue, also resting with the lower jaw
    uv, uf, um = tongue_mesh()
    uv = rotate(uv, hinge, fr.ex, np.radians(D.REST_OPENING_DEG))
    add(uv, uf, np.full(len(uv), PARTS.index("tongue")), um)
    rest = np.vstack(pos_list)
    # Exact symmetry after the rotations (rounding): re-average every vertex with its mirror image.
    mirror = np.concatenate(mir_list)
    rest = 0.5 * (rest + rest[mirror] * _FLIP)
    return HeadMesh(rest, np.vstack(face_list), np.concatenate(lab_list), mirror, lm, np.concatenate(lash_idx),
                    np.concatenate(lash_src))


def _attach_lashes(rig: Rig, lashes: I64, roots: I64) -> None:
    """Give each lash vertex the rig weights of the lid vertex at its root, in place: the lid turns
    rigidly about the eye centre, and a lash with its root's weights turns with it (closed lids carry the
    lash line down onto the lower lid). The muscles' fields are still evaluated where the lash is."""
    for m in rig.masks.values():
        m[lashes] = m[roots]
    hinges = [*rig.eyelids.values(), *([rig.jaw.hinge] if rig.jaw is not None else [])]
    for h in hinges:
        h.weights[lashes] = h.weights[roots]
    if rig.head is not None:
        rig.head.weights[lashes] = rig.head.weights[roots]


def build_head() -> tuple[Face, I64]:
    """The built-in head as a rigged :class:`Face`, and its vertex mirror map."""
    m = build_mesh()
    pivot = D.HEAD_PIVOT.copy()
    rig = fit_rig(m.rest, m.faces, m.landmarks, m.labels, head_pivot=None)
    _attach_lashes(rig, m.lashes, m.lash_roots)
    del pivot
    face = Face(m.rest, m.faces, rig, m.landmarks, m.labels, name="mien head")
    return face, m.mirror
