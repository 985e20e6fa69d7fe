"""The rig template: every muscle, sphincter, hinge, mask and weight placed from MPEG-4 feature points.

This is what makes the model independent of the mesh (SPEC.md section 2, last paragraph): nothing here
knows the coordinates of any particular head. Each muscle's insertion and origin is a feature point (or a
blend of two) plus an offset measured in the face's own units, snapped to the skin and, for origins, sunk
under it toward the bone. The built-in head is rigged by this same template (``facecore.head``), and
``mien rig`` uses it for any mesh whose feature points are known.

Face frame and units (``FaceFrame``): x from the right pupil to the left (3.6 -> 3.5), y up from the chin
(2.1) to the eyes, orthogonalised, z = x cross y (out of the face). Offsets along x and z are in eye
separations ``es`` (ES0, 3.5 to 3.6), along y in eye-to-chin heights ``eh``. A head scaled anisotropically
therefore gets a rig scaled the same way.

Required feature points (``REQUIRED``) are the ones the template reads; the rest of SPEC.md section 3 is
optional (stored when given, used when present: 7.1 for the head pivot, 10.x for the jaw hinge, 8.5-8.8
and 2.10 refine the lips and chin, otherwise they are interpolated).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .deform import muscle_field, sphincter_field, vertex_normals
from .errors import MienError
from .face import PARTS
from .rig import Eye, Head, Hinge, Jaw, Muscle, Rig, Sphincter

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# Feature points the template cannot do without, in SPEC.md order.
REQUIRED: tuple[str, ...] = (
    "2.1", "2.2", "2.3", "3.1", "3.2", "3.3", "3.4", "3.5", "3.6", "3.7", "3.8", "3.11", "3.12",
    "4.1", "4.2", "4.3", "4.4", "4.5", "4.6", "8.1", "8.2", "8.3", "8.4", "9.3", "9.15",
)

# Parts that are skin for the muscles (everything the muscles may pull); the rest are rigid parts.
SKIN_PARTS: tuple[str, ...] = tuple(p for p in ("skin", "lids", "lips", "mouth", "brows") if p in PARTS)
EYE_PARTS: tuple[str, ...] = tuple(p for p in ("eye_l", "eye_r", "sclera", "iris", "pupil") if p in PARTS)

# Template constants (fractions of es / eh), tuned on the built-in head so that they reproduce its anatomy
# and then fixed: the template is one set of rules, not per-mesh numbers.
EYEBALL_DEPTH = 0.19  # eye centre behind the pupil, in es (12 mm for ES0 = 64 mm)
JAW_OPEN_DEG = 16.0  # jaw_open = 1 (SPEC.md: "1 = full opening"); incisors ~ 27 mm apart
LID_CLOSE_OVERSHOOT = 1.0  # the lid angle at closure 1 is exactly the rest opening


@dataclass(frozen=True)
class FaceFrame:
    """The face's own frame from its feature points: origin between the pupils, unit axes, units."""

    origin: F64
    ex: F64
    ey: F64
    ez: F64
    es: float  # eye separation (m)
    eh: float  # eye-to-chin height (m)

    @property
    def rot(self) -> F64:
        """(3, 3) rows ex, ey, ez: world -> frame directions."""
        return np.stack([self.ex, self.ey, self.ez])

    def local(self, p: F64) -> F64:
        """Points (..., 3) in frame units: (x / es, y / eh, z / es) relative to the origin."""
        q = (np.asarray(p) - self.origin) @ self.rot.T
        out: F64 = q / np.array([self.es, self.eh, self.es])
        return out

    def world_offset(self, d: object) -> F64:
        """An offset (dx [es], dy [eh], dz [es]) as a world vector."""
        dx, dy, dz = (float(v) for v in np.asarray(d, dtype=np.float64))
        out: F64 = self.ex * dx * self.es + self.ey * dy * self.eh + self.ez * dz * self.es
        return out


def face_frame(points: Mapping[str, F64]) -> FaceFrame:
    """The frame of :class:`FaceFrame` from feature point positions (needs 3.5, 3.6, 2.1)."""
    pl, pr, chin = (np.asarray(points[k], dtype=np.float64) for k in ("3.5", "3.6", "2.1"))
    ex = pl - pr
    es = float(np.linalg.norm(ex))
    if es <= 0:
        raise MienError("feature points 3.5 and 3.6 (the pupils) coincide")
    ex = ex / es
    mid = 0.5 * (pl + pr)
    up = mid - chin
    up = up - (up @ ex) * ex
    eh = float(np.linalg.norm(up))
    if eh <= 0:
        raise MienError("feature point 2.1 (chin) lies on the line through the pupils")
    ey = up / eh
    ez = np.cross(ex, ey)
    return FaceFrame(mid, ex, ey, ez, es, eh)


def _smoothstep(e0: float | F64, e1: float | F64, x: F64) -> F64:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: F64 = t * t * (3.0 - 2.0 * t)
    return out


class _Fitter:
    """Geometry queries on one mesh: snapping to the skin and sinking points toward the bone."""

    def __init__(self, rest: F64, faces: I64, labels: NDArray[np.int16], landmarks: Mapping[str, int]) -> None:
        self.rest = rest
        self.faces = faces
        self.labels = labels
        self.n = len(rest)
        skin_ids = [PARTS.index(p) for p in SKIN_PARTS]
        self.skin = np.isin(labels, skin_ids)
        if not self.skin.any():
            self.skin = np.ones(self.n, dtype=bool)
        self.normals = vertex_normals(rest, faces)
        self.p = {k: rest[v] for k, v in landmarks.items()}
        self.frame = face_frame(self.p)
        from scipy.spatial import cKDTree

        # The outer skin only (not the inside of the mouth or the eye pockets) for snapping muscle ends.
        outer = self.skin & ~np.isin(labels, [PARTS.index("mouth")])
        self.outer_idx = np.flatnonzero(outer)
        self.tree = cKDTree(rest[self.outer_idx])
        self.loc = self.frame.local(rest)

    def P(self, k: str) -> F64:  # noqa: N802 - FDP ids read as names
        out: F64 = self.p[k]
        return out

    def snap(self, q: F64) -> tuple[F64, F64]:
        """The outer-skin vertex nearest to ``q`` and its normal."""
        _, i = self.tree.query(q)
        v = int(self.outer_idx[int(i)])
        return self.rest[v].copy(), self.normals[v].copy()

    def point(self, anchor: F64, offset: tuple[float, float, float], depth: float = 0.0) -> F64:
        """``anchor`` plus a frame offset, snapped to the skin, then ``depth`` es under it (bone)."""
        q = anchor + self.frame.world_offset(offset)
        s, nrm = self.snap(q)
        out: F64 = s - nrm * depth * self.frame.es
        return out


def _mirror(pt: str) -> str:
    """The feature point on the other side (odd ids are the subject's left, SPEC.md section 3; 11.2/11.3
    are the exception: 11.2 is right, 11.3 left)."""
    g, i = pt.split(".")
    n = int(i)
    if g == "11":
        return {"2": "11.3", "3": "11.2"}.get(i, pt)
    pairs = {"2": [(4, 5), (6, 7), (8, 9)], "3": [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14)],
             "4": [(1, 2), (3, 4), (5, 6)], "5": [(1, 2), (3, 4)], "8": [(3, 4), (5, 6), (7, 8), (9, 10)],
             "9": [(1, 2), (4, 5), (6, 7), (13, 14)], "10": [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10)]}
    for a, b in pairs.get(g, []):
        if n == a:
            return f"{g}.{b}"
        if n == b:
            return f"{g}.{a}"
    return pt


@dataclass(frozen=True)
class _Spec:
    """One muscle of the subject's left side in the template (the right side mirrors it).

    Anchors are one FDP id or ``"a|b|t"``, the point t of the way from a to b; offsets are (dx [es] toward
    the subject's left, dy [eh] up, dz [es] out), dx flipping for the right side. ``depth`` sinks the origin
    under the skin toward the bone (es; negative lifts it a little off the skin, so the pull gathers the skin
    forward as well as toward the origin: the cheek's bunching in a smile). ``region`` is a product of
    ``_regions`` factors, ``@`` standing for the side. ``gain`` scales the whole field: the skin follows a
    muscle's shortening only partly, and the template's controls keep FACS intensity E at about the largest
    displacement an adult face shows (zygomatic: the mouth corner ~ 1 cm). ``start`` fades the field in
    from the origin over that fraction of the length, so the skin over the origin stays put; without it the
    window straightens Waters' inner falloff into an even shortening (see ``_muscle_window``).
    Anatomy after Waters (1987) and Gray's: origins on bone, insertions in skin.
    """

    name: str
    ins_anchor: str
    ins_offset: tuple[float, float, float]
    org_anchor: str
    org_offset: tuple[float, float, float]
    depth: float
    zone_deg: float
    falloff_end: float  # Rf / L (Rs = L: the field peaks at the insertion)
    region: str
    gain: float = 1.0
    start: float = 0.0


_MUSCLES_L: list[_Spec] = [
    _Spec("frontalis_inner", "4.1", (0.02, 0.10, 0.0), "4.1", (0.03, 0.50, 0.0), 0.08, 55.0, 1.45,
          "brow*inner@*top"),
    _Spec("frontalis_outer", "4.3|4.5|0.6", (0.0, 0.09, 0.0), "4.3|4.5|0.6", (-0.03, 0.48, 0.0), 0.08, 55.0, 1.45,
          "brow*outer@*top"),
    _Spec("corrugator", "4.3", (-0.02, 0.04, 0.0), "4.1", (-0.20, -0.08, 0.0), 0.10, 50.0, 1.7, "brow*half@"),
    _Spec("nasalis", "9.1", (-0.09, 0.13, 0.0), "9.1", (0.09, -0.07, 0.0), 0.05, 40.0, 1.5, "upper*side@"),
    _Spec("levator_labii_nasi", "9.1", (0.0, -0.02, 0.0), "3.11", (-0.02, -0.18, 0.0), 0.08, 32.0, 1.35,
          "upper*side@", gain=0.6),
    _Spec("levator_labii", "8.5", (0.0, 0.03, 0.0), "3.3", (-0.04, -0.22, 0.0), 0.10, 38.0, 1.35, "upper*side@",
          gain=0.7),
    _Spec("zygomatic_major", "8.3", (0.04, 0.01, 0.0), "5.3", (0.20, -0.06, 0.0), -0.12, 34.0, 1.3, "side@",
          gain=0.62, start=0.6),
    _Spec("risorius", "8.3", (0.04, 0.0, 0.0), "8.3", (0.62, 0.02, -0.55), 0.12, 36.0, 1.3, "side@",
          gain=0.6),
    _Spec("depressor_anguli", "8.3", (0.03, -0.03, 0.0), "8.3", (0.22, -0.40, 0.0), 0.12, 42.0, 1.3, "side@",
          gain=0.6),
    _Spec("depressor_labii", "8.7", (0.0, -0.02, 0.0), "8.7", (0.08, -0.30, 0.0), 0.08, 40.0, 1.35, "lower*half@",
          gain=0.75),
    _Spec("mentalis", "2.10", (0.06, -0.03, 0.0), "2.10", (0.05, 0.20, 0.0), 0.14, 40.0, 1.6, "lower*half@",
          gain=0.8),
]


def _anchor(fit: _Fitter, spec: str, side: int) -> F64:
    def pt(k: str) -> F64:
        k = k if side > 0 else _mirror(k)
        return fit.P(k)

    if "|" in spec:
        a, b, t = spec.split("|")
        out: F64 = (1 - float(t)) * pt(a) + float(t) * pt(b)
        return out
    return pt(spec)


def estimate_optional(points: dict[str, F64]) -> dict[str, F64]:
    """Fill in the optional feature points the template uses from the required ones (when not given)."""
    p = dict(points)
    for oc, c in (("8.5", "8.3"), ("8.6", "8.4")):
        if oc not in p:
            p[oc] = 0.5 * (p["8.1"] + p[c])
    for oc, c in (("8.7", "8.3"), ("8.8", "8.4")):
        if oc not in p:
            p[oc] = 0.5 * (p["8.2"] + p[c])
    for nos, sign in (("9.1", 1.0), ("9.2", -1.0)):
        if nos not in p:
            f = face_frame(p)
            p[nos] = p["9.15"] + f.ex * sign * 0.2 * f.es + f.ey * 0.06 * f.eh
    for ck, eye, sign in (("5.3", "3.7", 1.0), ("5.4", "3.8", -1.0)):
        if ck not in p:
            f = face_frame(p)
            p[ck] = p[eye] + f.ey * (-0.25 * f.eh) + f.ex * sign * 0.05 * f.es
    if "2.10" not in p:
        p["2.10"] = 0.5 * (p["2.1"] + p["8.2"])
    return p


def missing_required(landmarks: Mapping[str, object]) -> list[str]:
    return [k for k in REQUIRED if k not in landmarks]


def fit_rig(rest: F64, faces: I64, landmarks: Mapping[str, int], labels: NDArray[np.int16] | None = None,
            *, head_pivot: F64 | None = None) -> Rig:
    """Fit the template to a mesh.

    Parameters
    ----------
    rest : (V, 3) float64 rest positions, metres, any rigid frame (the face frame comes from the points)
    faces : (F, 3) int64 triangles
    landmarks : FDP id -> vertex index; must cover ``REQUIRED``
    labels : (V,) int16 indices into ``PARTS``; eyeballs (eye_l/eye_r or sclera/iris/pupil), teeth, gums and
        tongue get their rigid rigs when present; None means all skin
    head_pivot : (3,) the top of the spine (FDP 7.1) when known as an interior point; otherwise it is
        placed from 7.1 on the skin of the nape (or estimated from the ears / eyes)

    Returns the :class:`Rig`, validated.
    """
    missing = missing_required(landmarks)
    if missing:
        raise MienError(f"missing required feature points: {', '.join(missing)}")
    rest = np.asarray(rest, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    lab = np.zeros(len(rest), dtype=np.int16) if labels is None else np.asarray(labels, dtype=np.int16)
    fit = _Fitter(rest, faces, lab, landmarks)
    fit.p = estimate_optional(fit.p)
    fr = fit.frame
    n = len(rest)
    loc = fit.loc
    skin = fit.skin.astype(np.float64)

    # 1. regions: which side of the lip parting line, the brow (not the lower lid or the eyeball), the
    # subject's left and right halves, ... (``_regions``). Products of them, times a taper inside each
    # muscle's zone, are the muscles' windows (step 4).
    upper = _upper_side(fit)
    regions = _regions(fit, upper)

    # 2. linear muscles
    muscles: dict[str, Muscle] = {}
    region_of: dict[str, str] = {}
    gain: dict[str, tuple[float, float]] = {}
    for sp in _MUSCLES_L:
        io, oo = sp.ins_offset, sp.org_offset
        for side, suffix in ((1, "_l"), (-1, "_r")):
            ins = fit.point(_anchor(fit, sp.ins_anchor, side), (side * io[0], io[1], io[2]))
            org = fit.point(_anchor(fit, sp.org_anchor, side), (side * oo[0], oo[1], oo[2]), sp.depth)
            length = float(np.linalg.norm(ins - org))
            name = sp.name + suffix
            muscles[name] = Muscle(name, org, ins, sp.zone_deg, length, sp.falloff_end * length)
            region_of[name] = sp.region.replace("@", suffix)
            gain[name] = (sp.gain, sp.start)
    glab = 0.5 * (fit.P("4.1") + fit.P("4.2"))
    ins = _on_midline(fr, fit.point(glab, (0.0, 0.0, 0.0)))
    org = _on_midline(fr, fit.point(0.5 * (fit.P("3.11") + fit.P("3.12")), (0.0, -0.12, 0.0), 0.08))
    length = float(np.linalg.norm(ins - org))
    muscles["procerus"] = Muscle("procerus", org, ins, 48.0, length, 1.5 * length)
    region_of["procerus"] = "brow"
    muscles = {k: muscles[k] for k in sorted(muscles, key=_muscle_order)}

    # 3. sphincters
    mw = float(np.linalg.norm(fit.P("8.3") - fit.P("8.4")))
    mouth_c = 0.5 * (fit.P("8.1") + fit.P("8.2"))
    nose_to_mouth = float(abs((fit.P("9.15") - mouth_c) @ fr.ey))
    # Orbicularis oris: an ellipse reaching well past the corners, so the corners sit in its middle and the
    # purse narrows the mouth by about a third (an O or a U reads as round from the front, not open).
    sph = {"orbicularis_oris": Sphincter("orbicularis_oris", mouth_c - fr.ez * 0.05 * fr.es, fr.rot.copy(),
                                         np.array([1.25 * mw, 1.3 * nose_to_mouth]), 0.36 * fr.es, 0.62,
                                         0.18 * fr.es)}
    region_of["orbicularis_oris"] = "skin"
    eyes: dict[str, Eye] = {}
    eyelids: dict[str, Hinge] = {}
    eye_parts = np.isin(lab, [PARTS.index(p) for p in EYE_PARTS])
    for eye_side, s in (("l", 1.0), ("r", -1.0)):
        pup = fit.P("3.5" if s > 0 else "3.6")
        outer_c, inner_c = (fit.P("3.7"), fit.P("3.11")) if s > 0 else (fit.P("3.8"), fit.P("3.12"))
        width = float(np.linalg.norm(outer_c - inner_c))
        on_side = eye_parts & (loc[:, 0] * s > 0)
        centre = _eye_centre(fit, on_side, pup)
        # Orbicularis oculi: an ellipse over the orbit, a little wider than the fissure.
        # Its orbital part reaches the cheek and the brow: contracted (AU6) it lifts the cheek and the lower
        # lid, lowers the brow a little and gathers the skin at the outer corner; the small forward push is
        # the cheek bunching up.
        sph[f"orbicularis_oculi_{eye_side}"] = Sphincter(
            f"orbicularis_oculi_{eye_side}", pup + fr.ez * 0.02 * fr.es, fr.rot.copy(),
            np.array([1.3 * width, 1.2 * width]), 0.45 * fr.es, 0.6, 0.03 * fr.es)
        region_of[f"orbicularis_oculi_{eye_side}"] = "orbit"
        if on_side.any():
            eyes[eye_side] = Eye(centre, -fr.ex, fr.ey.copy(), on_side.astype(np.float64))
        eyelids[eye_side] = _eyelid(fit, eye_side, centre)
    regions["orbit"] = _orbit_mask(fit, eyelids)

    # 4. masks: every muscle and sphincter gets its own smooth window (region x a taper inside its zone
    # and falloff), packed into as few shared masks as their supports allow (see ``_pack_windows``).
    def region(spec: str) -> F64:
        out = skin.copy()
        for factor in spec.split("*"):
            out = out * regions[factor]
        return out

    windows = {k: region(region_of[k]) * _muscle_window(rest, m, *gain.get(k, (1.0, 0.0)))
               for k, m in muscles.items()}
    windows.update({k: region(region_of[k]) * _sphincter_window(rest, s_) for k, s_ in sph.items()})
    strength = {k: _field_strength(rest, m) for k, m in muscles.items()}
    strength.update({k: _field_strength(rest, s_) for k, s_ in sph.items()})
    masks, slot_of = _pack_windows(windows, strength)
    for k, m in muscles.items():
        m.mask = slot_of[k]
    for k, s_ in sph.items():
        s_.mask = slot_of[k]

    # 5. jaw, tongue, head
    hinge = jaw_hinge(fr, fit.p)
    jaw_w = _jaw_weights(fit, hinge, upper)
    jaw = Jaw(Hinge(hinge, fr.ex.copy(), jaw_w, JAW_OPEN_DEG), fr.ez.copy(), fr.ex.copy(), mw)
    tongue = _tongue(fit)
    pivot = head_pivot if head_pivot is not None else estimate_head_pivot(fr, fit.p)
    yb = float(loc[:, 1].min()) * fr.eh
    yp = float((pivot - fr.origin) @ fr.ey)
    ny = loc[:, 1] * fr.eh
    head_w = _smoothstep(yb + 0.15 * (yp - yb), yp + 0.1 * fr.eh, ny)
    head = Head(np.asarray(pivot, dtype=np.float64), np.stack([fr.ex, fr.ey, fr.ez], axis=1), head_w)
    rig = Rig(n, muscles, sph, jaw, eyelids, eyes, tongue, head, masks)
    rig.validate()
    return rig


# How many distinct masks the muscles and sphincters may use between them: the GPU deformation shader has
# this many per-vertex mask slots (app/render/packing.py, MAX_MASKS).
MASK_SLOTS = 16
# The fraction of a muscle's zone angle, and of its falloff beyond Rs, over which its window fades to 0.
WINDOW_EDGE = 0.5


def _muscle_window(rest: F64, m: Muscle, gain: float = 1.0, start: float = 0.0) -> F64:
    """(V,) a smooth window in [0, 1] for one Waters muscle: 1 in the core of its zone, fading to 0 at the
    zone angle and at the falloff end.

    Waters' angular and radial cosines reach 0 at the zone edge and at Rf with a corner (a slope that jumps
    to 0); at a contraction of 0.2 that corner is a strain jump of ~0.5, which shades as a hard crease
    across the cheek or the forehead. Multiplying by a smoothstep that is itself 0 there with zero slope
    makes the field C1 everywhere: the skin bends instead of folding. The model (SPEC.md section 2) is
    unchanged; only the mask carries the taper. ``gain`` and ``start``: see ``_Spec``.
    """
    axis = (m.insertion - m.origin) / m.length
    rel = rest - m.origin
    dist = np.linalg.norm(rel, axis=1)
    cos_b = np.clip((rel @ axis) / np.maximum(dist, 1e-12), -1.0, 1.0)
    beta = np.arctan2(np.sqrt(np.maximum(1.0 - cos_b * cos_b, 0.0)), cos_b)
    zone = np.radians(m.zone_deg)
    ang = 1.0 - _smoothstep((1.0 - WINDOW_EDGE) * zone, zone, beta)
    rs, rf = m.falloff_start, m.falloff_end
    rad = 1.0 - _smoothstep(rs + (1.0 - WINDOW_EDGE) * (rf - rs), rf, dist)
    if start > 0.0:
        rad = rad * _smoothstep(0.1 * start * m.length, start * m.length, dist)
    else:
        # Waters' inner falloff sin(pi D / 2 Rs) compresses the skin most at the origin (a strain of
        # c pi / 2), which folds it there; times this factor the field grows in proportion to D: the skin
        # over the muscle shortens evenly, by c, as the muscle does.
        xq = np.clip(0.5 * np.pi * dist / rs, 1e-6, 0.5 * np.pi)
        rad = rad * np.where(dist < rs, xq / np.sin(xq) * (2.0 / np.pi), 1.0)
    out: F64 = gain * ang * rad
    return out


def _sphincter_window(rest: F64, s: Sphincter) -> F64:
    """(V,) the same taper for an elliptical sphincter: fading to 0 at the ellipse and at the depth limit,
    where f = 1 - e and the depth cosine reach 0 with a corner."""
    q = (rest - s.centre) @ np.asarray(s.frame).T
    e = np.sqrt((q[:, 0] / s.semi_axes[0]) ** 2 + (q[:, 1] / s.semi_axes[1]) ** 2)
    out: F64 = (1.0 - _smoothstep(1.0 - 0.6 * WINDOW_EDGE, 1.0, e)) * (
        1.0 - _smoothstep((1.0 - WINDOW_EDGE) * s.depth, s.depth, np.abs(q[:, 2])))
    return out


# A muscle may share a mask slot with another whose window reaches into its own field only where that
# stray window adds less than a fraction of the muscle's own largest displacement: the first of these that
# lets every window fit (the built-in head: see tests/test_head_rig.py).
LEAK_LADDER = (0.03, 0.06, 0.1, 0.15, 0.25, 0.4, 0.6, 1.0, float("inf"))


def _field_strength(rest: F64, item: Muscle | Sphincter) -> F64:
    """(V,) the length of the muscle's or sphincter's own displacement per unit contraction, before any
    mask."""
    if isinstance(item, Muscle):
        d = muscle_field(rest, item.origin, item.insertion, item.zone_deg, item.falloff_start, item.falloff_end)
    else:
        d = sphincter_field(rest, item.centre, item.frame, item.semi_axes, item.depth, item.squeeze, item.pucker)
    out: F64 = np.linalg.norm(d, axis=1)
    return out


def _mirror_name(name: str) -> str:
    return name[:-2] + ("_r" if name.endswith("_l") else "_l") if name[-2:] in ("_l", "_r") else name


def _pack_windows(windows: Mapping[str, F64], strength: Mapping[str, F64]
                  ) -> tuple[dict[str, F64], dict[str, str]]:
    """Share mask slots between muscles whose windows stay out of each other's fields.

    A muscle's mask matters only where its own field acts (``strength`` > 0), so two muscles can share one
    mask, the sum of their windows, when the windows do not overlap and neither reaches into the other's
    field by more than a trace of that field (``LEAK_LADDER``: left and right brows, chin and forehead):
    each sees its own window.
    Left/right pairs are placed together, both in one slot or in two slots that mirror each other, so a
    symmetric head keeps an exactly symmetric rig; largest field first, ties by name (deterministic).
    A mesh that would need more than ``MASK_SLOTS`` gets the remaining windows merged, by maximum, into the
    slot they disturb least: slightly wider windows there rather than a rig that cannot be drawn.
    Returns the masks (name -> (V,)) and each muscle's / sphincter's mask name.
    """
    own = {n: float((strength[n] * windows[n]).max()) for n in windows}
    names = list(windows)
    sup = {n: windows[n] > 0.0 for n in names}
    # leak[(a, b)]: how much b's window would add to a's field, as a fraction of a's own largest pull.
    leak = {(x, y): float((strength[x] * windows[y]).max()) / max(own[x], 1e-12)
            for x in names for y in names if x != y}
    disjoint = {(x, y): not (sup[x] & sup[y]).any() for x in names for y in names if x != y}

    order = sorted(windows, key=lambda n: (-int((strength[n] > 0).sum()), n))
    items: list[list[str]] = []  # a left/right pair, or one midline muscle
    for name in order:
        partner = _mirror_name(name)
        if any(name in it for it in items):
            continue
        items.append([name, partner] if partner != name and partner in windows else [name])
    compat: dict[tuple[str, str], bool] = {}

    # Depth-first search for a placement in at most MASK_SLOTS slots (the first found, in a fixed order):
    # each item goes into an existing slot that mirrors itself (both of a pair, if they fit each other),
    # or a mirrored pair of slots (one member each), or opens a new slot or pair of slots.
    slots: list[list[str]] = []
    mirror_of: list[int] = []
    budget = [20000]

    def ok(k: int, members: list[str]) -> bool:
        return all(compat[(m, o)] for m in members for o in slots[k])

    def place(i: int) -> bool:
        if i == len(items):
            return True
        budget[0] -= 1
        if budget[0] < 0:
            return False
        it = items[i]
        self_fit = len(it) == 1 or compat[(it[0], it[1])]
        for k in range(len(slots)):
            if mirror_of[k] == k and self_fit and ok(k, it):
                slots[k] += it
                if place(i + 1):
                    return True
                del slots[k][-len(it):]
            elif len(it) == 2 and mirror_of[k] > k and ok(k, it[:1]) and ok(mirror_of[k], it[1:]):
                slots[k].append(it[0])
                slots[mirror_of[k]].append(it[1])
                if place(i + 1):
                    return True
                slots[k].pop()
                slots[mirror_of[k]].pop()
        if self_fit and len(slots) + 1 <= MASK_SLOTS:
            slots.append(list(it))
            mirror_of.append(len(slots) - 1)
            if place(i + 1):
                return True
            slots.pop()
            mirror_of.pop()
        if len(it) == 2 and len(slots) + 2 <= MASK_SLOTS:
            n0 = len(slots)
            slots.extend([[it[0]], [it[1]]])
            mirror_of.extend([n0 + 1, n0])
            if place(i + 1):
                return True
            del slots[-2:]
            del mirror_of[-2:]
        return False

    # The tightest tolerance that still fits: a trace of stray window first, then more, and at worst only
    # windows that do not overlap (what a summed mask needs at the very least).
    found = False
    for tol in LEAK_LADDER:
        compat.clear()
        compat.update({k: disjoint[k] and max(leak[k], leak[(k[1], k[0])]) <= tol for k in leak})
        slots.clear()
        mirror_of.clear()
        budget[0] = 20000
        if place(0):
            found = True
            break
    if not found:
        # No clean placement (a mesh unlike any face we know): one slot per window, then the last ones
        # merged, by maximum, into the slots they disturb least.
        slots = [[n] for it in items for n in it]
        mirror_of = list(range(len(slots)))
    # Too many: merge the last slots into the ones they disturb least (a mesh unlike any face we know).
    while len(slots) > MASK_SLOTS:
        extra = slots.pop()
        best = min(range(len(slots)), key=lambda k: sum(not compat[(a, b)] for a in extra for b in slots[k]))
        slots[best] += extra
    masks: dict[str, F64] = {}
    slot_of: dict[str, int] = {}
    for k, members in enumerate(slots):
        acc = np.zeros_like(next(iter(windows.values())))
        for m in members:
            clash = any(not compat[(m, o)] for o in members if o != m)
            acc = np.maximum(acc, windows[m]) if clash else acc + windows[m]
            slot_of[m] = k
        masks[f"window_{k}"] = np.clip(acc, 0.0, 1.0)
    return masks, {n: f"window_{k}" for n, k in slot_of.items()}


def _on_midline(fr: FaceFrame, p: F64) -> F64:
    """``p`` moved along the frame's x onto the midline (a midline muscle on a symmetric face stays
    exactly symmetric, whichever of two equally near vertices the snap found)."""
    out: F64 = p - ((p - fr.origin) @ fr.ex) * fr.ex
    return out


def _muscle_order(name: str) -> int:
    from .controls import MUSCLE_NAMES

    return MUSCLE_NAMES.index(name)


def jaw_hinge(fr: FaceFrame, p: Mapping[str, F64]) -> F64:
    """The temporomandibular joint axis point on the midline: the condyle sits just in front of the tragus,
    at its height. With the ears known that is 40 % of the way up the ear's front attachment line (10.9, the
    lower attachment, to 10.7, the upper one) and 0.06 es in front of it; else below and in front of the
    ears as estimated from the eyes (an average adult face).

    A hinge this far back and up swings the lips mostly down as the jaw opens (the lower incisors move
    about 0.85 down, 0.5 back) and the chin down and back along its arc about the condyle."""
    if "10.9" in p and "10.10" in p and "10.7" in p and "10.8" in p:
        low = 0.5 * (p["10.9"] + p["10.10"])
        high = 0.5 * (p["10.7"] + p["10.8"])
        out: F64 = low + 0.4 * (high - low) + fr.ez * 0.06 * fr.es
    elif "10.9" in p and "10.10" in p:
        out = 0.5 * (p["10.9"] + p["10.10"]) + fr.ez * 0.06 * fr.es + fr.ey * 0.15 * fr.eh
    else:
        out = fr.origin + fr.ez * (-1.12 * fr.es) + fr.ey * (-0.10 * fr.eh)
    # On the midline (x = 0 in the frame): the hinge axis is x, so only its y and z matter.
    out = out - ((out - fr.origin) @ fr.ex) * fr.ex
    return out


def estimate_head_pivot(fr: FaceFrame, p: Mapping[str, F64]) -> F64:
    """FDP 7.1, the top of the spine, from 7.1 on the nape skin (moved 0.75 es forward into the neck), or,
    without 7.1, below the ears / behind the mouth."""
    if "7.1" in p:
        q = p["7.1"] + fr.ez * 0.75 * fr.es
    elif "10.5" in p and "10.6" in p:
        q = 0.5 * (p["10.5"] + p["10.6"]) + fr.ey * (-0.22 * fr.eh) + fr.ez * (-0.25 * fr.es)
    else:
        q = fr.origin + fr.ey * (-0.55 * fr.eh) + fr.ez * (-1.35 * fr.es)
    out: F64 = q - ((q - fr.origin) @ fr.ex) * fr.ex
    return out


def _lip_line(fit: _Fitter) -> tuple[float, float, float, float]:
    """The lip parting curve in frame units, y = y0 + k x^2, least squares through the inner lip points
    (2.2/2.3 midpoint, 2.6/2.8 and 2.7/2.9 midpoints, the inner corners 2.4/2.5, when given; the outer
    corners 8.3/8.4 otherwise). Returns (y0, k, corner |x| [es], rest gap between the lips [m])."""
    fr = fit.frame
    p = fit.p
    pts = [0.5 * (p["2.2"] + p["2.3"])]
    for a, b in (("2.6", "2.8"), ("2.7", "2.9")):
        if a in p and b in p:
            pts.append(0.5 * (p[a] + p[b]))
    corners = [p[k] for k in ("2.4", "2.5") if k in p] or [p["8.3"], p["8.4"]]
    loc = fr.local(np.array(pts + corners))
    design = np.stack([np.ones(len(loc)), loc[:, 0] ** 2], axis=1)
    y0, k = np.linalg.lstsq(design, loc[:, 1], rcond=None)[0]
    xc = float(np.mean(np.abs(fr.local(np.array([p["8.3"], p["8.4"]]))[:, 0])))
    gap = float(abs((p["2.2"] - p["2.3"]) @ fr.ey))
    return float(y0), float(k), xc, gap


def _upper_side(fit: _Fitter) -> F64:
    """(V,) 1 above the lip parting line, 0 below.

    Between the lips the two sides are told apart by their normals: the underside of the upper lip faces
    down, the top of the lower lip up, however close together the lips are at rest; a height threshold
    alone would split a closed mouth's 0.3 mm gap only if the parting line were known that exactly.
    Elsewhere the height above the parting line decides, with a step that widens past the corners into
    the cheeks so the skin there follows both lips.
    """
    y0, k, xc, gap = _lip_line(fit)
    x, y = fit.loc[:, 0], fit.loc[:, 1]
    sep = (y - (y0 + k * np.minimum(x * x, xc * xc))) * fit.frame.eh
    beyond = np.maximum(np.abs(x) - 0.85 * xc, 0.0) * fit.frame.es
    width = max(0.5 * gap, 0.0005) + 0.9 * beyond
    out: F64 = _smoothstep(-width, width, sep)
    ny = fit.normals @ fit.frame.ey
    slit = (np.abs(sep) < 0.04 * fit.frame.es) & (np.abs(x) < xc) & (np.abs(ny) > 0.35)
    out[slit] = (ny[slit] < 0).astype(np.float64)
    return out


def _regions(fit: _Fitter, upper: F64) -> dict[str, F64]:
    """(V,) factors in [0, 1] the muscles' windows are made of (``_MUSCLES_L``, last column: a product such
    as ``"brow*inner@"``, ``@`` standing for the side ``_l`` / ``_r``).

    The brow's lateral factors are a partition of unity (inner + outer = 1 across the brow, left + right = 1
    at the midline), so both frontalis bellies of both sides together lift the forehead as one smooth sheet
    and a single one fades out over a finger's width, with no seam where two zones meet.
    """
    fr = fit.frame
    x, y = fit.loc[:, 0], fit.loc[:, 1]
    ones = np.ones(fit.n)
    y_brow = float(np.mean([fit.frame.local(fit.P(k))[1] for k in ("4.3", "4.4")]))
    reg: dict[str, F64] = {"skin": ones, "upper": upper, "lower": 1.0 - upper, "brow": _brow(fit)}
    for side, s in (("_l", 1.0), ("_r", -1.0)):
        xs = s * x
        half = _smoothstep(-0.08, 0.08, xs)
        medial = 1.0 - _smoothstep(0.30, 0.62, xs)
        reg[f"half{side}"] = half
        # Strictly this side (0 from the midline across): windows of the two sides then never overlap and
        # share a mask slot; for muscles that do not reach the midline anyway.
        reg[f"side{side}"] = _smoothstep(0.02, 0.15, xs)
        reg[f"inner{side}"] = half * medial
        reg[f"outer{side}"] = half * (1.0 - medial) * (1.0 - _smoothstep(0.85, 1.05, xs))
    # The forehead above the brows: the frontalis lifts the brows and the skin just above them; higher up
    # its pull fades out (the galea does not slide), so the skin gathers over a broad band, not at a point.
    reg["top"] = 1.0 - _smoothstep(y_brow + 0.12, y_brow + 0.42, y)
    del fr
    return reg


def _brow(fit: _Fitter) -> F64:
    """(V,) 1 over the forehead and brows, fading to 0 at the upper lid margin and below the eyes."""
    y = fit.loc[:, 1] * fit.frame.eh
    ym = 0.5 * (fit.frame.local(fit.P("3.1"))[1] + fit.frame.local(fit.P("3.2"))[1]) * fit.frame.eh
    yb = 0.5 * (fit.frame.local(fit.P("4.3"))[1] + fit.frame.local(fit.P("4.4"))[1]) * fit.frame.eh
    out: F64 = _smoothstep(ym + 0.05 * (yb - ym), ym + 0.6 * (yb - ym), y)
    return out


def _eye_centre(fit: _Fitter, eye_vertices: NDArray[np.bool_], pupil: F64) -> F64:
    """The eyeball's centre: a least-squares sphere through its sclera (or all its) vertices when the mesh
    has an eyeball, else EYEBALL_DEPTH behind the pupil."""
    fr = fit.frame
    if eye_vertices.sum() >= 10:
        sel = eye_vertices
        if "sclera" in PARTS:
            scl = eye_vertices & (fit.labels == PARTS.index("sclera"))
            if scl.sum() >= 10:
                sel = scl
        pts = fit.rest[sel]
        a = np.hstack([2 * pts, np.ones((len(pts), 1))])
        b = (pts ** 2).sum(axis=1)
        sol = np.linalg.lstsq(a, b, rcond=None)[0]
        c: F64 = sol[:3]
        return c
    out: F64 = pupil - fr.ez * EYEBALL_DEPTH * fr.es
    return out


def _elev(fit: _Fitter, centre: F64) -> tuple[F64, F64, F64]:
    """Per vertex, relative to an eye centre in the face frame: elevation about x (deg, + up, 0 straight
    ahead), the angle from the forward axis (deg) and the frame-x offset (m)."""
    fr = fit.frame
    v = (fit.rest - centre) @ fr.rot.T
    el = np.degrees(np.arctan2(v[:, 1], v[:, 2]))
    fwd = np.degrees(np.arctan2(np.hypot(v[:, 0], v[:, 1]), v[:, 2]))
    return el, fwd, v[:, 0]


def _eyelid(fit: _Fitter, side: str, centre: F64) -> Hinge:
    """The upper lid: a hinge about the eye's horizontal axis through its centre, turning by the rest
    opening angle (3.1 to 3.3 seen from the centre) at closure 1.

    Rotating about the eyeball's own centre keeps every lid vertex at its distance from the centre, so a
    lid shaped around the eyeball cannot enter it. Across the fissure the weight is the opening there over
    the opening in the middle (0 at the corners), so the whole margin meets the lower lid, not just 3.1.
    """
    fr = fit.frame
    up, lo = ("3.1", "3.3") if side == "l" else ("3.2", "3.4")
    outer_c, inner_c = (fit.P("3.7"), fit.P("3.11")) if side == "l" else (fit.P("3.8"), fit.P("3.12"))
    el, fwd, xo = _elev(fit, centre)
    e_up = float(_elev_point(fr, centre, fit.P(up)))
    e_lo = float(_elev_point(fr, centre, fit.P(lo)))
    angle = (e_up - e_lo) * LID_CLOSE_OVERSHOOT
    xi = float((inner_c - centre) @ fr.ex)
    xe = float((outer_c - centre) @ fr.ex)
    x_mid = float((fit.P(up) - centre) @ fr.ex)
    dist = np.linalg.norm(fit.rest - centre, axis=1)
    r_lid = float(np.linalg.norm(fit.P(up) - centre))
    yo = (fit.rest - centre) @ fr.ey
    heights = (float((inner_c - centre) @ fr.ey), float((fit.P(up) - centre) @ fr.ey),
               float((fit.P(lo) - centre) @ fr.ey), float((outer_c - centre) @ fr.ey))
    across, along = _lid_profile(fit, el, fwd, xo, yo, dist, r_lid, (xi, x_mid, xe), heights, (e_up, e_lo))
    along = along * (1.0 - _smoothstep(e_up + 24.0, e_up + 44.0, el))  # fading to 0 toward the brow
    near = 1.0 - _smoothstep(r_lid + 0.03 * fr.es, r_lid + 0.09 * fr.es, dist)
    front = 1.0 - _smoothstep(70.0, 95.0, fwd)  # the back of the eye pocket stays put
    w = across * along * near * front * fit.skin
    axis = fr.ex.copy()
    return Hinge(centre.copy(), axis, w, angle)


def _lid_profile(fit: _Fitter, el: F64, fwd: F64, xo: F64, yo: F64, dist: F64, r_lid: float,
                 xs: tuple[float, float, float], hs: tuple[float, float, float, float],
                 es: tuple[float, float]) -> tuple[F64, F64]:
    """Per vertex: ``across``, the lid angle it needs over the angle at 3.1, and ``along``, 1 on the upper
    lid and 0 on the lower one, from the margins measured column by column across the fissure.

    Measured on the mesh where the lid opening is a hole: per column across the eye, the lowest elevation of
    the upper lid's edge (``m_up``) and the highest of the lower lid's (``m_lo``), told apart by their height
    against the line through the corners and the middle of the fissure (heights, not elevations: near the
    corners the eye centre is nearly level with the skin and elevations there are meaningless).
    ``across`` = (m_up - m_lo) / (opening at 3.1), so the whole margin lands on the lower lid, corners
    included; ``along`` switches between the two margins of the same column (a fixed elevation would leave
    the upper margin behind near the corners, where it is low, and tear it). A mesh with no hole there (the
    eye skinned over) gets an almond profile instead.
    """
    xi, x_mid, xe = xs
    h_in, h_up, h_lo, h_out = hs
    e_up, e_lo = es
    lo_x, hi_x = min(xi, xe), max(xi, xe)
    ring = fit.skin & (np.abs(dist - r_lid) < 0.05 * fit.frame.es) & (fwd < 65.0)
    # The fissure's middle line: through the corners and midway between 3.1 and 3.3 (height vs frame-x).
    xk = np.array([xi, x_mid, xe])
    hk = np.array([h_in, 0.5 * (h_up + h_lo), h_out])
    order = np.argsort(xk)

    def mid_at(xq: F64) -> F64:
        out: F64 = np.interp(xq, xk[order], hk[order])
        return out

    nb = 28
    edges = np.linspace(lo_x, hi_x, nb + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    m_up = np.full(nb, np.nan)
    m_lo = np.full(nb, np.nan)
    mid_v = mid_at(xo)
    half_w = 0.03 * fit.frame.es  # overlapping columns, each wider than the mesh spacing
    for b in range(nb):
        col = ring & (np.abs(xo - centres[b]) < half_w) & (xo > lo_x) & (xo < hi_x)
        upv, lov = el[col & (yo > mid_v)], el[col & (yo <= mid_v)]
        if upv.size and lov.size:
            m_up[b], m_lo[b] = upv.min(), lov.max()
    ok = np.isfinite(m_up) & (m_up > m_lo)
    angle = e_up - e_lo
    at_mid = float(np.interp(x_mid, centres[ok], (m_up - m_lo)[ok])) if ok.sum() >= 5 else 0.0
    if at_mid > 0.5 * angle:
        # Smooth the measured margins (a 3-bin running mean): one jagged vertex must not crease the lid.
        def smooth(v: F64) -> F64:
            vv = v[ok]
            pad = np.concatenate([vv[:1], vv, vv[-1:]])
            out: F64 = (pad[:-2] + pad[1:-1] + pad[2:]) / 3.0
            return out

        cu, up_s, lo_s = centres[ok], smooth(m_up), smooth(m_lo)
        # Beyond the outermost measured columns the opening closes to the corners.
        cu = np.concatenate([[lo_x], cu, [hi_x]])
        ends = [0.5 * (up_s[0] + lo_s[0]), 0.5 * (up_s[-1] + lo_s[-1])]
        up_s = np.concatenate([[ends[0]], up_s, [ends[1]]])
        lo_s = np.concatenate([[ends[0]], lo_s, [ends[1]]])
        mu = np.interp(xo, cu, up_s)
        ml = np.interp(xo, cu, lo_s)
        gap = np.maximum(mu - ml, 0.0)
        # Normalised by the smoothed opening at 3.1's column: that column turns by exactly the hinge angle.
        ref = float(np.interp(x_mid, cu, up_s) - np.interp(x_mid, cu, lo_s))
        inside = (xo > lo_x) & (xo < hi_x)
        across: F64 = np.where(inside, np.clip(gap / max(ref, 1e-6), 0.0, 1.1), 0.0)
        g = np.maximum(gap, 2.0)
        along: F64 = _smoothstep(ml + 0.3 * g, mu - 0.05 * g, el)
        return across, along
    u = np.where((xo - x_mid) * (xi - x_mid) > 0, (xo - xi) / (x_mid - xi), (xe - xo) / (xe - x_mid))
    prof: F64 = np.clip(np.sin(0.5 * np.pi * np.clip(u, 0.0, 1.0)) ** 0.6, 0.0, 1.1)
    return prof, _smoothstep(e_up - 6.0, e_up - 2.0, el)


def _elev_point(fr: FaceFrame, centre: F64, p: F64) -> float:
    v = fr.rot @ (p - centre)
    return float(np.degrees(np.arctan2(v[1], v[2])))


def _orbit_mask(fit: _Fitter, eyelids: Mapping[str, Hinge]) -> F64:
    """(V,) where orbicularis oculi may pull: the skin around the eyes, eased off right at the lid margins
    so a squint narrows the eye without pushing the margins into the eyeball, and off altogether on the skin
    that lines the eye pocket inside the lids (it lies a hair from the eyeball)."""
    w = np.ones(fit.n)
    fr = fit.frame
    for side, h in eyelids.items():
        up = fit.P("3.1" if side == "l" else "3.2")
        r_lid = float(np.linalg.norm(up - h.pivot))
        d = np.linalg.norm(fit.rest - h.pivot, axis=1)
        w = w * (0.35 * _smoothstep(r_lid - 0.03 * fr.es, r_lid, d)
                 + 0.65 * _smoothstep(r_lid - 0.005 * fr.es, r_lid + 0.08 * fr.es, d))
    return w


def _jaw_weights(fit: _Fitter, hinge: F64, upper: F64) -> F64:
    """(V,) the jaw weight: 1 on the lower lip, chin, lower teeth and gums and the tongue, 0 on the upper
    face, smooth over the cheeks and down the throat.

    In the side view, the skin below the line from the hinge to the mouth corner rides with the jaw; near
    the lips the lip parting line decides sharply (``upper``), farther out the blend widens to ~15 degrees.
    """
    fr = fit.frame
    rel = (fit.rest - hinge) @ fr.rot.T
    ang = np.degrees(np.arctan2(rel[:, 1], rel[:, 2]))
    c = fr.rot @ (0.5 * (fit.P("8.3") + fit.P("8.4")) - hinge)
    corner = float(np.degrees(np.arctan2(c[1], c[2]))) - 1.5
    below = 1.0 - _smoothstep(corner - 14.0, corner + 12.0, ang)
    # The neck below the chin and the nape follow the head, not the jaw.
    throat = _smoothstep(-118.0, -68.0, ang)
    behind = _smoothstep(-0.15 * fr.es, 0.35 * fr.es, rel[:, 2])
    far = below * throat * behind
    # Blend from the sharp lip rule (around the mouth) to the wide one (cheeks).
    _, _, xc, _ = _lip_line(fit)
    x, z = fit.loc[:, 0], fit.loc[:, 2]
    zc = float(fit.frame.local(fit.P("8.3"))[2])
    near_mouth = (1.0 - _smoothstep(0.9 * xc, 1.6 * xc, np.abs(x))) * _smoothstep(zc - 0.55, zc - 0.25, z)
    near_mouth = near_mouth * _smoothstep(-1.05, -0.85, fit.loc[:, 1] - float(fit.frame.local(fit.P("2.1"))[1]))
    # Toward the corners the two lips share the jaw's motion: the lower lip's weight falls and the upper
    # lip's (near the parting line) rises to meet at a half at the commissure, so the open mouth is an oval
    # with pinched corners instead of a box whose sides are the slit's end walls.
    y0, k, _, _ = _lip_line(fit)
    sep = (fit.loc[:, 1] - (y0 + k * np.minimum(x * x, xc * xc))) * fr.eh
    c = _smoothstep(0.45, 1.05, np.abs(x) / xc) * (1.0 - _smoothstep(0.0, 0.12 * fr.es, np.abs(sep)))
    lips = (1.0 - upper) * (1.0 - 0.5 * c) + upper * 0.5 * c
    w = near_mouth * lips + (1.0 - near_mouth) * far
    w = w * fit.skin
    lab = fit.labels
    for part in ("lower_teeth", "tongue"):
        w[lab == PARTS.index(part)] = 1.0
    # Gums: the lower ones (below the lip line) ride with the jaw.
    gums = lab == PARTS.index("gums")
    w[gums] = 1.0 - np.round(upper[gums]) if gums.any() else w[gums]
    out: F64 = np.clip(w, 0.0, 1.0)
    return out


def _tongue(fit: _Fitter) -> Hinge | None:
    """The tongue tip's hinge: about the tongue root (its back end), angle enough to lift the tip to the
    palate (the upper gum line), weight growing toward the tip."""
    t = fit.labels == PARTS.index("tongue")
    if t.sum() < 10:
        return None
    fr = fit.frame
    loc = (fit.rest - fr.origin) @ fr.rot.T
    zt = loc[t, 2]
    root_z, tip_z = float(zt.min()), float(zt.max())
    mid_y = float(np.median(loc[t, 1]))
    root = fr.origin + fr.ez * root_z + fr.ey * mid_y
    gums = fit.labels == PARTS.index("gums")
    palate_y = float(loc[gums, 1].max()) if gums.any() else mid_y + 0.25 * fr.es
    tip_y = float(loc[t, 1][np.argmax(zt)])
    length = tip_z - root_z
    angle = float(np.degrees(np.arctan2(palate_y - tip_y, length)))
    w = np.zeros(fit.n)
    w[t] = np.clip((zt - root_z) / length, 0.0, 1.0) ** 1.3
    return Hinge(root, -fr.ex.copy(), w, max(angle, 5.0))
