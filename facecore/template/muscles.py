"""The muscle table: where every linear muscle and sphincter sits, as named fields.

Each linear muscle of the subject's left side is a :class:`MuscleSpec` (the right side mirrors it; the
procerus sits on the midline). Its insertion (skin) and origin (bone) are :class:`Attachment` s: an
:class:`Anchor` (a feature point, or a point between two), plus an :class:`Offset` in the face's own units
(:mod:`.frame`), snapped to the skin and, for origins, sunk ``depth`` under it toward the bone. Anatomy
after Waters (1987) and Gray's: origins on bone, insertions in skin. The numbers were tuned on the built-in
head so that they reproduce its anatomy and then fixed: the template is one set of rules, not per-mesh
numbers.

``window`` names the region factors (:func:`.regions.regions`) whose product, times a taper inside the
muscle's zone (:mod:`.windows`), is the muscle's mask. A factor in :data:`SIDED_FACTORS` comes in a left
and a right version and is read for the muscle's own side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..controls import MUSCLE_NAMES
from ..rig import Muscle, Sphincter
from .fitter import Fitter
from .frame import mirror_fdp, on_midline

F64 = NDArray[np.float64]

# Region factors that exist once per side (``half_l`` / ``half_r``, ...); the others cover the whole face.
SIDED_FACTORS: frozenset[str] = frozenset({"half", "side", "inner", "outer"})


@dataclass(frozen=True)
class Anchor:
    """A feature point of the subject's left side (or the midline), or the point ``t`` of the way from it
    ``toward`` a second one. The right side reads the mirrored points (:func:`.frame.mirror_fdp`)."""

    fdp: str
    toward: str | None = None
    t: float = 0.0


@dataclass(frozen=True)
class Offset:
    """A frame offset: ``dx`` eye separations toward the subject's left (flipped for the right side),
    ``dy`` eye-to-chin heights up, ``dz`` eye separations out of the face."""

    dx: float = 0.0
    dy: float = 0.0
    dz: float = 0.0


@dataclass(frozen=True)
class Attachment:
    """An attachment point: ``anchor`` + ``offset``, snapped to the outer skin, then ``depth`` eye
    separations under it along the skin normal (toward the bone; negative lifts it a little off the skin)."""

    anchor: Anchor
    offset: Offset = field(default_factory=Offset)
    depth: float = 0.0


@dataclass(frozen=True)
class Reach:
    """A feature point the muscle's field must cover: the falloff ends at least ``margin`` times the
    distance from the origin to it, so the point stays in the full field however far the head's
    curvature puts it (the outer brow wraps around the temple on some heads)."""

    fdp: str
    margin: float


@dataclass(frozen=True)
class MuscleSpec:
    """One Waters linear muscle of the template.

    ``zone_deg`` is the zone angle, ``falloff_end`` Rf as a fraction of the muscle's length (Rs is the
    length: the field peaks at the insertion). ``gain`` scales the whole field: the skin follows a muscle's
    shortening only partly, and the template's controls keep FACS intensity E at about the largest
    displacement an adult face shows (zygomatic: the mouth corner ~ 1 cm). ``start`` fades the field in
    from the origin over that fraction of the length, so the skin over the origin stays put; without it the
    window straightens Waters' inner falloff into an even shortening (:func:`.windows.muscle_window`).
    ``midline``: one muscle on the midline (no ``_l`` / ``_r``), its ends moved onto it. ``reach``: see
    :class:`Reach`.
    """

    name: str
    insertion: Attachment
    origin: Attachment
    zone_deg: float
    falloff_end: float
    window: tuple[str, ...]
    gain: float = 1.0
    start: float = 0.0
    midline: bool = False
    reach: Reach | None = None


@dataclass(frozen=True)
class SphincterSpec:
    """One elliptical sphincter: its centre ``centre`` (a frame offset, :class:`Offset`, dx flipping for
    the right side) from its anchor, ``semi_axes`` in multiples of its own reference widths (see
    :func:`place_sphincters`), ``depth`` and ``pucker`` in eye separations, ``squeeze`` the fraction of the
    in-plane offset it pulls in at 1."""

    name: str
    centre: Offset
    semi_axes: tuple[float, float]
    depth: float
    squeeze: float
    pucker: float
    window: tuple[str, ...]


def _at(fdp: str, toward: str | None = None, t: float = 0.0, dx: float = 0.0, dy: float = 0.0,
        dz: float = 0.0, depth: float = 0.0) -> Attachment:
    return Attachment(Anchor(fdp, toward, t), Offset(dx, dy, dz), depth)


# The subject's left side; the right mirrors it. Origins sit ``depth`` under the skin; the zygomatic's is
# lifted a little off it, so the pull gathers the skin forward as well as toward the origin (the cheek's
# bunching in a smile).
MUSCLES_L: tuple[MuscleSpec, ...] = (
    MuscleSpec("frontalis_inner", insertion=_at("4.1", dx=0.02, dy=0.10),
               origin=_at("4.1", dx=0.03, dy=0.50, depth=0.08), zone_deg=55.0, falloff_end=1.45,
               window=("brow", "inner", "top"), gain=0.8),
    MuscleSpec("frontalis_outer", insertion=_at("4.3", "4.5", 0.6, dy=0.09),
               origin=_at("4.3", "4.5", 0.6, dx=-0.03, dy=0.48, depth=0.08), zone_deg=55.0, falloff_end=1.45,
               window=("brow", "outer", "top"), gain=0.85, reach=Reach("4.5", 1.2)),
    MuscleSpec("corrugator", insertion=_at("4.3", dx=-0.02, dy=0.04),
               origin=_at("4.1", dx=-0.20, dy=-0.20, depth=-0.05), zone_deg=50.0, falloff_end=1.7,
               window=("brow", "half"), gain=0.55),
    MuscleSpec("nasalis", insertion=_at("9.1", dx=-0.09, dy=0.13),
               origin=_at("9.1", dx=0.09, dy=-0.07, depth=0.05), zone_deg=40.0, falloff_end=1.5,
               window=("upper", "side")),
    MuscleSpec("levator_labii_nasi", insertion=_at("9.1", "8.5", 0.65),
               origin=_at("3.11", dx=-0.02, dy=-0.18, depth=-0.02), zone_deg=36.0, falloff_end=1.6,
               window=("upper", "side"), gain=0.65),
    MuscleSpec("levator_labii", insertion=_at("8.5", dy=0.03),
               origin=_at("3.3", dx=-0.12, dy=-0.22, depth=0.0), zone_deg=38.0, falloff_end=1.35,
               window=("upper", "side"), gain=0.8),
    MuscleSpec("zygomatic_major", insertion=_at("8.3", dx=0.04, dy=0.01),
               origin=_at("5.3", dx=0.20, dy=-0.06, depth=-0.12), zone_deg=34.0, falloff_end=1.3,
               window=("side",), gain=0.8, start=0.6),
    MuscleSpec("risorius", insertion=_at("8.3", dx=0.04),
               origin=_at("8.3", dx=0.62, dy=0.02, dz=-0.55, depth=0.12), zone_deg=36.0, falloff_end=1.3,
               window=("side",), gain=0.6),
    MuscleSpec("depressor_anguli", insertion=_at("8.3", dx=0.03, dy=-0.03),
               origin=_at("8.3", dx=0.22, dy=-0.40, depth=0.12), zone_deg=42.0, falloff_end=1.3,
               window=("side",), gain=0.6),
    MuscleSpec("depressor_labii", insertion=_at("8.7", dy=-0.02),
               origin=_at("8.7", dx=0.08, dy=-0.30, depth=0.08), zone_deg=40.0, falloff_end=1.35,
               window=("lower", "half"), gain=0.75),
    MuscleSpec("mentalis", insertion=_at("2.10", dx=0.06, dy=-0.03),
               origin=_at("2.10", dx=0.05, dy=0.20, depth=0.14), zone_deg=40.0, falloff_end=1.6,
               window=("lower", "half"), gain=0.8),
)

# Between the brows, pulling the skin there down toward the nasal bone.
PROCERUS = MuscleSpec("procerus", insertion=_at("4.1", "4.2", 0.5),
                      origin=_at("3.11", "3.12", 0.5, dy=-0.12, depth=0.08), zone_deg=48.0, falloff_end=1.5,
                      window=("brow",), midline=True)

# Orbicularis oris: an ellipse reaching well past the corners (semi-axes in mouth widths 8.3-8.4 and
# nose-to-mouth heights), so the corners sit in its middle and the purse narrows the mouth by about a
# third (an O or a U reads as round from the front, not open).
ORBICULARIS_ORIS = SphincterSpec("orbicularis_oris", centre=Offset(dz=-0.05), semi_axes=(1.25, 1.3), depth=0.36,
                                 squeeze=0.62, pucker=0.18, window=("skin",))
# Orbicularis oculi: an ellipse over the orbit, a little wider than the fissure (semi-axes in fissure
# widths, 3.7-3.11). Its orbital part reaches the cheek and the brow: contracted (AU6) it lifts the cheek and
# the lower lid, lowers the brow a little and gathers the skin at the outer corner; the small forward push
# is the cheek bunching up.
ORBICULARIS_OCULI = SphincterSpec("orbicularis_oculi", centre=Offset(dx=0.094, dy=0.05, dz=0.02),
                                  semi_axes=(1.35, 0.5), depth=0.45,
                                  squeeze=0.5, pucker=0.03, window=("orbit",))


def side_factors(window: tuple[str, ...], suffix: str) -> tuple[str, ...]:
    """The region factor names of ``window`` for one side (``"_l"``, ``"_r"``, or ``""`` on the midline)."""
    return tuple(f + suffix if f in SIDED_FACTORS else f for f in window)


def _anchor(fit: Fitter, a: Anchor, side: int) -> F64:
    def pt(k: str) -> F64:
        return fit.P(k if side > 0 else mirror_fdp(k))

    if a.toward is not None:
        out: F64 = (1 - a.t) * pt(a.fdp) + a.t * pt(a.toward)
        return out
    return pt(a.fdp)


def _attach(fit: Fitter, at: Attachment, side: int) -> F64:
    o = at.offset
    return fit.point(_anchor(fit, at.anchor, side), (side * o.dx, o.dy, o.dz), at.depth)


def place_muscles(fit: Fitter) -> tuple[dict[str, Muscle], dict[str, MuscleSpec], dict[str, tuple[str, ...]]]:
    """The 23 linear muscles on the mesh, in control order: ``(muscles, spec of each, window factors of
    each)``. Rs is each muscle's length, Rf ``falloff_end`` lengths."""
    muscles: dict[str, Muscle] = {}
    spec_of: dict[str, MuscleSpec] = {}
    window_of: dict[str, tuple[str, ...]] = {}
    for sp in (*MUSCLES_L, PROCERUS):
        sides = ((1, ""),) if sp.midline else ((1, "_l"), (-1, "_r"))
        for side, suffix in sides:
            ins = _attach(fit, sp.insertion, side)
            org = _attach(fit, sp.origin, side)
            if sp.midline:
                ins, org = on_midline(fit.frame, ins), on_midline(fit.frame, org)
            length = float(np.linalg.norm(ins - org))
            falloff_end = sp.falloff_end * length
            if sp.reach is not None:
                target = fit.P(sp.reach.fdp if side > 0 else mirror_fdp(sp.reach.fdp))
                falloff_end = max(falloff_end, sp.reach.margin * float(np.linalg.norm(target - org)))
            name = sp.name + suffix
            muscles[name] = Muscle(name, org, ins, sp.zone_deg, length, falloff_end)
            spec_of[name] = sp
            window_of[name] = side_factors(sp.window, suffix)
    order = sorted(muscles, key=MUSCLE_NAMES.index)
    return {k: muscles[k] for k in order}, spec_of, window_of


def _sphincter(fit: Fitter, sp: SphincterSpec, name: str, anchor: F64, widths: tuple[float, float],
               side: float = 1.0) -> Sphincter:
    fr = fit.frame
    c = sp.centre
    return Sphincter(name, anchor + fr.world_offset((side * c.dx, c.dy, c.dz)), fr.rot.copy(),
                     np.array([sp.semi_axes[0] * widths[0], sp.semi_axes[1] * widths[1]]), sp.depth * fr.es,
                     sp.squeeze, sp.pucker * fr.es)


def place_sphincters(fit: Fitter) -> tuple[dict[str, Sphincter], dict[str, tuple[str, ...]]]:
    """The three sphincters (mouth, left eye, right eye) and their window factors.

    The mouth's ellipse is centred between 8.1 and 8.2, its semi-axes in the mouth width (8.3-8.4) and the
    nose-to-mouth height (9.15 to that centre); each eye's on its pupil, in its fissure width (outer to
    inner corner).
    """
    fr = fit.frame
    mw = float(np.linalg.norm(fit.P("8.3") - fit.P("8.4")))
    mouth_c = 0.5 * (fit.P("8.1") + fit.P("8.2"))
    nose_to_mouth = float(abs((fit.P("9.15") - mouth_c) @ fr.ey))
    oris = ORBICULARIS_ORIS
    sph = {oris.name: _sphincter(fit, oris, oris.name, mouth_c, (mw, nose_to_mouth))}
    window_of = {oris.name: oris.window}
    oculi = ORBICULARIS_OCULI
    for eye_side, s in (("l", 1.0), ("r", -1.0)):
        pup = fit.P("3.5" if s > 0 else "3.6")
        outer_c, inner_c = (fit.P("3.7"), fit.P("3.11")) if s > 0 else (fit.P("3.8"), fit.P("3.12"))
        width = float(np.linalg.norm(outer_c - inner_c))
        name = f"{oculi.name}_{eye_side}"
        sph[name] = _sphincter(fit, oculi, name, pup, (width, fr.eh), s)
        window_of[name] = side_factors(oculi.window, f"_{eye_side}")
    return sph, window_of
