"""Motion units (the paper's section 3.1) and their file format, ``schema: mien/unit@1``.

A unit is an action sequence and its end state: a :class:`~facecore.motion.Motion` with a name, a
description and, for a composite, the provenance that says how it was made. A file looks like::

    schema: mien/unit@1
    name: happy
    description: mouth corners up, brows up (the paper's fig. 4)
    provenance:            # optional: how a composite was made
      add: [happy, vowel_o]
    times: [0.0, 0.5, 1.0]
    interpolation: [muscle, linear]     # one mode per segment, or one word for all
    muscle: {epsilon: 0.4, sigma1: 0.2, sigma2: 0.3}   # written when a segment is "muscle"
    channels:              # control name -> one value per time; controls left out are 0
      zygomatic_major_l: [0.0, 0.25, 0.25]

Loading uses ``yaml.safe_load`` only. Every problem is one :class:`~facecore.errors.FileFormatError` line
naming the file, the field and the reason; values outside a control's range are clamped with a warning
(one line each, through ``warn`` or the :mod:`warnings` module), not rejected. Saving is atomic and the
round trip is exact (floats are written with ``repr``).

One-frame expressions (the paper's happy, sad, vowel O; the FACS emotions; visemes) are stored as short
units that ramp from rest with the muscle profile and then hold the expression (:func:`pose_unit`), so
they play back naturally and their end state is a held rest in the sense of section 3.1.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .controls import HI, INDEX, LO, N_CONTROLS, NAMES, _suggest, check_state
from .errors import FileFormatError, MienError
from .motion import INTERPOLATIONS, MAX_SAMPLES, MAX_TIME, Motion, MuscleProfile
from .yamlio import atomic_write_text, check_schema, dump_yaml, load_yaml_text, read_file_bytes

FloatArray = NDArray[np.float64]

__all__ = [
    "POSE_HOLD", "POSE_RAMP", "UNIT_SCHEMA", "Unit", "UnitWarning", "load_unit", "pose_unit", "read_unit",
    "save_unit", "unit_from_doc", "unit_to_doc",
]

UNIT_SCHEMA = "mien/unit@1"
# The one-frame template: 0.5 s ramp from rest with the muscle profile, then 0.5 s hold of the pose.
POSE_RAMP = 0.5
POSE_HOLD = 0.5

# A unit holds at most as many keys as one uniform sampling may make (about 9 hours at 30 fps): more is
# not a facial motion, and each key costs 39 numbers of memory everywhere the unit goes.
MAX_KEYS = MAX_SAMPLES + 1

_FIELDS = ("schema", "name", "description", "provenance", "times", "interpolation", "muscle", "channels")


class UnitWarning(UserWarning):
    """A unit file was read but changed on the way in (a value clamped into its control's range)."""


class Unit(Motion):
    """A motion unit: a :class:`Motion` plus ``name``, ``description`` and ``provenance``.

    Attributes (beyond :class:`Motion`)
    ----------
    name : short identifier, e.g. ``"happy"``
    description : one line for people
    provenance : how a composite was made, e.g. ``{"add": ["happy", "vowel_o"]}``; None for an original
    """

    name: str
    description: str
    provenance: dict[str, Any] | None

    def __init__(
        self,
        times: object,
        values: object,
        interpolation: str | Sequence[str] = "linear",
        profile: MuscleProfile | None = None,
        *,
        name: str = "unit",
        description: str = "",
        provenance: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(times, values, interpolation, profile)
        self.name = name
        self.description = description
        self.provenance = provenance

    @classmethod
    def from_motion(
        cls, motion: Motion, *, name: str = "unit", description: str = "", provenance: dict[str, Any] | None = None
    ) -> Unit:
        return cls(motion.times, motion.values, motion.interpolation, motion.profile, name=name,
                   description=description, provenance=provenance)

    def shifted(self, dt: float) -> Unit:
        return Unit(self.times + dt, self.values, self.interpolation, self.profile, name=self.name,
                    description=self.description, provenance=self.provenance)

    def resample(self, fps: float = 30.0) -> Unit:
        return Unit.from_motion(super().resample(fps), name=self.name, description=self.description,
                                provenance=self.provenance)

    def __repr__(self) -> str:
        return f"Unit({self.name!r}, " + super().__repr__().split("(", 1)[1]


def pose_unit(
    state: object,
    name: str,
    description: str = "",
    *,
    ramp: float = POSE_RAMP,
    hold: float = POSE_HOLD,
    provenance: dict[str, Any] | None = None,
) -> Unit:
    """A one-frame expression as a unit: rest at 0, ``state`` at ``ramp`` (muscle profile), held ``hold`` s.

    Parameters
    ----------
    state : (39,) the expression; clamped to the control ranges
    ramp, hold : seconds; ``hold = 0`` gives a two-key unit
    """
    r = np.clip(check_state(state, what=f"pose {name!r}"), LO, HI)
    if r.ndim != 1:
        raise MienError(f"pose {name!r}: expected one face state (39,), got {r.shape}")
    if not ramp > 0:
        raise MienError(f"pose {name!r}: ramp must be > 0 seconds, got {ramp!r}")
    if hold > 0:
        return Unit([0.0, ramp, ramp + hold], np.stack([np.zeros(N_CONTROLS), r, r]), ["muscle", "linear"],
                    name=name, description=description, provenance=provenance)
    return Unit([0.0, ramp], np.stack([np.zeros(N_CONTROLS), r]), ["muscle"], name=name,
                description=description, provenance=provenance)


# --- writing ------------------------------------------------------------------------------------------

def unit_to_doc(unit: Motion) -> dict[str, Any]:
    """The ``mien/unit@1`` mapping of a unit (or a bare motion, named "motion"), in the file's key order.

    Channels are written in control order, only for controls that are not 0 at every key.
    """
    doc: dict[str, Any] = {"schema": UNIT_SCHEMA}
    doc["name"] = getattr(unit, "name", "motion")
    doc["description"] = getattr(unit, "description", "")
    prov = getattr(unit, "provenance", None)
    if prov is not None:
        doc["provenance"] = _plain(prov)
    doc["times"] = [float(t) for t in unit.times]
    modes = unit.interpolation
    doc["interpolation"] = modes[0] if modes and all(m == modes[0] for m in modes) else list(modes)
    if not modes:
        doc["interpolation"] = "linear"
    if "muscle" in modes:
        p = unit.profile
        doc["muscle"] = {"epsilon": float(p.epsilon), "sigma1": float(p.sigma1), "sigma2": float(p.sigma2)}
    channels: dict[str, list[float]] = {}
    for j, name in enumerate(NAMES):
        col = unit.values[:, j]
        if (col != 0.0).any():
            channels[name] = [float(v) for v in col]
    doc["channels"] = channels
    return doc


def _plain(x: Any) -> Any:
    """Provenance as plain YAML types (numpy scalars to floats, tuples to lists)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, str)) or x is None:
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)
    return str(x)


def save_unit(unit: Motion, path: str | os.PathLike[str]) -> None:
    """Write ``mien/unit@1`` YAML atomically (temp file, fsync, rename): a crash leaves the old file.

    A unit the loader would refuse (a blank name) is refused here instead, before anything is written.
    """
    name = getattr(unit, "name", "motion")
    if not isinstance(name, str) or not name.strip():
        raise MienError(f"{path}: a unit needs a name that is not blank, got {name!r}")
    if not name.isprintable():
        raise MienError(f"{path}: a unit's name must be printable text (no control characters), got {name!r}")
    if not isinstance(getattr(unit, "description", ""), str):
        raise MienError(f"{path}: a unit's description must be a string")
    if getattr(unit, "provenance", None) is not None and not isinstance(unit.provenance, dict):  # type: ignore[attr-defined]
        raise MienError(f"{path}: a unit's provenance must be a mapping such as {{add: [happy, vowel_o]}}")
    atomic_write_text(path, dump_yaml(unit_to_doc(unit)))


# --- reading ------------------------------------------------------------------------------------------

Warn = Callable[[str], None]


def _default_warn(message: str) -> None:
    warnings.warn(message, UnitWarning, stacklevel=4)


def _number(x: Any, path: object, field: str) -> float:
    # bool is an int in Python, and YAML 1.1 reads yes/no/on/off as bools: never a number here.
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise FileFormatError(path, field, f"{_show(x)} is not a number")
    try:
        v = float(x)
    except OverflowError:
        raise FileFormatError(path, field, f"{_show(x)} is too large") from None
    if not math.isfinite(v):
        raise FileFormatError(path, field, f"{_show(x)} is not a finite number")
    return v


def _show(x: Any) -> str:
    s = repr(x)
    return s if len(s) <= 40 else s[:37] + "..."


def _number_list(x: Any, path: object, field: str, n: int | None = None) -> FloatArray:
    """(len(x),) float64 of a list of finite numbers; the first bad item is named. Vectorised: a unit of a
    million keys is read in seconds."""
    if not isinstance(x, list):
        raise FileFormatError(path, field, f"expected a list of numbers, got {type(x).__name__}")
    if n is not None and len(x) != n:
        raise FileFormatError(path, field, f"has {len(x)} values, expected {n} (one per time)")
    if set(map(type, x)) <= {float, int}:  # not bool, which is an int to Python
        try:
            a = np.array(x, dtype=np.float64)
        except OverflowError:
            a = None
        if a is not None and np.isfinite(a).all():
            return a
    for i, v in enumerate(x):  # name the first item that is not a finite number
        _number(v, path, f"{field}[{i}]")
    raise AssertionError("unreachable: every item is a finite number")  # pragma: no cover


def unit_from_doc(doc: Any, path: object = "<unit>", *, warn: Warn | None = None) -> Unit:
    """A :class:`Unit` from a parsed ``mien/unit@1`` mapping.

    Raises :class:`FileFormatError` (one line: file, field, reason) for anything wrong; clamps values outside
    a control's range and reports each clamped control through ``warn`` (default: :mod:`warnings`).
    """
    say = warn or _default_warn
    d = check_schema(doc, path, "unit", (1,))
    # 1. Fields: known names only, so a typo is an error rather than silently ignored.
    for key in d:
        if key not in _FIELDS:
            import difflib

            close = difflib.get_close_matches(str(key), _FIELDS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise FileFormatError(path, str(key), f"unknown field{hint}")
    name = d.get("name")
    if not isinstance(name, str) or not name.strip():
        raise FileFormatError(path, "name", "missing or not a non-empty string")
    if not name.isprintable():
        # The name goes into file headers (FAP, glTF), the studio and one-line messages: a NUL or a line
        # break there would write what the readers refuse.
        raise FileFormatError(path, "name", f"contains a control character ({name!r})")
    description = d.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        raise FileFormatError(path, "description", "must be a string")
    prov = d.get("provenance")
    if prov is not None and not isinstance(prov, dict):
        raise FileFormatError(path, "provenance", "must be a mapping such as {add: [happy, vowel_o]}")
    # 2. Times: at least one, finite, strictly increasing.
    if "times" not in d:
        raise FileFormatError(path, "times", "missing")
    times = _number_list(d["times"], path, "times")
    if not len(times):
        raise FileFormatError(path, "times", "empty (a unit needs at least one key)")
    far = np.flatnonzero(np.abs(times) > MAX_TIME)
    if far.size:
        i = int(far[0])
        raise FileFormatError(path, f"times[{i}]", f"{times[i]:g} s is beyond the +-{MAX_TIME:g} s a unit may span")
    flat = np.flatnonzero(~(np.diff(times) > 0))
    if flat.size:
        i = int(flat[0]) + 1
        raise FileFormatError(path, f"times[{i}]", f"{float(times[i])!r} does not increase on "
                              f"{float(times[i - 1])!r}")
    if len(times) > MAX_KEYS:
        raise FileFormatError(path, "times", f"{len(times):,} keys, more than the {MAX_KEYS:,} a unit may have")
    n = len(times)
    # 3. Interpolation: one word or one per segment.
    interp = d.get("interpolation", "linear")
    modes: list[str]
    if isinstance(interp, str):
        if interp not in INTERPOLATIONS:
            raise FileFormatError(path, "interpolation", f"{_show(interp)} is not one of {', '.join(INTERPOLATIONS)}")
        modes = [interp] * (n - 1)
    elif isinstance(interp, list):
        if len(interp) != n - 1:
            raise FileFormatError(path, "interpolation", f"has {len(interp)} modes, expected {n - 1} (one per segment)")
        for i, m in enumerate(interp):
            if not isinstance(m, str) or m not in INTERPOLATIONS:
                raise FileFormatError(path, f"interpolation[{i}]",
                                      f"{_show(m)} is not one of {', '.join(INTERPOLATIONS)}")
        modes = list(interp)
    else:
        raise FileFormatError(path, "interpolation", f"expected {' or '.join(INTERPOLATIONS)} or a list of them")
    # 4. Muscle profile parameters (eq. 1).
    profile = MuscleProfile()
    mus = d.get("muscle")
    if mus is not None:
        if not isinstance(mus, dict):
            raise FileFormatError(path, "muscle", "must be a mapping {epsilon, sigma1, sigma2}")
        params: dict[str, float] = {}
        for key, v in mus.items():
            if key not in ("epsilon", "sigma1", "sigma2"):
                raise FileFormatError(path, f"muscle.{key}", "unknown parameter (epsilon, sigma1, sigma2)")
            params[key] = _number(v, path, f"muscle.{key}")
        try:
            profile = MuscleProfile(**params)
        except MienError as e:
            raise FileFormatError(path, "muscle", str(e).split(": ", 1)[-1]) from None
    # 5. Channels: known controls, n numbers each; out of range is clamped with a warning.
    chans = d.get("channels")
    if chans is None:
        raise FileFormatError(path, "channels", "missing (use {} for a unit that stays at rest)")
    if not isinstance(chans, dict):
        raise FileFormatError(path, "channels", "must be a mapping of control name to a list of values")
    values = np.zeros((n, N_CONTROLS), dtype=np.float64)
    for key, col in chans.items():
        if not isinstance(key, str) or key not in INDEX:
            raise FileFormatError(path, f"channels.{key}", f"unknown control{_suggest(str(key))}")
        j = INDEX[key]
        values[:, j] = _number_list(col, path, f"channels.{key}", n)
        lo, hi = LO[j], HI[j]
        out = (values[:, j] < lo) | (values[:, j] > hi)
        if out.any():
            k = int(np.argmax(out))
            say(f"{path}: channels.{key}: {int(out.sum())} value(s) outside {lo:g}..{hi:g} clamped "
                f"(first: [{k}] = {values[k, j]:g})")
            values[:, j] = np.clip(values[:, j], lo, hi)
    return Unit(times, values, modes, profile, name=name, description=description, provenance=prov)


def read_unit(path: str | os.PathLike[str]) -> tuple[Unit, list[str]]:
    """Load a unit file and return it with its warnings (one line each) instead of emitting them."""
    got: list[str] = []
    unit = load_unit(path, warn=got.append)
    return unit, got


def load_unit(path: str | os.PathLike[str], *, warn: Warn | None = None) -> Unit:
    """Read a ``mien/unit@1`` file. Every problem is one :class:`FileFormatError` line (file, field, reason).

    ``warn`` receives one line per clamped control; by default they go to :mod:`warnings` as
    :class:`UnitWarning`.
    """
    data = read_file_bytes(path)
    doc = load_yaml_text(data, path)
    return unit_from_doc(doc, path, warn=warn)
