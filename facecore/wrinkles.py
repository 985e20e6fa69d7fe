"""The skin's secondary motion as wrinkle shading (issue 13 item 2): per-vertex region masks, per-region
weights from the face state, and the per-vertex wrinkle amplitudes the renderer's wrinkle pass computes.

Linear muscles move the skin but do not fold it; the folds a FACS coder reads (forehead lines with AU1/2,
glabellar lines with AU4, crow's feet with AU6, the nasolabial fold with AU10/12, the chin boss with AU17,
the bunched lower lid with AU6/12) are drawn as a normal perturbation in ``shaders/shade.frag``. Everything
that decides WHERE and HOW MUCH lives here, in numpy, and the GPU repeats only the cheap per-state part:

1. :func:`wrinkle_rig` (once per face, from the rest mesh and its feature points, never vertex ids):
   ``masks`` (V, R) in [0, 1] (times the region's strength), one column per :data:`REGIONS` entry, and
   ``phase`` (V, N_SLOTS, 2), the coordinates ``(s, t)`` of each slot's line pattern: a line lies where
   ``s`` is an integer, ``t`` runs along it (the shader varies the depth along a line with it, so lines
   break up as real ones do).
2. :func:`region_weights` (per face state): w_r = clamp(sum_k gain_k * clamp(c_k), 0, 1), a few controls
   per region; 0 at rest, so a neutral face is drawn exactly as without wrinkles.
3. :func:`vertex_weights`: amplitude of slot j at vertex v = sum over the slot's regions of
   masks[v, r] * w_r. ``shaders/wrinkles.vert`` computes the same thing by transform feedback; the parity
   test holds the two together.

Regions share a slot (one phase field, one look) when they never overlap or share their lines (the left
and right forehead); the shader has :data:`N_SLOTS` slots so that a vertex carries 4 amplitudes and 8 phase
numbers, whatever the number of regions.

Coordinates are the face frame's (:mod:`facecore.template.frame`): x in eye separations, y in eye-to-chin
heights, so a wider or taller head gets its wrinkles scaled with it.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .controls import INDEX, N_CONTROLS, clamp
from .deform import vertex_normals
from .face import PARTS, Face
from .template.fitter import smoothstep
from .template.frame import REQUIRED, FaceFrame, estimate_optional, face_frame

F64 = NDArray[np.float64]

__all__ = ["MAX_REGIONS", "N_SLOTS", "REGIONS", "SLOTS", "Region", "Slot", "WrinkleRig", "region_weights",
           "vertex_weights", "wrinkle_rig"]

#: Slots the shader holds per vertex (a vec4 of amplitudes, two vec4 of phases).
N_SLOTS = 4
#: Regions the wrinkle pass holds (four vec4 mask attributes).
MAX_REGIONS = 16
#: Up to this many controls drive one region (a vec4 of gains, an ivec4 of control indices).
MAX_DRIVERS = 4


@dataclass(frozen=True)
class Slot:
    """How a slot's pattern looks. ``depth_es``: the groove depth at amplitude 1, in eye separations (so
    it scales with the head); ``width``: the groove's half-width in phase units (a Gaussian of s - round(s));
    ``variation``: 0 a line keeps its depth along t, 1 it fades in and out; ``dimples``: a 2-D dimpled
    pattern in (s, t) instead of lines (the chin boss)."""

    name: str
    depth_es: float
    width: float
    variation: float
    dimples: bool = False


#: The slots, in shader order. Depths: a forehead line is ~0.5 mm deep at a 64 mm eye separation.
SLOTS: tuple[Slot, ...] = (
    Slot("forehead", 0.010, 0.16, 0.55),
    Slot("lines", 0.009, 0.18, 0.45),     # crow's feet, the procerus line
    Slot("folds", 0.012, 0.22, 0.25),     # glabellar furrows, nasolabial fold, lower-lid folds
    Slot("chin", 0.010, 0.0, 0.0, dimples=True),
)


@dataclass(frozen=True)
class Region:
    """A masked patch of skin that wrinkles when its muscles contract: its slot and its drivers, (control
    name, gain per unit of the control) pairs; the weight saturates at 1. ``strength``: the mask's peak
    (a region deeper than its slot's other regions, e.g. the glabellar furrows beside the nasolabial fold)."""

    name: str
    slot: int
    drive: tuple[tuple[str, float], ...]
    strength: float = 1.0


_M = 1.0 / 0.3  # a linear muscle at its maximum contraction (0.3) drives its region fully

#: Every region, in the order of the mask columns and of the shader's region arrays.
REGIONS: tuple[Region, ...] = (
    Region("forehead_inner_l", 0, (("frontalis_inner_l", _M), ("frontalis_outer_l", 0.35 * _M))),
    Region("forehead_inner_r", 0, (("frontalis_inner_r", _M), ("frontalis_outer_r", 0.35 * _M))),
    Region("forehead_outer_l", 0, (("frontalis_outer_l", _M), ("frontalis_inner_l", 0.35 * _M))),
    Region("forehead_outer_r", 0, (("frontalis_outer_r", _M), ("frontalis_inner_r", 0.35 * _M))),
    Region("glabella_l", 2, (("corrugator_l", _M),), 1.8),
    Region("glabella_r", 2, (("corrugator_r", _M),), 1.8),
    Region("crows_feet_l", 1, (("orbicularis_oculi_l", 1.0), ("zygomatic_major_l", 0.4 * _M))),
    Region("crows_feet_r", 1, (("orbicularis_oculi_r", 1.0), ("zygomatic_major_r", 0.4 * _M))),
    # AU4's horizontal line at the root of the nose; AU9 (the nose wrinkler) creases it too.
    Region("procerus", 1, (("procerus", _M), ("levator_labii_nasi_l", 0.4 * _M),
                           ("levator_labii_nasi_r", 0.4 * _M)), 1.3),
    Region("nasolabial_l", 2, (("zygomatic_major_l", _M), ("levator_labii_l", 0.8 * _M),
                               ("levator_labii_nasi_l", 0.8 * _M))),
    Region("nasolabial_r", 2, (("zygomatic_major_r", _M), ("levator_labii_r", 0.8 * _M),
                               ("levator_labii_nasi_r", 0.8 * _M))),
    # The cheek raise (AU6) and a broad smile push the lower lid up into folds below it.
    Region("lower_lid_l", 2, (("orbicularis_oculi_l", 1.0), ("zygomatic_major_l", 0.5 * _M))),
    Region("lower_lid_r", 2, (("orbicularis_oculi_r", 1.0), ("zygomatic_major_r", 0.5 * _M))),
    Region("chin_l", 3, (("mentalis_l", _M),)),
    Region("chin_r", 3, (("mentalis_r", _M),)),
)
assert len(REGIONS) <= MAX_REGIONS and all(len(r.drive) <= MAX_DRIVERS for r in REGIONS)
assert all(0 <= r.slot < N_SLOTS for r in REGIONS) and len(SLOTS) == N_SLOTS


def driver_tables() -> tuple[NDArray[np.int32], F64, NDArray[np.int32]]:
    """The regions' drivers as the shader reads them: control indices (MAX_REGIONS, MAX_DRIVERS) int32
    (-1: none), gains (MAX_REGIONS, MAX_DRIVERS) float64 and slots (MAX_REGIONS,) int32 (-1: no region)."""
    idx = np.full((MAX_REGIONS, MAX_DRIVERS), -1, dtype=np.int32)
    gain = np.zeros((MAX_REGIONS, MAX_DRIVERS))
    slot = np.full(MAX_REGIONS, -1, dtype=np.int32)
    for i, reg in enumerate(REGIONS):
        slot[i] = reg.slot
        for k, (name, g) in enumerate(reg.drive):
            idx[i, k], gain[i, k] = INDEX[name], g
    return idx, gain, slot


def region_weights(r: object) -> F64:
    """(R,) float64 in [0, 1]: how far each of :data:`REGIONS` is wrinkled in face state ``r`` (39,).

    The state is clamped to the control ranges first, as the deformation clamps it; 0 at rest."""
    c = clamp(r)
    if c.shape != (N_CONTROLS,):
        raise ValueError(f"region_weights takes one face state ({N_CONTROLS},), got {c.shape}")
    out = np.zeros(len(REGIONS))
    for i, reg in enumerate(REGIONS):
        out[i] = sum(g * c[INDEX[name]] for name, g in reg.drive)
    w: F64 = np.clip(out, 0.0, 1.0)
    return w


@dataclass(eq=False)
class WrinkleRig:
    """What :func:`wrinkle_rig` measures on a rest face.

    masks : (V, R) float64 in [0, strength], column r the region ``REGIONS[r]``
    phase : (V, N_SLOTS, 2) float64, the pattern coordinates (s, t) of each slot
    """

    masks: F64
    phase: F64

    def amplitudes(self, weights: F64) -> F64:
        """(V, N_SLOTS): each slot's amplitude, the sum of its regions' masks times their weights (R,)."""
        out = np.zeros((len(self.masks), N_SLOTS))
        for i, reg in enumerate(REGIONS):
            if weights[i] != 0.0:
                out[:, reg.slot] += self.masks[:, i] * weights[i]
        return out


def vertex_weights(face: Face, r: object) -> F64:
    """(V, N_SLOTS) float64: the wrinkle amplitude of every vertex in each slot for face state ``r`` (39,),
    what the renderer's wrinkle pass writes (its parity reference)."""
    return wrinkle_rig(face).amplitudes(region_weights(r))


_cache: weakref.WeakKeyDictionary[Face, WrinkleRig] = weakref.WeakKeyDictionary()


def wrinkle_rig(face: Face) -> WrinkleRig:
    """The region masks and pattern phases of ``face`` (cached per face object).

    Built from the rest mesh and the feature points only, so any rigged head gets them. A face without
    the feature points the template needs (a bare mesh) gets all-zero masks: no wrinkles, never an error.
    """
    got = _cache.get(face)
    if got is None:
        got = wrinkle_rig_from(face.n_vertices, layout_of(face))
        _cache[face] = got
    return got


def _win(x: F64, a0: float, a1: float, b1: float, b0: float) -> F64:
    """1 on [a1, b1], smoothly 0 outside [a0, b0]."""
    out: F64 = smoothstep(a0, a1, x) * (1.0 - smoothstep(b1, b0, x))
    return out


def _quadratic(xs: F64, ys: F64) -> F64:
    """Coefficients (c0, c1, c2) of y = c0 + c1 x + c2 x^2 through (or, with more points, nearest to) the
    points."""
    design = np.stack([np.ones_like(xs), xs, xs * xs], axis=1)
    coef: F64 = np.asarray(np.linalg.lstsq(design, ys, rcond=None)[0], dtype=np.float64)
    return coef


def _poly(c: F64, x: F64) -> F64:
    out: F64 = c[0] + c[1] * x + c[2] * x * x
    return out


def _polyline_distance(px: F64, py: F64, pts: F64) -> tuple[F64, F64, F64]:
    """Distance of points (px, py) to a polyline pts (K, 2), the arc length of the nearest point along it
    and the side: (dist, arc, side), side +1 left of the walking direction. Same units as the inputs."""
    best = np.full(len(px), np.inf)
    arc = np.zeros(len(px))
    side = np.ones(len(px))
    run = 0.0
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        d = b - a
        seg = float(np.hypot(*d))
        u = np.clip(((px - a[0]) * d[0] + (py - a[1]) * d[1]) / (seg * seg), 0.0, 1.0)
        qx, qy = a[0] + u * d[0] - px, a[1] + u * d[1] - py
        dist = np.hypot(qx, qy)
        take = dist < best
        best[take] = dist[take]
        arc[take] = run + u[take] * seg
        cross = d[0] * (py - a[1]) - d[1] * (px - a[0])
        side[take] = np.where(cross[take] >= 0.0, 1.0, -1.0)
        run += seg
    return best, arc, side


@dataclass(eq=False)
class FaceLayout:
    """Where the face's regions lie, measured once on a rest mesh: what the wrinkle regions here and the
    secondary motion's regions (:mod:`facecore.bulges`) are both placed from, so the two agree.

    Only the front of the face is measured: the vertices in a generous box around it (a third of the
    built-in head), ``idx`` (K,) into the whole mesh of ``n`` vertices; the other arrays are per box vertex.

    fr : the face frame (:mod:`facecore.template.frame`); ``es`` / ``eh`` its units in metres
    rest : (K, 3) rest positions, metres;  loc : (K, 3) the same in frame units;  full_rest : (V, 3) all
    tris : (F, 3) the mesh's triangles (indices into the whole mesh)
    nrm_world : (K, 3) unit rest normals;  nrm : (K, 3) the same in frame axes
    skin : (K,) 1 on outer skin and lids (not lips, eyes, teeth or the mouth), else 0
    front : (K,) skin facing forward, 0..1 (the back of the head lies at the same (x, y) as the forehead)
    points : every feature point (the optional ones estimated), metres
    """

    n: int
    idx: NDArray[np.int64]
    inside: NDArray[np.bool_]
    tris: NDArray[np.int64]
    fr: FaceFrame
    rest: F64
    loc: F64
    nrm_world: F64
    nrm: F64
    labels: NDArray[np.integer] | None
    skin: F64
    front: F64
    points: dict[str, F64]
    full_rest: F64

    @property
    def es(self) -> float:
        return self.fr.es

    @property
    def eh(self) -> float:
        return self.fr.eh

    def P(self, k: str) -> F64:  # noqa: N802 - FDP ids read as names
        """Feature point ``k`` in frame units."""
        q: F64 = self.fr.local(self.points[k])
        return q

    def nasolabial(self, sgn: float) -> F64:
        """The nasolabial fold's polyline (4, 2) in metres of the frame's (x, y), from above the nose wing
        down and out, past the mouth corner at a finger's width, to below it; ``sgn`` +1 left, -1 right."""
        ala, corner = ("9.1", "8.3") if sgn > 0 else ("9.2", "8.4")
        pa, pc = self.P(ala), self.P(corner)
        pts = np.array([[pa[0] + sgn * 0.03, pa[1] + 0.05],
                        [pa[0] + sgn * 0.10, pa[1] - 0.06],
                        [pc[0] + sgn * 0.13, pc[1] + 0.01],
                        [pc[0] + sgn * 0.10, pc[1] - 0.15]])
        out: F64 = pts * np.array([self.es, self.eh])
        return out

    def below_lid(self, sgn: float) -> tuple[F64, float, float]:
        """How far each box vertex lies below the lower lid's curve (through the eye corners and 3.3 /
        3.4), in eye separations (+ below), and the curve's inner and outer x (frame units, |x|)."""
        ks = ["3.11", "3.3", "3.7"] if sgn > 0 else ["3.12", "3.4", "3.8"]
        xs = np.array([self.P(k)[0] for k in ks]) * sgn
        ys = np.array([self.P(k)[1] for k in ks])
        lc = _quadratic(xs, ys)
        x_in, x_out = float(xs.min()), float(xs.max())
        below: F64 = (_poly(lc, np.clip(sgn * self.loc[:, 0], x_in, x_out)) - self.loc[:, 1]) * self.eh / self.es
        return below, x_in, x_out


def face_layout(rest: F64, faces: NDArray[np.integer], labels: NDArray[np.integer] | None,
                points: Mapping[str, F64]) -> FaceLayout | None:
    """:class:`FaceLayout` of rest positions (V, 3), triangles (F, 3), part labels (V,) or None and feature
    point positions (FDP id -> (3,)); None where the mesh is empty or lacks the feature points the face
    frame needs (a bare mesh: no regions, never an error)."""
    n = len(rest)
    if n == 0 or any(k not in points for k in REQUIRED):
        return None
    p = estimate_optional({k: np.asarray(v, dtype=np.float64) for k, v in points.items()})
    fr: FaceFrame = face_frame(p)
    tris = np.asarray(faces, dtype=np.int64)
    full_loc = fr.local(rest)
    inside = ((np.abs(full_loc[:, 0]) < 1.5) & (full_loc[:, 1] > -1.4) & (full_loc[:, 1] < 1.6)
              & (full_loc[:, 2] > -1.0))
    idx = np.flatnonzero(inside)
    # The normals of the box's vertices: every triangle around one of them touches the box.
    nrm_all = vertex_normals(rest, tris[inside[tris].any(axis=1)])
    lab = None if labels is None else np.asarray(labels)[idx]
    skin_ids = [PARTS.index(k) for k in ("skin", "lids") if k in PARTS]
    skin = np.ones(len(idx)) if lab is None else np.isin(lab, skin_ids).astype(np.float64)
    nrm = nrm_all[idx] @ fr.rot.T  # in frame axes
    # The frame's front is +z; the back of the head lies at the same (x, y) as the forehead.
    front = smoothstep(0.05, 0.45, nrm[:, 2]) * skin
    return FaceLayout(n, idx, inside, tris, fr, rest[idx], full_loc[idx], nrm_all[idx], nrm, lab, skin, front, p,
                      rest)


_layouts: weakref.WeakKeyDictionary[Face, FaceLayout | None] = weakref.WeakKeyDictionary()


def layout_of(face: Face) -> FaceLayout | None:
    """:func:`face_layout` of ``face``'s rest mesh, measured once per face object: the wrinkle regions and
    the secondary motion (:func:`facecore.bulges.bulge_rig`) are both placed from it."""
    if face not in _layouts:
        _layouts[face] = face_layout(face.rest, np.asarray(face.faces), face.labels,
                                     {k: face.rest[v] for k, v in face.landmarks.items()})
    return _layouts[face]


def build_wrinkle_rig(rest: F64, faces: NDArray[np.integer], labels: NDArray[np.integer] | None,
                      points: Mapping[str, F64]) -> WrinkleRig:
    """:class:`WrinkleRig` from rest positions (V, 3), triangles (F, 3), part labels (V,) or None and
    feature point positions (FDP id -> (3,)): :func:`wrinkle_rig_from` their layout."""
    return wrinkle_rig_from(len(rest), face_layout(rest, faces, labels, points))


def wrinkle_rig_from(n: int, lay: FaceLayout | None) -> WrinkleRig:
    """:class:`WrinkleRig` of a mesh of ``n`` vertices laid out as ``lay`` (None: no regions). Each region
    in numbered steps below; all offsets are in the face frame's units, so they transfer between heads."""
    masks = np.zeros((n, len(REGIONS)))
    phase = np.zeros((n, N_SLOTS, 2))
    if lay is None:
        return WrinkleRig(masks, phase)
    fr, es, eh, tris, idx, inside = lay.fr, lay.es, lay.eh, lay.tris, lay.idx, lay.inside
    p = lay.points
    rest, loc, nrm, front, skin = lay.rest, lay.loc, lay.nrm, lay.front, lay.skin
    x, y = loc[:, 0], loc[:, 1]
    ax = np.abs(x)
    col = {reg.name: i for i, reg in enumerate(REGIONS)}
    P = lay.P  # noqa: N806 - FDP ids read as names

    held = np.zeros((n, N_SLOTS), dtype=bool)  # a region of the slot already wrinkles the vertex
    claimed = np.zeros((n, N_SLOTS), dtype=bool)  # or lies around one

    def put(name: str, m: F64, s_: F64, t_: F64) -> None:
        """Region ``name``'s mask (on the box's vertices), and its slot's phase on the mask's support and
        the ring of vertices around it (where no other region of the slot claimed them first): every
        triangle with some amplitude then interpolates one region's phase, never two regions' phases."""
        reg = REGIONS[col[name]]
        m = np.clip(m, 0.0, 1.0) * reg.strength
        sel = np.zeros(n, dtype=bool)
        sel[idx] = m > 0.0
        ring = np.zeros(n, dtype=bool)
        ring[tris[sel[tris].any(axis=1)].ravel()] = True
        write = (sel | (ring & ~held[:, reg.slot] & ~claimed[:, reg.slot])) & inside
        w = write[idx]
        phase[idx[w], reg.slot, 0] = s_[w]
        phase[idx[w], reg.slot, 1] = t_[w]
        held[:, reg.slot] |= sel
        claimed[:, reg.slot] |= write
        masks[idx, col[name]] = m

    # 1. Forehead lines (frontalis): parallel to the brows near them, flatter higher up; from just above
    # the brows to short of the hairline (11.1 where given, else a typical forehead height).
    brow_x = np.array([abs(P(k)[0]) for k in ("4.1", "4.3", "4.5", "4.2", "4.4", "4.6")])
    brow_y = np.array([P(k)[1] for k in ("4.1", "4.3", "4.5", "4.2", "4.4", "4.6")])
    # An even curve in x (through the brow points at |x|): smooth across the midline, no kink in the lines.
    bc = _quadratic(brow_x * brow_x, brow_y)
    x_out = float(brow_x.max())
    xb = np.minimum(ax, x_out)
    yb = _poly(bc, xb * xb)
    yb0 = float(bc[0])
    top = float(P("11.1")[1]) if "11.1" in p else yb0 + 0.45
    height = max(top - yb0, 0.2)
    e = (y - yb) / height  # 0 at the brow, 1 at the hairline
    follow = np.clip(1.0 - e, 0.35, 1.0)  # lines higher up flatten out
    spacing = height / 5.0
    s0 = (y - yb0 - (yb - yb0) * follow) / spacing
    t0 = x * es / (spacing * eh)
    band = _win(e, 0.05, 0.2, 0.7, 0.9) * front
    inner_x = x / x_out  # 1 at the brows' outer ends
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        xs = sgn * inner_x
        inner = smoothstep(-0.25, 0.25, xs) * (1.0 - smoothstep(0.3, 0.65, xs))
        outer = smoothstep(0.3, 0.65, xs) * (1.0 - smoothstep(1.0, 1.25, xs))
        put(f"forehead_inner_{side}", inner * band, s0, t0)
        put(f"forehead_outer_{side}", outer * band, s0, t0)

    # 2. Glabellar lines (corrugator): one or two near-vertical furrows each side of the midline, between
    # the inner brow heads, from the root of the nose to a little above the brows.
    y_canthus = 0.5 * (P("3.11")[1] + P("3.12")[1])
    y_brow_in = 0.5 * (P("4.1")[1] + P("4.2")[1])
    x_brow_in = 0.5 * (abs(P("4.1")[0]) + abs(P("4.2")[0]))
    rise = y_brow_in - y_canthus
    g0, g1 = y_canthus + 0.3 * rise, y_brow_in + 0.4 * rise
    x_line, x_gap = 0.34 * x_brow_in, 0.26 * x_brow_in
    # The furrows lean in toward the nose a little, as the corrugators pull the brows together.
    # One broad furrow a side (the next one, 1.6 gaps out, lies where the mask fades).
    s1 = (ax - x_line + 0.12 * (g1 - y)) / (1.6 * x_gap)
    t1 = y * eh / (x_gap * es)
    vert = _win(y, g0 - 0.04, g0 + 0.04, g1 - 0.08, g1) * front
    across = _win(ax, 0.15 * x_brow_in, 0.25 * x_brow_in, 0.75 * x_brow_in, x_brow_in)
    put("glabella_l", across * vert * (x > 0), s1, t1)
    put("glabella_r", across * vert * (x < 0), s1, t1)

    # 3. Crow's feet (orbicularis oculi): lines fanning out from each outer eye corner (whichever of the
    # corner points lies further out), a little more upward further from the corner.
    for side, sgn, a, b in (("l", 1.0, "3.7", "3.11"), ("r", -1.0, "3.8", "3.12")):
        k_out = a if abs(P(a)[0]) > abs(P(b)[0]) else b
        dl = (rest - p[k_out]) @ fr.rot.T  # offset from the corner in frame axes, metres
        lat, up, back = sgn * dl[:, 0], dl[:, 1], -dl[:, 2]
        rad = np.sqrt(lat * lat + up * up + back * back) / es
        horiz = np.sqrt(lat * lat + back * back)
        ang = np.arctan2(up, np.where(lat > 0, horiz, -horiz))  # 0 straight out, + up
        take = (sgn * x > 0) & (rad < 0.6)
        # The corner's skin turns toward the side: accept normals facing out sideways as well as forward.
        side_front = smoothstep(-0.3, 0.1, nrm[:, 2]) * skin * (sgn * nrm[:, 0] > -0.2)
        m = (_win(rad, 0.06, 0.14, 0.32, 0.45) * _win(np.degrees(ang), -55.0, -35.0, 30.0, 50.0)
             * smoothstep(0.0, 0.5, lat / np.maximum(rad * es, 1e-9)) * side_front)
        put(f"crows_feet_{side}", m * take, (ang + 0.25 * rad) / np.radians(11.0), rad * 4.0)

    # 4. Procerus line: across the root of the nose, a little above the inner eye corners.
    y_p = y_canthus + 0.3 * rise
    sp = 0.07 * es / eh  # in eh units
    proc = (_win(ax, -1.0, 0.0, 0.45 * x_brow_in, 0.8 * x_brow_in)
            * _win(y, y_p - 2.0 * sp, y_p - 0.8 * sp, y_p + 0.8 * sp, y_p + 2.0 * sp) * front)
    put("procerus", proc, (y - y_p) / (2.2 * sp), x / 0.3)

    # 5. Nasolabial fold: from above the nose wing down and out, past the mouth corner at a finger's
    # width, to below it; one broad groove (s = 0 on the fold; |s| < 1/2 is kept).
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        pts_m = lay.nasolabial(sgn)
        dist, arc, walk = _polyline_distance(x * es, y * eh, pts_m)
        total = float(np.sum(np.hypot(*np.diff(pts_m, axis=0).T)))
        width = 0.16 * es
        take = (sgn * x > 0) & (dist < 2.0 * width)
        # The polyline runs downward, so its left is +x: signed + toward the cheek (away from the midline).
        signed = walk * sgn * dist
        s = signed / width
        along = _win(arc / total, -0.01, 0.12, 0.75, 1.0)
        m = (1.0 - smoothstep(0.3, 0.5, np.abs(s))) * along * front
        put(f"nasolabial_{side}", np.where(take, m, 0.0), s, arc / (0.3 * es))

    # 6. Lower lid folds: arcs under each lower lid (the curve through the eye corners and 3.3 / 3.4),
    # from a few millimetres below the lid margin into the upper cheek.
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        below, x_in, x_outr = lay.below_lid(sgn)
        xx = sgn * x
        take = (xx > 0) & (below > -0.05) & (below < 0.4)
        span = x_outr - x_in
        m = (_win(xx, x_in - 0.05 * span, x_in + 0.25 * span, x_outr - 0.05 * span, x_outr + 0.2 * span)
             * _win(below, 0.03, 0.06, 0.15, 0.21) * front) * 0.75
        put(f"lower_lid_{side}", m * take, (below - 0.09) / 0.07, xx / 0.25)

    # 7. Chin boss (mentalis): dimpled skin over the chin, around 2.10, split at the midline.
    c2 = P("2.10")
    y_lip = P("8.2")[1]
    ry = 0.55 * (y_lip - P("2.1")[1])
    ell = np.sqrt((x / 0.32) ** 2 + ((y - c2[1]) / max(ry, 1e-6)) ** 2)
    cell = 0.12 * es
    chin = (1.0 - smoothstep(0.6, 1.0, ell)) * front
    s3, t3 = x * es / cell, y * eh / cell
    put("chin_l", chin * smoothstep(-0.08, 0.08, x), s3, t3)
    put("chin_r", chin * (1.0 - smoothstep(-0.08, 0.08, x)), s3, t3)
    return WrinkleRig(masks, phase)

