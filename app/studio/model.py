"""The values a studio document holds: keys, clips, and a control's key curve.

Plain frozen values, compared by content, so a command can keep the before and after of an edit and undo
restores exactly the previous state. Pure Python and numpy: no GL, no GUI. Shapes: a face state is
``(39,) float64``; a key curve is evaluated at a scalar or at times ``(m,)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError
from facecore.motion import MuscleProfile, interpolate

if TYPE_CHECKING:
    from facecore.compose import Clip as ComposeClip
    from facecore.motion import Motion

F64 = NDArray[np.float64]

INTERPOLATIONS: tuple[str, ...] = ("linear", "muscle")
# Two keys of one control closer than this (seconds) are the same key: keying at the current time again
# replaces the key instead of adding a second one a rounding error away.
KEY_EPS = 1e-6


class DocumentError(MienError):
    """A command that cannot apply: an unknown control, a key that does not exist, a bad value."""


@dataclass(frozen=True)
class Key:
    """One key of one control: time (s), value (control units) and the interpolation of the segment
    that starts at this key (``linear``: SPEC.md eq. 2 / eq. 5; ``muscle``: the eq. 1 velocity profile)."""

    t: float
    value: float
    interp: str = "linear"


@dataclass(frozen=True, eq=False)
class Clip:
    """A saved unit placed on the timeline: it plays from ``start`` (s) on ``track``, scaled by
    ``intensity`` (MUL, SPEC.md section 4); clips are summed and clamped (ADD).

    ``unit`` is a facecore motion unit (``times`` (n,), ``values`` (n, 39), ``sample(t)``, ``name``); the
    document never mutates it, so clips can share one.
    """

    uid: int
    unit: Motion
    start: float = 0.0
    intensity: float = 1.0
    track: int = 0
    hold: float = 0.0

    @property
    def name(self) -> str:
        return str(getattr(self.unit, "name", "unit"))

    @property
    def duration(self) -> float:
        times = np.asarray(self.unit.times, dtype=np.float64)
        return float(times[-1] - times[0]) if len(times) else 0.0

    @property
    def end(self) -> float:
        return self.start + self.duration + self.hold

    def to_compose(self) -> ComposeClip:
        """The :class:`facecore.compose.Clip` that evaluates it (the Motion issue's timeline rules)."""
        from facecore.compose import Clip as ComposeClip

        return ComposeClip(self.unit, start=self.start, intensity=self.intensity, track=self.track,
                           hold=self.hold)

    def key(self) -> tuple[Any, ...]:
        """What makes two clips equal: placement plus the unit's samples (not the unit object)."""
        times = np.asarray(self.unit.times, dtype=np.float64)
        values = np.asarray(self.unit.values, dtype=np.float64)
        return (self.uid, self.name, self.start, self.intensity, self.track, self.hold, times.tobytes(),
                values.tobytes(), tuple(getattr(self.unit, "interpolation", ())))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Clip) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())


def evaluate_keys(keys: Sequence[Key], t: F64 | float, profile: MuscleProfile) -> F64:
    """Value of one control's key curve at times ``t`` (scalar or (m,)): the first value before the first
    key, the last after the last, each segment linear or eased by the muscle profile.

    Uses :func:`facecore.motion.interpolate` (relaxation toward rest mirrors the contraction ease), so the
    studio plays a segment exactly as a saved unit with the same keys does.
    """
    ts = np.asarray(t, dtype=np.float64)
    if not keys:
        return np.zeros_like(ts)
    kt = np.array([k.t for k in keys])
    kv = np.array([[k.value] for k in keys])
    out = interpolate(kt, kv, [k.interp for k in keys[:-1]], ts.ravel(), profile)
    result: F64 = np.asarray(out, dtype=np.float64)[..., 0].reshape(ts.shape)
    return result


__all__ = ["INTERPOLATIONS", "KEY_EPS", "Clip", "DocumentError", "Key", "evaluate_keys"]
