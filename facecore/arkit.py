"""Apple ARKit's 52 face blendshapes as Mien face states, and the bounded solve back from controls.

ARKit (``ARFaceAnchor.BlendShapeLocation``) describes a face by 52 coefficients in [0, 1], each "the
movement of one feature relative to neutral". Unity and Unreal face capture, Live Link Face, VTuber tools
and three.js demos all speak it. Here every shape is a face state, made from FACS action units through
:mod:`facecore.facs` (the mapping ``mien au`` uses) where an AU exists, and from the jaw, eye and lid
controls directly where it is a rotation (the eye angles in degrees of the controls' ranges).

The table, :data:`SHAPES`, has one :class:`ArkitShape` per ARKit name, in Apple's order:

* ``facs``: the FACS code of the shape (``"L12E"``: AU12 on the subject's left at intensity E), summed
  through :func:`facecore.facs.au_state`. A one-sided AU whose controls include a midline one (procerus,
  orbicularis oris, the jaw) puts half of it on each side, so Left + Right is exactly the bilateral AU
  (``browDownLeft + browDownRight`` = AU4).
* ``extra``: controls added beyond the AUs: the jaw and eye rotations FACS codes as head/eye positions
  (AU29 and AU30 are not in ``mien au``), and the nearest approximation where Mien has no muscle.
* ``missing``: what the model cannot do for this shape (empty when the shape maps fully).

ARKit's Left/Right are the subject's own (the face anchor's frame: +x is the face's left), the same as
Mien's ``_l``/``_r`` and +x (SPEC.md section 1).

Directions and what they are for
--------------------------------
Forward (:func:`to_controls`): weights (K, 52) -> controls (K, 39), ``clamp(weights @ table)``. This is
what a Live Link take imports as, and what a character carrying the 52 morph targets of
``mien export --arkit`` looks like to first order: the muscle part of the model is linear in the
contractions (SPEC.md section 2), so a weighted sum of the muscle targets is the deformation of the
weighted sum of the states exactly; the rotations (jaw, eyes, lids) are linear to first order.

Inverse (:func:`from_controls`): controls (K, 39) -> weights (K, 52) in [0, 1], the bounded least-squares
fit of ``weights @ table`` to the controls, each control's residual measured in its own range (so degrees
and contractions weigh alike). This is what ``mien export --format livelink`` writes: the weights that
best reproduce the unit's controls. 52 shapes over 39 controls overlap (pucker and funnel both use the one
mouth sphincter, cheekSquint and eyeSquint both orbicularis oculi, eyeLookIn and eyeLookOut the same eye
angle with opposite signs), so among the weights that fit equally well the solve takes the fewest and
smallest (a small cost per unit of weight, :data:`SPARSITY`, dearer for the shapes Mien only approximates,
:data:`PENALTY`): of eyeLookIn and eyeLookOut one is 0, a blink stays a blink. Exporting
then importing gives back the controls the table can express; importing then exporting gives back
weights that were themselves a solve's answer (the table's canonical representatives), not arbitrary ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .controls import HI, INDEX, LO, N_CONTROLS, NAMES, SPAN
from .errors import MienError
from .facs import ACTION_UNITS, au_state, parse_facs

F64 = NDArray[np.float64]

__all__ = [
    "ARKIT_INDEX", "ARKIT_NAMES", "N_ARKIT", "PENALTY", "RIDGE", "SHAPES", "SPARSITY", "TABLE", "ArkitShape",
    "arkit_states", "from_controls", "mirror_name", "shape_state", "table_markdown", "table_rows", "to_controls",
]


@dataclass(frozen=True)
class ArkitShape:
    """One ARKit blendshape: its name, the FACS code it is made of, extra controls, what does not map."""

    name: str
    facs: str = ""
    extra: dict[str, float] = field(default_factory=dict)
    missing: str = ""
    au: str = ""  # the FACS AU a shape made from ``extra`` stands for, when ``mien au`` does not map it


# Apple's order (ARFaceAnchor.BlendShapeLocation, and ARKit's own enumeration: eyes left, eyes right, jaw,
# mouth, brows, cheeks, nose, tongue). Eye angles at full weight: 30 degrees, FACS AU61-64 at E.
_TABLE: list[ArkitShape] = [
    ArkitShape("eyeBlinkLeft", "L45E"),
    ArkitShape("eyeLookDownLeft", "L64E", {"eyelid_l": 0.15}),  # the upper lid follows the eye down
    ArkitShape("eyeLookInLeft", "L62E"),  # the left eye toward the nose: to the subject's right
    ArkitShape("eyeLookOutLeft", "L61E"),
    ArkitShape("eyeLookUpLeft", "L63E"),
    ArkitShape("eyeSquintLeft", "L7E"),
    ArkitShape("eyeWideLeft", "", {"frontalis_inner_l": 0.06, "frontalis_outer_l": 0.12},
               "the rigged lids cannot open wider than rest; only the brow lift that comes with it",
               "AU5 upper lid raiser"),
    ArkitShape("eyeBlinkRight", "R45E"),
    ArkitShape("eyeLookDownRight", "R64E", {"eyelid_r": 0.15}),
    ArkitShape("eyeLookInRight", "R61E"),  # the right eye toward the nose: to the subject's left
    ArkitShape("eyeLookOutRight", "R62E"),
    ArkitShape("eyeLookUpRight", "R63E"),
    ArkitShape("eyeSquintRight", "R7E"),
    ArkitShape("eyeWideRight", "", {"frontalis_inner_r": 0.06, "frontalis_outer_r": 0.12},
               "the rigged lids cannot open wider than rest; only the brow lift that comes with it",
               "AU5 upper lid raiser"),
    ArkitShape("jawForward", "", {"jaw_thrust": 0.1}, au="AU29 jaw thrust"),
    ArkitShape("jawLeft", "", {"jaw_slide": 0.15}, au="AU30 jaw sideways"),
    ArkitShape("jawRight", "", {"jaw_slide": -0.15}, au="AU30 jaw sideways"),
    ArkitShape("jawOpen", "27E"),
    ArkitShape("mouthClose", "24E", {},
               "no control closes the lips over an open jaw; the sphincter presses them (AU24), a slight clench"),
    ArkitShape("mouthFunnel", "22E"),
    ArkitShape("mouthPucker", "18E"),
    ArkitShape("mouthLeft", "", {"risorius_l": 0.3, "zygomatic_major_l": 0.05, "jaw_slide": 0.1},
               "no control moves both lips sideways; the left corner pulled out and the jaw slid left"),
    ArkitShape("mouthRight", "", {"risorius_r": 0.3, "zygomatic_major_r": 0.05, "jaw_slide": -0.1},
               "no control moves both lips sideways; the right corner pulled out and the jaw slid right"),
    ArkitShape("mouthSmileLeft", "L12E"),
    ArkitShape("mouthSmileRight", "R12E"),
    ArkitShape("mouthFrownLeft", "L15E"),
    ArkitShape("mouthFrownRight", "R15E"),
    ArkitShape("mouthDimpleLeft", "", {"risorius_l": 0.12, "zygomatic_major_l": 0.06},
               "buccinator is not rigged; the corner drawn back a little by risorius", "AU14 dimpler"),
    ArkitShape("mouthDimpleRight", "", {"risorius_r": 0.12, "zygomatic_major_r": 0.06},
               "buccinator is not rigged; the corner drawn back a little by risorius", "AU14 dimpler"),
    ArkitShape("mouthStretchLeft", "L20E"),
    ArkitShape("mouthStretchRight", "R20E"),
    ArkitShape("mouthRollLower", "23C+17C", {},
               "no control rolls a lip in; the sphincter thins the lips, mentalis lifts the lower", "AU28 lip suck"),
    ArkitShape("mouthRollUpper", "23D", {},
               "no control rolls a lip in; the sphincter thins the lips", "AU28 lip suck"),
    ArkitShape("mouthShrugLower", "17E"),
    ArkitShape("mouthShrugUpper", "10B+17B", {},
               "no muscle pushes the upper lip out alone; a slight upper lip raise over the chin raise"),
    ArkitShape("mouthPressLeft", "L24E", {"mentalis_l": 0.15}),
    ArkitShape("mouthPressRight", "R24E", {"mentalis_r": 0.15}),
    ArkitShape("mouthLowerDownLeft", "L16E"),
    ArkitShape("mouthLowerDownRight", "R16E"),
    ArkitShape("mouthUpperUpLeft", "L10E"),
    ArkitShape("mouthUpperUpRight", "R10E"),
    ArkitShape("browDownLeft", "L4E"),
    ArkitShape("browDownRight", "R4E"),
    ArkitShape("browInnerUp", "1E"),
    ArkitShape("browOuterUpLeft", "L2E"),
    ArkitShape("browOuterUpRight", "R2E"),
    ArkitShape("cheekPuff", "24D", {},
               "nothing inflates the cheeks; only the lips pressed as in a puff, the cheeks stay", "AU34 puff"),
    ArkitShape("cheekSquintLeft", "L6E"),
    ArkitShape("cheekSquintRight", "R6E"),
    ArkitShape("noseSneerLeft", "L9E"),
    ArkitShape("noseSneerRight", "R9E"),
    ArkitShape("tongueOut", "", {"jaw_open": 0.3, "tongue_raise": 0.7},
               "the tongue only raises; the jaw parted and the tip raised into view", "AU19 tongue show"),
]

SHAPES: tuple[ArkitShape, ...] = tuple(_TABLE)
ARKIT_NAMES: tuple[str, ...] = tuple(s.name for s in SHAPES)
N_ARKIT = len(ARKIT_NAMES)
assert N_ARKIT == 52 and len(set(ARKIT_NAMES)) == 52
ARKIT_INDEX: dict[str, int] = {n: i for i, n in enumerate(ARKIT_NAMES)}

# The inverse's preference among weights that fit equally well: a small cost per unit of weight (an L1
# term: the fewest shapes, so of eyeLookIn and eyeLookOut one is 0 and a blink is not split into a blink
# and a little look-up-plus-look-down) and a tiny ridge that keeps the problem strictly convex. Both are far
# below the fit (residuals are fractions of a control's range, squared): they only choose among fits.
SPARSITY = 1e-6
RIDGE = 1e-9
# Per shape, how much its weight costs: a shape Mien only approximates (``missing``) costs ten times a
# shape that maps fully, so a face is explained by the shapes that say what it does first (a brow raise is
# browInnerUp + browOuterUp, not eyeWide, whose only Mien motion is a smaller brow raise).
PENALTY: F64 = np.array([10.0 if s.missing else 1.0 for s in SHAPES])


def mirror_name(name: str) -> str:
    """The shape's left/right twin (``mouthSmileLeft`` <-> ``mouthSmileRight``); a midline shape itself."""
    if name.endswith("Left"):
        return name[:-4] + "Right"
    if name.endswith("Right"):
        return name[:-5] + "Left"
    return name


def _is_midline(control: str) -> bool:
    return not control.endswith(("_l", "_r"))


def shape_state(shape: ArkitShape) -> F64:
    """(39,) one shape at full weight, unclamped: its AUs summed (a one-sided AU's midline controls halved,
    so Left + Right is the bilateral AU), plus ``extra``."""
    r = np.zeros(N_CONTROLS)
    if shape.facs:
        for au, k, side in parse_facs(shape.facs):
            inc = au_state(au, k, side)
            if side is not None:
                mid = [INDEX[c] for c in ACTION_UNITS[au].controls if _is_midline(c)]
                inc[mid] *= 0.5
            r += inc
    for name, v in shape.extra.items():
        r[INDEX[name]] += v
    return r


def _build_table() -> F64:
    t = np.stack([shape_state(s) for s in SHAPES])
    # Every full-weight shape lies inside the control ranges, so the table needs no clamp of its own and a
    # weight of 1 is exactly the state the morph target was made from.
    assert np.all(t >= LO - 1e-12) and np.all(t <= HI + 1e-12)
    return t


TABLE: F64 = _build_table()
TABLE.setflags(write=False)


def arkit_states() -> F64:
    """(52, 39) the 52 shapes at full weight, in :data:`ARKIT_NAMES` order (each inside the ranges)."""
    return TABLE.copy()


def _weights(weights: object, what: str) -> F64:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim not in (1, 2) or w.shape[-1] != N_ARKIT:
        raise MienError(f"{what} must have shape (52,) or (K, 52), got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise MienError(f"{what}: a weight is not a finite number")
    return w


def to_controls(weights: object) -> F64:
    """Controls (K, 39) (or (39,)) of ARKit weights (K, 52) (or (52,)): the weighted table summed, then
    clamped to the control ranges (as FACS codes are: summed, then clamped). Weights are used as given;
    ARKit's own are in [0, 1]."""
    w = _weights(weights, "ARKit weights")
    out: F64 = np.clip(w @ TABLE, LO, HI)
    return out


def _solve_one(h: F64, g: F64, x0: F64) -> F64:
    from .solve.qp import box_qp

    x, _ = box_qp(h, g, np.zeros(N_ARKIT), np.ones(N_ARKIT), x0)
    return x


def from_controls(controls: object) -> tuple[F64, F64]:
    """ARKit weights (K, 52) in [0, 1] that best reproduce controls (K, 39), and the residual (K, 39).

    Minimises ``|D (w @ TABLE - c)|^2 + sum(PENALTY (SPARSITY w + RIDGE w^2))`` over ``0 <= w <= 1`` per
    row, D = 1 / (each control's span), by the box QP of :mod:`facecore.solve`; each row starts from the
    previous row's answer (a take changes little from frame to frame). The residual ``w @ TABLE - c`` (in
    control units) is what the 52 shapes cannot carry: the head (no ARKit shape turns it), a one-sided inner
    brow, and so on. The head rotation and the eye angles travel in their own Live Link columns
    (:mod:`app.export.livelink`).
    """
    c = np.asarray(controls, dtype=np.float64)
    single = c.ndim == 1
    c2 = np.atleast_2d(c)
    if c2.ndim != 2 or c2.shape[1] != N_CONTROLS:
        raise MienError(f"controls must have shape (39,) or (K, 39), got {c.shape}")
    if not np.all(np.isfinite(c2)):
        raise MienError("controls: a value is not a finite number")
    d2 = 1.0 / SPAN**2
    # 1/2 w'Hw - g'w with H = 2 (T D^2 T' + RIDGE P) and g = 2 T D^2 c - SPARSITY P.
    h = 2.0 * ((TABLE * d2) @ TABLE.T + RIDGE * np.diag(PENALTY))
    g_all = 2.0 * c2 @ (TABLE * d2).T - SPARSITY * PENALTY  # (K, 52)
    w = np.zeros((len(c2), N_ARKIT))
    x = np.zeros(N_ARKIT)
    for k in range(len(c2)):
        x = _solve_one(h, g_all[k], x)
        w[k] = x
    res = w @ TABLE - c2
    if single:
        return w[0], res[0]
    return w, res


def table_rows() -> list[tuple[str, str, str, str]]:
    """(shape, FACS, controls at full weight as ``name value`` pairs, what does not map) per shape: the
    table of docs/arkit.md, made from the code so the two cannot drift. FACS is the ``mien au`` code, or
    the AU the shape stands for (in brackets) where ``mien au`` has none and the controls are set directly."""
    rows = []
    for s, r in zip(SHAPES, TABLE, strict=True):
        ctl = ", ".join(f"{NAMES[i]} {r[i]:.4g}" for i in np.flatnonzero(r))
        facs = " + ".join(x for x in (s.facs, f"({s.au})" if s.au else "") if x) or "-"
        rows.append((s.name, facs, ctl, s.missing))
    return rows


def table_markdown() -> str:
    """The Markdown table of :func:`table_rows` (docs/arkit.md's ``gen:arkit`` region), ending in a newline."""
    lines = ["| ARKit shape | FACS | Mien controls at weight 1 | what Mien cannot do (and the nearest it does) |",
             "|---|---|---|---|"]
    for name, facs, ctl, missing in table_rows():
        lines.append(f"| `{name}` | {facs} | {ctl} | {missing} |")
    return "\n".join(lines) + "\n"
