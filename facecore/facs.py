"""FACS action units mapped onto the 39 controls, and a parser for FACS codes such as ``"1+2+5B+26"``.

Each action unit (AU) is a face-state increment at intensity E (maximum); intensity letters A (trace) to E
scale it linearly: A 0.2, B 0.4, C 0.6, D 0.8, E 1.0. A code sums its AUs and then clamps to the control
ranges, so AUs that share a control (6 and 7 on orbicularis oculi) add up. ``L``/``R`` before a number
makes it unilateral (the subject's own left / right): ``"R12"`` is a one-sided smile.

The muscles are SPEC.md section 7 (FACS anatomy); the magnitudes at E are this project's, chosen to look
right on the built-in head: a primary linear muscle at E is 0.3, the paper's cap.

Mapping notes:

- AU5 (upper lid raiser, levator palpebrae) opens the lids beyond rest, and no control has a negative
  eyelid range: rest is the widest the rigged lids open. AU5 is mapped to a *negative* eyelid increment
  (-0.3 at E) that is summed before clamping, so it cancels the lid narrowing of the AUs it comes with
  (AU6, AU7: the glare of anger 4+5+7+23, the wide eyes of fear) and alone leaves the lids at rest. It also
  adds a trace of frontalis (0.05 at E, the brow lift that accompanies a lid raise), so a lone AU5 is
  visible at all.
- AU25 (lips part) has no lip-only control; a small jaw opening parts the lips.
- AU23/AU24 (lip tightener / pressor) and AU18/AU22 (pucker / funneler) all use the one mouth sphincter,
  orbicularis oris, at different strengths; AU24 adds a slight clench (jaw_open < 0).
- AU43 (eyes closed) and AU45 (blink) are both the lids shut as a state; the ``blink`` preset is the blink
  as a motion. AU45 and AU46 (wink) are motions in FACS; here they are their closed key state.
- AU51-AU58 and AU61-AU64 (head and eye positions) map to the head and eye angles, 30 degrees at E.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .controls import HI, INDEX, LO, N_CONTROLS
from .errors import MienError
from .units import POSE_HOLD, POSE_RAMP, Unit, pose_unit

FloatArray = NDArray[np.float64]

__all__ = [
    "ACTION_UNITS", "DEFAULT_INTENSITY", "EMOTIONS", "INTENSITIES", "ActionUnit", "au_state", "facs_state",
    "facs_unit", "parse_facs",
]

INTENSITIES: dict[str, float] = {"A": 0.2, "B": 0.4, "C": 0.6, "D": 0.8, "E": 1.0}
# A bare AU number ("12") reads as this intensity: marked, clearly visible without being extreme.
DEFAULT_INTENSITY = "C"


@dataclass(frozen=True)
class ActionUnit:
    """One FACS action unit: its number, FACS name, the muscles FACS names, and its controls at E."""

    number: int
    name: str
    muscles: str
    controls: dict[str, float] = field(default_factory=dict)


def _both(stem: str, v: float) -> dict[str, float]:
    return {f"{stem}_l": v, f"{stem}_r": v}


_AUS: list[ActionUnit] = [
    ActionUnit(1, "inner brow raiser", "frontalis, pars medialis", _both("frontalis_inner", 0.25)),
    ActionUnit(2, "outer brow raiser", "frontalis, pars lateralis", _both("frontalis_outer", 0.25)),
    ActionUnit(4, "brow lowerer", "corrugator supercilii, procerus, depressor supercilii",
               {**_both("corrugator", 0.3), "procerus": 0.25}),
    ActionUnit(5, "upper lid raiser", "levator palpebrae superioris",
               {**_both("eyelid", -0.3), **_both("frontalis_outer", 0.05), **_both("frontalis_inner", 0.05)}),
    ActionUnit(6, "cheek raiser", "orbicularis oculi, pars orbitalis",
               {**_both("orbicularis_oculi", 0.6), **_both("eyelid", 0.15)}),
    ActionUnit(7, "lid tightener", "orbicularis oculi, pars palpebralis",
               {**_both("orbicularis_oculi", 0.4), **_both("eyelid", 0.3)}),
    ActionUnit(9, "nose wrinkler", "levator labii superioris alaeque nasi",
               {**_both("levator_labii_nasi", 0.3), **_both("nasalis", 0.15), "procerus": 0.1}),
    ActionUnit(10, "upper lip raiser", "levator labii superioris, caput infraorbitalis",
               _both("levator_labii", 0.3)),
    ActionUnit(12, "lip corner puller", "zygomaticus major", _both("zygomatic_major", 0.3)),
    ActionUnit(15, "lip corner depressor", "depressor anguli oris (triangularis)", _both("depressor_anguli", 0.3)),
    ActionUnit(16, "lower lip depressor", "depressor labii inferioris",
               {**_both("depressor_labii", 0.3), "jaw_open": 0.05}),
    ActionUnit(17, "chin raiser", "mentalis", _both("mentalis", 0.3)),
    ActionUnit(18, "lip pucker", "incisivii labii superioris and inferioris", {"orbicularis_oris": 0.9}),
    ActionUnit(20, "lip stretcher", "risorius with platysma", _both("risorius", 0.3)),
    ActionUnit(22, "lip funneler", "orbicularis oris", {"orbicularis_oris": 0.7, "jaw_open": 0.1}),
    ActionUnit(23, "lip tightener", "orbicularis oris", {"orbicularis_oris": 0.45}),
    ActionUnit(24, "lip pressor", "orbicularis oris", {"orbicularis_oris": 0.35, "jaw_open": -0.05}),
    ActionUnit(25, "lips part", "depressor labii inferioris, or relaxation of mentalis or orbicularis oris",
               {"jaw_open": 0.12}),
    ActionUnit(26, "jaw drop", "masseter relaxed; temporalis and internal pterygoid relaxed", {"jaw_open": 0.45}),
    ActionUnit(27, "mouth stretch", "pterygoids, digastric", {"jaw_open": 1.0}),
    ActionUnit(41, "lid droop", "relaxation of levator palpebrae superioris", _both("eyelid", 0.4)),
    ActionUnit(43, "eyes closed", "relaxation of levator palpebrae superioris; orbicularis oculi, pars palpebralis",
               _both("eyelid", 1.0)),
    ActionUnit(45, "blink", "relaxation of levator palpebrae superioris; orbicularis oculi, pars palpebralis",
               _both("eyelid", 1.0)),
    ActionUnit(46, "wink", "orbicularis oculi (one side)", {"eyelid_l": 1.0, "orbicularis_oculi_l": 0.3}),
    ActionUnit(51, "head turn left", "", {"head_yaw": 30.0}),
    ActionUnit(52, "head turn right", "", {"head_yaw": -30.0}),
    ActionUnit(53, "head up", "", {"head_pitch": -30.0}),
    ActionUnit(54, "head down", "", {"head_pitch": 30.0}),
    ActionUnit(55, "head tilt left", "", {"head_roll": -30.0}),
    ActionUnit(56, "head tilt right", "", {"head_roll": 30.0}),
    ActionUnit(61, "eyes turn left", "", _both("eye_yaw", 30.0)),
    ActionUnit(62, "eyes turn right", "", _both("eye_yaw", -30.0)),
    ActionUnit(63, "eyes up", "", _both("eye_pitch", 30.0)),
    ActionUnit(64, "eyes down", "", _both("eye_pitch", -30.0)),
]
ACTION_UNITS: dict[int, ActionUnit] = {au.number: au for au in _AUS}
for _au in _AUS:
    for _c in _au.controls:
        assert _c in INDEX, (_au.number, _c)

# The six basic emotions as FACS prototypes (SPEC.md section 6), with the intensities the presets use.
EMOTIONS: dict[str, tuple[str, str]] = {
    "happiness": ("6E+12E", "happiness, FACS 6+12: cheeks raised, lip corners pulled up"),
    "sadness": ("1E+4D+15E", "sadness, FACS 1+4+15: inner brows up and together, lip corners down"),
    "surprise": ("1E+2E+5E+26D", "surprise, FACS 1+2+5+26: brows up, eyes wide, jaw dropped"),
    "fear": ("1E+2C+4D+5E+7B+20E+26C", "fear, FACS 1+2+4+5+7+20+26: brows up and drawn, lips stretched"),
    "anger": ("4E+5D+7E+23E", "anger, FACS 4+5+7+23: brows lowered, lids tight, lips pressed thin"),
    "disgust": ("9D+15C+16A", "disgust, FACS 9+15+16: nose wrinkled, lip corners and lower lip down"),
}

_TOKEN = re.compile(r"^(?:AU)?([LR])?(?:AU)?(\d{1,2})([A-E])?$", re.IGNORECASE)


def parse_facs(code: str, *, default_intensity: str = DEFAULT_INTENSITY) -> list[tuple[int, float, str | None]]:
    """``"1+2+5B+26"`` -> [(au, intensity 0..1, side or None), ...].

    Tokens are separated by ``+`` (spaces ignored), each ``[L|R]<number>[A-E]``, an optional ``AU`` prefix
    allowed. An unknown AU or a malformed token is a :class:`MienError` naming it.
    """
    if not isinstance(code, str) or not code.strip():
        raise MienError(f"FACS code: expected something like '1+2+5B+26', got {code!r}")
    if default_intensity.upper() not in INTENSITIES:
        raise MienError(f"FACS code: default intensity {default_intensity!r} is not one of A-E")
    out: list[tuple[int, float, str | None]] = []
    for raw in code.replace(" ", "").split("+"):
        m = _TOKEN.match(raw)
        if not m:
            raise MienError(f"FACS code {code!r}: {raw!r} is not an action unit like 12, 5B or L12C")
        side, num, letter = m.group(1), int(m.group(2)), m.group(3)
        if num not in ACTION_UNITS:
            known = " ".join(str(k) for k in sorted(ACTION_UNITS))
            raise MienError(f"FACS code {code!r}: AU{num} is not mapped (known: {known})")
        out.append((num, INTENSITIES[(letter or default_intensity).upper()], side.upper() if side else None))
    return out


def au_state(au: int, intensity: float = 1.0, side: str | None = None) -> FloatArray:
    """(39,) the unclamped increment of one AU at ``intensity`` (0..1), both sides or only ``"L"``/``"R"``."""
    if au not in ACTION_UNITS:
        raise MienError(f"AU{au} is not mapped")
    r = np.zeros(N_CONTROLS)
    for name, v in ACTION_UNITS[au].controls.items():
        if side is not None and name.endswith(("_l", "_r")) and not name.endswith(f"_{side.lower()}"):
            continue
        r[INDEX[name]] += v * intensity
    return r


def facs_state(code: str, *, default_intensity: str = DEFAULT_INTENSITY) -> FloatArray:
    """(39,) the face state of a FACS code: its AUs summed, then clamped to the control ranges."""
    total = np.zeros(N_CONTROLS)
    for au, k, side in parse_facs(code, default_intensity=default_intensity):
        total += au_state(au, k, side)
    # Rounded so that preset files read 0.16, not 0.16000000000000003 (0.4 x 0.4).
    return np.asarray(np.round(np.clip(total, LO, HI), 9), dtype=np.float64)


def facs_unit(
    code: str,
    name: str | None = None,
    description: str = "",
    *,
    ramp: float = POSE_RAMP,
    hold: float = POSE_HOLD,
    default_intensity: str = DEFAULT_INTENSITY,
) -> Unit:
    """A FACS code as a one-frame unit (:func:`facecore.units.pose_unit`), provenance ``{facs: code}``."""
    state = facs_state(code, default_intensity=default_intensity)
    label = name or "facs_" + re.sub(r"[^0-9A-Za-z]+", "_", code).strip("_")
    return pose_unit(state, label, description or f"FACS {code}", ramp=ramp, hold=hold,
                     provenance={"facs": code})
