"""Composition of motion units: MUL and ADD (the paper's section 3.2), sequencing, and a timeline of clips.

Every result is clamped to each control's range at both ends (the paper clamps at the maximum only; a
negative control such as a clenched jaw or a head angle can leave its range at the low end too).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .controls import HI, LO, N_CONTROLS
from .errors import MienError
from .motion import DEFAULT_FPS, MAX_TIME, Motion, MuscleProfile, relax_ease, uniform_times
from .units import Unit

FloatArray = NDArray[np.float64]

__all__ = ["DEFAULT_TRANSITION", "Clip", "Timeline", "add", "concat", "mul", "same_times", "seq"]

# Seconds of the muscle-profile transition `seq` inserts between a unit's end state and the next one's start.
DEFAULT_TRANSITION = 0.3
# Two key times closer than this are the same key (float noise from shifting and summing).
_TIME_TOL = 1e-9


def _name(u: Motion) -> str:
    return getattr(u, "name", "motion")


def _clamp(values: FloatArray) -> FloatArray:
    return np.asarray(np.clip(values, LO, HI), dtype=np.float64)


def _in_range(values: FloatArray) -> bool:
    return bool(np.all((values >= LO) & (values <= HI)))


def _per_frame(parts: Sequence[Motion], combine: Callable[[list[FloatArray]], FloatArray], fps: float
               ) -> tuple[FloatArray, FloatArray]:
    """SPEC.md section 4 clamps MUL and ADD at every *frame*. When no key leaves its range, clamping the keys
    is the same thing (between two keys both interpolations stay between the keys' values); when one does,
    the curve leaves the range somewhere between keys too, so the operands are sampled on frames (the
    union of their keys and a grid at ``fps``), combined and clamped frame by frame, linear between them."""
    start, end = min(p.start for p in parts), max(p.end for p in parts)
    grid = uniform_times(start, end, fps) if end > start else np.array([start])
    ts = _merge_times(np.concatenate([grid, *[p.times for p in parts]]))
    return ts, _clamp(combine([p.sample(ts) for p in parts]))


def mul(lam: float, unit: Motion, *, name: str | None = None, fps: float = DEFAULT_FPS) -> Unit:
    """MUL (section 3.2.1): every control of every frame times ``lam`` > 0, clamped to its range.

    The times and interpolation are the unit's while no scaled key leaves its range; otherwise the result
    is the unit sampled at ``fps`` (plus its keys), scaled and clamped frame by frame (see
    :func:`_per_frame`). Provenance ``{mul: [lam, name]}``.
    """
    if isinstance(lam, bool) or not isinstance(lam, (int, float, np.floating)) or not math.isfinite(lam):
        raise MienError(f"mul: the factor must be a real number, got {lam!r}")
    if not lam > 0:
        raise MienError(f"mul: the factor must be > 0 (the paper's lambda), got {lam!r}")
    src = _name(unit)
    label, desc, prov = name or f"{src}_x{lam:g}", f"{lam:g} x {src}", {"mul": [float(lam), src]}
    scaled = float(lam) * unit.values
    if _in_range(scaled):
        return Unit(unit.times, scaled, unit.interpolation, unit.profile, name=label, description=desc,
                    provenance=prov)
    ts, vals = _per_frame([unit], lambda v: float(lam) * v[0], fps)
    return Unit(ts, vals, "linear", unit.profile, name=label, description=desc, provenance=prov)


def same_times(a: Motion, b: Motion) -> str | None:
    """None when ``a`` and ``b`` have the same time sequence (to 1e-9 s), else one line saying how they differ."""
    na, nb = _name(a), _name(b)
    if a.n_keys != b.n_keys:
        return (f"{na!r} has {a.n_keys} keys ({a.start:g}..{a.end:g} s) and {nb!r} has {b.n_keys} "
                f"({b.start:g}..{b.end:g} s)")
    diff = np.abs(a.times - b.times) > _TIME_TOL
    if diff.any():
        i = int(np.argmax(diff))
        return (f"key {i} is at {a.times[i]:g} s in {na!r} but at {b.times[i]:g} s in {nb!r}"
                f" ({int(diff.sum())} of {a.n_keys} keys differ)")
    return None


def add(
    a: Motion,
    b: Motion,
    *,
    resample: bool = False,
    fps: float = DEFAULT_FPS,
    name: str | None = None,
) -> Unit:
    """ADD (section 3.2.2): ``a + b`` frame by frame, control by control, clamped to each range (key by
    key while no sum leaves its range; otherwise on frames at ``fps``, see :func:`_per_frame`).

    The paper requires the same time sequence; a difference is a :class:`MienError` that says how they
    differ. With ``resample=True`` (this project's extension, explicit) both are sampled on a common
    sequence: the union of their keys and a grid at ``fps`` over the span of both, linear between samples.
    Outside its own span a unit holds its first / last state (as :meth:`Motion.sample` does).
    """
    na, nb = _name(a), _name(b)
    label = name or f"{na}+{nb}"
    prov = {"add": [na, nb]}
    if not resample:
        why = same_times(a, b)
        if why is not None:
            raise MienError(f"add: time sequences differ: {why}; resample explicitly (--resample) to add them")
        if a.interpolation != b.interpolation:
            i = next(k for k, (x, y) in enumerate(zip(a.interpolation, b.interpolation, strict=True)) if x != y)
            raise MienError(f"add: segment {i} is {a.interpolation[i]} in {na!r} but {b.interpolation[i]} in "
                            f"{nb!r}; resample explicitly to add them")
        if "muscle" in a.interpolation and a.profile != b.profile:
            raise MienError(f"add: {na!r} and {nb!r} use different muscle profiles; resample explicitly")
        summed = a.values + b.values
        if _in_range(summed):
            return Unit(a.times, summed, a.interpolation, a.profile, name=label, description=f"{na} + {nb}",
                        provenance=prov)
        ts_f, vals_f = _per_frame([a, b], lambda v: v[0] + v[1], fps)
        return Unit(ts_f, vals_f, "linear", a.profile, name=label, description=f"{na} + {nb}", provenance=prov)
    start, end = min(a.start, b.start), max(a.end, b.end)
    grid = uniform_times(start, end, fps) if end > start else np.array([start])
    ts = _merge_times(np.concatenate([grid, a.times, b.times]))
    prov_r: dict[str, object] = {"add": [na, nb], "resample": {"fps": float(fps)}}
    return Unit(ts, _clamp(a.sample(ts) + b.sample(ts)), "linear", a.profile, name=label,
                description=f"{na} + {nb} (resampled)", provenance=prov_r)


def _merge_times(ts: FloatArray) -> FloatArray:
    """Sorted unique times, merging those closer than the tolerance."""
    s = np.sort(ts)
    keep = np.concatenate([[True], np.diff(s) > _TIME_TOL])
    out: FloatArray = s[keep]
    return out


def seq(
    a: Motion,
    b: Motion,
    *,
    transition: float = DEFAULT_TRANSITION,
    name: str | None = None,
) -> Unit:
    """``a`` then ``b``: b's keys shifted to start where a ends.

    When a's end state is b's first state they join at that key. Otherwise a ``"muscle"`` segment of
    ``transition`` seconds goes from a's end state to b's first state (contraction and relaxation per
    control as eq. 1 prescribes); ``transition = 0`` with differing states is an error (a jump).
    """
    na, nb = _name(a), _name(b)
    if not (math.isfinite(transition) and 0 <= transition <= MAX_TIME):
        raise MienError(f"seq: transition must be 0 to {MAX_TIME:g} seconds, got {transition!r}")
    end = a.end + transition + b.duration
    if end > MAX_TIME:
        raise MienError(f"seq: {na!r} then {nb!r} would end at {end:g} s, beyond the +-{MAX_TIME:g} s a unit "
                        f"may span")
    uses_muscle = "muscle" in a.interpolation or "muscle" in b.interpolation
    if uses_muscle and a.profile != b.profile and "muscle" in a.interpolation and "muscle" in b.interpolation:
        raise MienError(f"seq: {na!r} and {nb!r} use different muscle profiles")
    profile = a.profile if "muscle" in a.interpolation else b.profile
    bt = b.times - b.start
    if np.array_equal(a.end_state, b.values[0]):
        times = np.concatenate([a.times, a.end + bt[1:]])
        values = np.concatenate([a.values, b.values[1:]])
        modes = a.interpolation + b.interpolation
        prov: dict[str, object] = {"seq": [na, nb]}
    else:
        if transition == 0:
            raise MienError(f"seq: {na!r} ends in a different state than {nb!r} starts; give a transition > 0")
        times = np.concatenate([a.times, a.end + transition + bt])
        values = np.concatenate([a.values, b.values])
        modes = a.interpolation + ("muscle",) + b.interpolation
        prov = {"seq": [na, nb], "transition": float(transition)}
    return Unit(times, values, modes, profile, name=name or f"{na}_{nb}", description=f"{na}, then {nb}",
                provenance=prov)


def concat(units: Sequence[Motion], *, transition: float = DEFAULT_TRANSITION, name: str | None = None) -> Unit:
    """``seq`` over several units in order; provenance ``{seq: [names...], transition: T}``."""
    if not units:
        raise MienError("concat: no units given")
    out = units[0]
    for u in units[1:]:
        out = seq(out, u, transition=transition)
    names = [_name(u) for u in units]
    prov: dict[str, object] = {"seq": names}
    if transition > 0:
        prov["transition"] = float(transition)
    return Unit(out.times, out.values, out.interpolation, out.profile, name=name or "_".join(names),
                description=", then ".join(names), provenance=prov)


@dataclass(frozen=True, eq=False)
class Clip:
    """One unit placed on a timeline.

    Attributes
    ----------
    unit : the motion it plays; local time 0 is the unit's first key
    start : timeline seconds where the unit's first key plays
    intensity : MUL factor >= 0 applied before summing (0 mutes; the sum is clamped, not each clip)
    track : lane index in the studio; clips on any tracks sum
    hold : seconds the end state is held after the unit ends
    release : seconds after the hold over which the end state relaxes to rest (mirrored muscle profile)
    """

    unit: Motion
    start: float = 0.0
    intensity: float = 1.0
    track: int = 0
    hold: float = 0.0
    release: float = 0.0

    def __post_init__(self) -> None:
        for name in ("start", "intensity", "hold", "release"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise MienError(f"clip: {name} must be a finite number, got {v!r}")
        for name in ("intensity", "hold", "release"):
            if getattr(self, name) < 0:
                raise MienError(f"clip: {name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def end(self) -> float:
        """Timeline seconds where the clip stops contributing."""
        return self.start + self.unit.duration + self.hold + self.release

    def contribution(self, t: object) -> FloatArray:
        """(m, 39) what the clip adds at timeline times ``t`` (m,): 0 outside [start, end]."""
        ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.zeros((len(ts), N_CONTROLS))
        local = ts - self.start
        d = self.unit.duration
        play = (local >= 0) & (local <= d)
        if play.any():
            out[play] = self.unit.sample(self.unit.start + local[play])
        held = (local > d) & (local <= d + self.hold)
        out[held] = self.unit.end_state
        if self.release > 0:
            rel = (local > d + self.hold) & (local <= d + self.hold + self.release)
            if rel.any():
                u = (local[rel] - d - self.hold) / self.release
                w = relax_ease(u, self.unit.profile)  # relaxation to rest (section 4)
                out[rel] = self.unit.end_state * (1.0 - w)[:, None]
        return self.intensity * out


class Timeline:
    """Clips summed into one face state at any time, clamped (the studio's timeline evaluates this).

    ``evaluate(t)`` is (39,); ``sample(times)`` is (m, 39); ``to_unit(fps)`` bakes it into a unit.
    Where no clip is active the face is at rest.
    """

    def __init__(self, clips: Iterable[Clip] = ()) -> None:
        self.clips: list[Clip] = list(clips)

    @property
    def start(self) -> float:
        return min((c.start for c in self.clips), default=0.0)

    @property
    def end(self) -> float:
        return max((c.end for c in self.clips), default=0.0)

    @property
    def tracks(self) -> list[int]:
        return sorted({c.track for c in self.clips})

    def sample(self, times: object, *, tracks: Iterable[int] | None = None) -> FloatArray:
        """(m, 39) the clamped sum of the active clips at each of ``times`` (m,); only ``tracks`` if given."""
        ts = np.atleast_1d(np.asarray(times, dtype=np.float64))
        only = None if tracks is None else set(tracks)
        total = np.zeros((len(ts), N_CONTROLS))
        for c in self.clips:
            if only is not None and c.track not in only:
                continue
            if c.intensity == 0:
                continue
            total += c.contribution(ts)
        return _clamp(total)

    def evaluate(self, t: float, *, tracks: Iterable[int] | None = None) -> FloatArray:
        """(39,) the face state at timeline time ``t``."""
        out: FloatArray = self.sample(np.array([float(t)]), tracks=tracks)[0]
        return out

    def to_unit(self, fps: float = DEFAULT_FPS, *, name: str = "timeline", start: float | None = None,
                end: float | None = None) -> Unit:
        """The timeline sampled at ``fps`` over [start, end] (default: all clips) as a linear unit."""
        s = self.start if start is None else start
        e = self.end if end is None else end
        ts = uniform_times(s, e, fps) if e > s else np.array([s])
        prov: dict[str, object] = {"timeline": [
            {"unit": _name(c.unit), "start": float(c.start), "intensity": float(c.intensity),
             "track": int(c.track)} for c in self.clips]}
        return Unit(ts, self.sample(ts), "linear", MuscleProfile(), name=name, provenance=prov)
