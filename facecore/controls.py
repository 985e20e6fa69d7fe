"""The 39-control face state of SPEC.md section 1 and helpers over it.

A face state is a float64 array of shape (39,), ordered ``r = {FM, FE, FL, FJ, FT, FH}`` as in the paper.
It is independent of any mesh: the same vector drives any rigged head.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import ControlError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ControlSpec:
    """One control: its name, group (FM, FE, FL, FJ, FT, FH), range ``[lo, hi]``, unit and meaning."""

    index: int
    name: str
    group: str
    lo: float
    hi: float
    unit: str
    description: str
    paper: str

    @property
    def span(self) -> float:
        """hi - lo: the scale used to compare motion across controls (SPEC.md section 4)."""
        return self.hi - self.lo


# The 23 linear (Waters) muscles, SPEC.md section 1; the paper caps contraction at 30 % of the length.
_MUSCLES: list[tuple[str, str]] = [
    ("frontalis_inner_l", "inner brow raiser, medial frontalis (AU1), subject's left"),
    ("frontalis_inner_r", "inner brow raiser, medial frontalis (AU1), subject's right"),
    ("frontalis_outer_l", "outer brow raiser, lateral frontalis (AU2), left"),
    ("frontalis_outer_r", "outer brow raiser, lateral frontalis (AU2), right"),
    ("corrugator_l", "draws the brow together and down (AU4), left"),
    ("corrugator_r", "draws the brow together and down (AU4), right"),
    ("procerus", "pulls the skin between the brows down (AU4)"),
    ("nasalis_l", "compresses the nostril, wrinkles the nose side, left"),
    ("nasalis_r", "compresses the nostril, wrinkles the nose side, right"),
    ("levator_labii_nasi_l", "levator labii superioris alaeque nasi: nose wrinkler (AU9), left"),
    ("levator_labii_nasi_r", "levator labii superioris alaeque nasi: nose wrinkler (AU9), right"),
    ("levator_labii_l", "levator labii superioris: upper lip raiser (AU10), left"),
    ("levator_labii_r", "levator labii superioris: upper lip raiser (AU10), right"),
    ("zygomatic_major_l", "lip corner puller, up and out (AU12), left"),
    ("zygomatic_major_r", "lip corner puller, up and out (AU12), right"),
    ("risorius_l", "lip stretcher, corner straight out (AU20), left"),
    ("risorius_r", "lip stretcher, corner straight out (AU20), right"),
    ("depressor_anguli_l", "depressor anguli oris: lip corner down (AU15), left"),
    ("depressor_anguli_r", "depressor anguli oris: lip corner down (AU15), right"),
    ("depressor_labii_l", "depressor labii inferioris: lower lip down (AU16), left"),
    ("depressor_labii_r", "depressor labii inferioris: lower lip down (AU16), right"),
    ("mentalis_l", "chin raiser, pushes the lower lip up (AU17), left"),
    ("mentalis_r", "chin raiser, pushes the lower lip up (AU17), right"),
]

# (name, group, lo, hi, unit, paper symbol, description), SPEC.md section 1 rows 24-39.
_OTHERS: list[tuple[str, str, float, float, str, str, str]] = [
    ("eyelid_l", "FE", 0.0, 1.0, "closure", "P_leyelid", "left upper lid: 0 open (rest), 1 shut"),
    ("eyelid_r", "FE", 0.0, 1.0, "closure", "P_reyelid", "right upper lid: 0 open (rest), 1 shut"),
    ("eye_pitch_l", "FE", -45.0, 45.0, "deg", "theta_v", "left eyeball about its horizontal axis, + up"),
    ("eye_pitch_r", "FE", -45.0, 45.0, "deg", "theta_v", "right eyeball about its horizontal axis, + up"),
    ("eye_yaw_l", "FE", -45.0, 45.0, "deg", "theta_h", "left eyeball about its vertical axis, + to subject's left"),
    ("eye_yaw_r", "FE", -45.0, 45.0, "deg", "theta_h", "right eyeball about its vertical axis, + to subject's left"),
    ("orbicularis_oculi_l", "FE", 0.0, 1.0, "contraction", "fl_leye", "sphincter squint around the left eye"),
    ("orbicularis_oculi_r", "FE", 0.0, 1.0, "contraction", "fl_reye", "sphincter squint around the right eye"),
    ("orbicularis_oris", "FL", 0.0, 1.0, "contraction", "fl", "sphincter around the mouth: purse / pucker"),
    ("jaw_open", "FJ", -0.3, 1.0, "opening", "J1", "rotation about the jaw hinge, 1 full opening, < 0 clench"),
    ("jaw_thrust", "FJ", -0.1, 0.1, "mouth widths", "J2", "jaw forward (+) / back translation"),
    ("jaw_slide", "FJ", -0.3, 0.3, "mouth widths", "J3", "jaw lateral translation, + to subject's left"),
    ("tongue_raise", "FT", 0.0, 1.0, "raise", "t", "tongue tip up, 1 = tip at the palate"),
    ("head_pitch", "FH", -45.0, 90.0, "deg", "H1", "head about X, + nods down"),
    ("head_yaw", "FH", -90.0, 90.0, "deg", "H2", "head about Y, + turns to the subject's left"),
    ("head_roll", "FH", -45.0, 45.0, "deg", "H3", "head about Z"),
]


def _build_specs() -> tuple[ControlSpec, ...]:
    specs: list[ControlSpec] = []
    for i, (name, desc) in enumerate(_MUSCLES):
        specs.append(ControlSpec(i, name, "FM", 0.0, 0.3, "fraction of length", f"dm{i + 1}", desc))
    for name, group, lo, hi, unit, paper, desc in _OTHERS:
        specs.append(ControlSpec(len(specs), name, group, lo, hi, unit, desc, paper))
    return tuple(specs)


CONTROLS: tuple[ControlSpec, ...] = _build_specs()
N_CONTROLS = len(CONTROLS)
assert N_CONTROLS == 39
NAMES: tuple[str, ...] = tuple(s.name for s in CONTROLS)
INDEX: dict[str, int] = {s.name: s.index for s in CONTROLS}
GROUPS: tuple[str, ...] = ("FM", "FE", "FL", "FJ", "FT", "FH")
MUSCLE_NAMES: tuple[str, ...] = NAMES[:23]
SPHINCTER_NAMES: tuple[str, ...] = ("orbicularis_oris", "orbicularis_oculi_l", "orbicularis_oculi_r")
LO: FloatArray = np.array([s.lo for s in CONTROLS], dtype=np.float64)
HI: FloatArray = np.array([s.hi for s in CONTROLS], dtype=np.float64)
SPAN: FloatArray = HI - LO

# Controls whose sign flips under a left/right mirror: rotations about the vertical and depth axes and the
# lateral translation (eye yaw, jaw slide, head yaw and roll).
LATERAL: tuple[str, ...] = ("eye_yaw_l", "eye_yaw_r", "jaw_slide", "head_yaw", "head_roll")


def _mirror_tables() -> tuple[NDArray[np.int64], FloatArray]:
    perm = np.arange(N_CONTROLS)
    sign = np.ones(N_CONTROLS)
    for spec in CONTROLS:
        other = spec.name
        if spec.name.endswith("_l"):
            other = spec.name[:-2] + "_r"
        elif spec.name.endswith("_r"):
            other = spec.name[:-2] + "_l"
        perm[spec.index] = INDEX[other]
        if spec.name in LATERAL:
            sign[spec.index] = -1.0
    return perm, sign


MIRROR_PERM, MIRROR_SIGN = _mirror_tables()


def spec(name: str) -> ControlSpec:
    """The spec of one control; an unknown name raises :class:`ControlError` naming it."""
    try:
        return CONTROLS[INDEX[name]]
    except KeyError:
        raise ControlError(f"unknown control {name!r}{_suggest(name)}") from None


def _suggest(name: str) -> str:
    import difflib

    close = difflib.get_close_matches(name, NAMES, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def zeros(n: int | None = None) -> FloatArray:
    """The rest state (39,), or n rest states (n, 39)."""
    return np.zeros(N_CONTROLS if n is None else (n, N_CONTROLS), dtype=np.float64)


def check_state(r: object, *, what: str = "face state") -> FloatArray:
    """Return ``r`` as a float64 array of shape (39,) or (n, 39); reject other shapes and non-finite values."""
    a = np.asarray(r, dtype=np.float64)
    if a.ndim not in (1, 2) or a.shape[-1] != N_CONTROLS:
        raise ControlError(f"{what} must have shape (39,) or (n, 39), got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        j = int(np.argwhere(bad)[0][-1])
        raise ControlError(f"{what}: control {NAMES[j]!r} is not a finite number")
    return a


def clamp(r: object) -> FloatArray:
    """Clamp each control into its range (both ends); works on (39,) and (n, 39). Non-finite is an error."""
    return np.clip(check_state(r), LO, HI)


def from_mapping(values: Mapping[str, float], *, clamp_range: bool = True) -> FloatArray:
    """A face state from ``{name: value}``; missing names are 0, an unknown name is a :class:`ControlError`."""
    r = zeros()
    for name, v in values.items():
        i = INDEX.get(name)
        if i is None:
            raise ControlError(f"unknown control {name!r}{_suggest(name)}")
        try:
            r[i] = float(v)
        except (TypeError, ValueError):
            raise ControlError(f"control {name!r}: {v!r} is not a number") from None
    return clamp(r) if clamp_range else check_state(r)


def to_mapping(r: object, *, nonzero: bool = False) -> dict[str, float]:
    """``{name: value}`` in control order; with ``nonzero`` only the controls that are not 0."""
    a = check_state(r)
    if a.ndim != 1:
        raise ControlError(f"to_mapping takes one face state (39,), got {a.shape}")
    return {n: float(v) for n, v in zip(NAMES, a, strict=True) if not nonzero or v != 0.0}


def mirror(r: object) -> FloatArray:
    """Left/right mirror: swap every ``_l``/``_r`` pair and negate the lateral controls (``LATERAL``)."""
    a = check_state(r)
    return a[..., MIRROR_PERM] * MIRROR_SIGN


def out_of_range(r: object) -> list[str]:
    """Names of the controls of ``r`` (39,) outside their range."""
    a = check_state(r)
    return [n for n, v, lo, hi in zip(NAMES, a, LO, HI, strict=True) if v < lo or v > hi]


def indices(names: Iterable[str]) -> list[int]:
    """Control indices of ``names``; an unknown name is a :class:`ControlError`."""
    return [spec(n).index for n in names]
