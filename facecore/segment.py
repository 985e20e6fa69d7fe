"""Segmentation of a motion into units where it comes to rest (the paper's section 3.1).

The paper: a unit is an action sequence and its end state; the motion has ended where
``Δf(t) = ||f(t) - f(t - Δt)|| < 0.05``. Here ``f`` is each control divided by its range (``SPAN``) so
degrees and fractions weigh alike, and ``Δt`` is the motion's sample step: a keyed motion is sampled at
``fps`` first (30 by default; at 30 fps the threshold is a range-scaled speed of 1.5 ranges per second).

Decisions: rests shorter than ``min_rest`` seconds are ignored (every muscle-profile key is a momentary
rest, v = 0); a unit keeps its end state, so each cut is at the end of the stillest part of a rest (the
last sample whose step is within a tenth of the threshold of the rest's smallest step), and the next unit
starts where the motion moves again. A rest at the very start or end of the motion is not a cut. Units are
returned with their times shifted to start at 0, linear between samples, redundant samples dropped.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .controls import SPAN
from .errors import MienError
from .motion import DEFAULT_FPS, Motion, simplify
from .units import Unit

FloatArray = NDArray[np.float64]

__all__ = [
    "DEFAULT_MIN_REST", "DEFAULT_THRESHOLD", "find_rests", "rest_steps", "segment", "segment_motion", "split_points",
]

DEFAULT_THRESHOLD = 0.05  # the paper's Δf threshold (section 3.1)
DEFAULT_MIN_REST = 0.2  # seconds


def rest_steps(values: FloatArray) -> FloatArray:
    """Δf per sample: (n,) with ``d[k] = ||(values[k] - values[k-1]) / SPAN||`` and ``d[0] = 0``.

    Parameters
    ----------
    values : (n, 39) face states at equal time steps
    """
    d = np.zeros(len(values))
    if len(values) > 1:
        d[1:] = np.linalg.norm(np.diff(values, axis=0) / SPAN, axis=1)
    return d


def _is_uniform(times: FloatArray) -> bool:
    if len(times) < 3:
        return False
    steps = np.diff(times)
    # The last step may be short (uniform_times appends the end).
    return bool(np.allclose(steps[:-1], steps[0], rtol=1e-6, atol=1e-9)) and steps[-1] <= steps[0] * (1 + 1e-6)


def _sampled(motion: Motion, fps: float | None) -> Motion:
    if fps is None and _is_uniform(motion.times) and all(m == "linear" for m in motion.interpolation):
        return motion
    return motion.resample(fps or DEFAULT_FPS)


def find_rests(
    times: FloatArray,
    values: FloatArray,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    min_rest: float = DEFAULT_MIN_REST,
) -> list[tuple[int, int]]:
    """Rests of a sampled motion: runs of samples (first, last), inclusive, whose steps Δf < ``threshold``.

    A run's duration counts from the sample before its first (the step starts there) to its last; runs
    shorter than ``min_rest`` seconds are dropped. ``times`` (n,), ``values`` (n, 39) at equal steps.
    """
    n = len(times)
    if n < 2:
        return [(0, n - 1)] if n else []
    d = rest_steps(values)
    still = d < threshold
    still[0] = still[1]
    runs: list[tuple[int, int]] = []
    k = 0
    while k < n:
        if not still[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and still[j + 1]:
            j += 1
        if times[j] - times[max(k - 1, 0)] >= min_rest - 1e-9:
            runs.append((k, j))
        k = j + 1
    return runs


def split_points(
    times: FloatArray,
    values: FloatArray,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    min_rest: float = DEFAULT_MIN_REST,
) -> list[int]:
    """Sample indices where one unit ends and the next begins (not including 0 and n - 1)."""
    n = len(times)
    d = rest_steps(values)
    cuts: list[int] = []
    for first, last in find_rests(times, values, threshold=threshold, min_rest=min_rest):
        if first <= 1 or last >= n - 1:
            continue  # a rest at the start or the end of the motion is not between two units
        run = d[first:last + 1]
        stillest = run <= run.min() + 0.1 * threshold
        cuts.append(first + int(np.flatnonzero(stillest)[-1]))
    return cuts


def segment(
    motion: Motion,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    min_rest: float = DEFAULT_MIN_REST,
    fps: float | None = None,
    name: str | None = None,
) -> list[Unit]:
    """Split ``motion`` into units where it comes to rest.

    Parameters
    ----------
    motion : any motion; keyed ones (or ``fps`` given) are sampled at ``fps`` (default 30)
    threshold : the paper's Δf bound on the range-scaled step between samples
    min_rest : seconds; shorter rests do not split
    name : units are called ``{name}_01``, ``{name}_02``, ... (default: the motion's name)

    Returns
    -------
    list of :class:`Unit`, times from 0, with provenance ``{segment: {source, index, start, end}}``.
    """
    if not (threshold > 0 and math.isfinite(threshold)):
        raise MienError(f"segment: threshold must be > 0, got {threshold!r}")
    if not (min_rest >= 0 and math.isfinite(min_rest)):
        raise MienError(f"segment: min_rest must be >= 0 seconds, got {min_rest!r}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):  # 0 is not "the default"
        raise MienError(f"segment: fps must be a positive number of samples per second, got {fps!r}")
    base = name or getattr(motion, "name", "motion")
    m = _sampled(motion, fps)
    bounds = [0, *split_points(m.times, m.values, threshold=threshold, min_rest=min_rest), m.n_keys - 1]
    units: list[Unit] = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        if b <= a and len(bounds) > 2:
            continue
        part = simplify(Motion(m.times[a:b + 1] - m.times[a], m.values[a:b + 1], "linear"))
        units.append(Unit.from_motion(
            part, name=f"{base}_{len(units) + 1:02d}",
            description=f"part {len(units) + 1} of {base}, {m.times[a]:.3f}..{m.times[b]:.3f} s",
            provenance={"segment": {"source": base, "index": len(units), "start": float(m.times[a]),
                                    "end": float(m.times[b])}}))
    return units


# ``facecore.segment`` is this module once it has been imported, so the lazy package export of the function
# is under this second name: ``facecore.segment_motion(motion)``.
segment_motion = segment
