"""Motions: keyed face states over time, and the muscle velocity profile of the paper's eq. 1.

A motion is an increasing time sequence ``times`` (n,) with face states ``values`` (n, 39) (SPEC.md
section 4) and one interpolation mode per segment between neighbouring keys:

- ``"linear"``: the paper's eq. 2 / eq. 5, ``r = r0 + (r1 - r0) * u`` with ``u`` the segment's time fraction;
- ``"muscle"``: the paper's eq. 1. The velocity is a single-peaked bell made of two Gaussians of different
  widths meeting at ``epsilon * T``; its integral (the "ease") replaces ``u``. Contraction (a control moving
  away from rest, 0) uses the profile as given; relaxation (moving back toward rest) uses its mirror image
  in time, ``v_relax(t) = v(T - t)``, so relaxing retraces a contraction backwards (the paper: "the two are
  mirror images").

Decisions the paper leaves open, made here:

1. ``sigma1`` and ``sigma2`` are fractions of the segment duration T, so one profile fits segments of any
   length. Defaults ``epsilon = 0.4`` (the peak comes early: a contraction starts fast and settles slowly,
   the paper's "fast first, slow after" of the yawn), ``sigma1 = 0.2``, ``sigma2 = 0.3``: each side spans
   two of its own standard deviations.
2. Eq. 1 has one amplitude A for both halves; with two different offsets b1 != b2 that makes v jump at the
   peak. Each half is scaled by ``1 / (1 - b_i / A)`` instead so v is continuous, peaks exactly at
   ``epsilon * T`` and still has the form "Gaussian minus a constant" on each side. A is then set so that
   the integral over [0, T] is the change between the keys.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import erf

from .controls import N_CONTROLS, SPAN, check_state
from .errors import MienError

FloatArray = NDArray[np.float64]

__all__ = [
    "DEFAULT_EPSILON", "DEFAULT_FPS", "DEFAULT_SIGMA1", "DEFAULT_SIGMA2", "EPSILON_RANGE", "INTERPOLATIONS",
    "MAX_SAMPLES", "SIGMA_RANGE",
    "MAX_TIME", "Motion", "MuscleProfile", "interpolate", "muscle_ease", "relax_ease", "simplify",
    "uniform_times",
    "velocity_profile",
]

INTERPOLATIONS: tuple[str, ...] = ("linear", "muscle")
DEFAULT_EPSILON = 0.4
DEFAULT_SIGMA1 = 0.2
DEFAULT_SIGMA2 = 0.3
# Frame rate used when a motion must be sampled (segmentation, ADD with resampling, exports): a common
# video rate; the paper's FAP streams run at 25.
DEFAULT_FPS = 30.0
# Key times lie within +-MAX_TIME seconds (11.6 days): far beyond any facial motion, and small enough that
# float64 still resolves nanoseconds, so "times increase" and sums such as a sequence's offsets stay exact.
MAX_TIME = 1e6
# At most this many samples from one uniform sampling (about 9 hours at 30 fps, 312 MB of face states):
# a unit that would need more is a typo in its times or the frame rate, not a motion to allocate.
MAX_SAMPLES = 1_000_000


# Where eq. 1 is well defined in double precision: a bell narrower than 1 % of T (or a peak closer than 1 %
# to an end) underflows its squared width (1e-300 squared is 0: a division by zero), and far above 10 the
# bell is a parabola to double precision and the offsets cancel badly. A test sweeps the corners.
EPSILON_RANGE = (0.01, 0.99)
SIGMA_RANGE = (0.01, 10.0)


@dataclass(frozen=True)
class MuscleProfile:
    """The parameters of eq. 1: peak at ``epsilon * T``, widths ``sigma1 * T`` before, ``sigma2 * T`` after."""

    epsilon: float = DEFAULT_EPSILON
    sigma1: float = DEFAULT_SIGMA1
    sigma2: float = DEFAULT_SIGMA2

    def __post_init__(self) -> None:
        for name in ("epsilon", "sigma1", "sigma2"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise MienError(f"muscle profile: {name} must be a finite number, got {v!r}")
        lo, hi = EPSILON_RANGE
        if not lo <= self.epsilon <= hi:
            raise MienError(f"muscle profile: epsilon must be in [{lo:g}, {hi:g}] (the peak as a fraction of T), "
                            f"got {self.epsilon!r}")
        for name in ("sigma1", "sigma2"):
            v = getattr(self, name)
            lo, hi = SIGMA_RANGE
            if not lo <= v <= hi:
                raise MienError(f"muscle profile: {name} must be in [{lo:g}, {hi:g}] (a fraction of T), got {v!r}")

    def mirrored(self) -> MuscleProfile:
        """The relaxation profile: the contraction profile reflected in time, ``v(T - t)``."""
        return MuscleProfile(1.0 - self.epsilon, self.sigma2, self.sigma1)

    def is_default(self) -> bool:
        return self == MuscleProfile()


def _half_terms(width: float, sigma: float) -> tuple[float, float]:
    """For one half of the bell spanning ``width`` (fraction of T) with std ``sigma``: (1 - b, integral).

    The half's shape is ``(g - b) / (1 - b)`` with ``g = exp(-x^2 / 2 sigma^2)`` and ``b = g(width)``, so it
    is 1 at the peak and 0 at the segment's end; ``integral`` is its area over the half.
    """
    one_minus_b = -math.expm1(-(width * width) / (2.0 * sigma * sigma))
    b = 1.0 - one_minus_b
    gauss_area = sigma * math.sqrt(math.pi / 2.0) * math.erf(width / (math.sqrt(2.0) * sigma))
    return one_minus_b, (gauss_area - b * width) / one_minus_b


def _shape(u: FloatArray, p: MuscleProfile) -> FloatArray:
    """The bell with peak 1 at u = epsilon, 0 at u = 0 and 1, 0 outside; u (m,) fraction of T."""
    e = p.epsilon
    left = u <= e
    sig = np.where(left, p.sigma1, p.sigma2)
    width = np.where(left, e, 1.0 - e)
    x = u - e
    # (exp(-x^2/2s^2) - exp(-w^2/2s^2)) / (1 - exp(-w^2/2s^2)), written with expm1 so that wide bells keep
    # their precision.
    num = np.exp(-(x * x) / (2.0 * sig * sig)) * -np.expm1(-(width * width - x * x) / (2.0 * sig * sig))
    den = -np.expm1(-(width * width) / (2.0 * sig * sig))
    out = num / den
    out[(u < 0.0) | (u > 1.0)] = 0.0
    return np.maximum(out, 0.0)


def _area(p: MuscleProfile) -> float:
    """Area of the unit-peak bell over u in [0, 1]."""
    return _half_terms(p.epsilon, p.sigma1)[1] + _half_terms(1.0 - p.epsilon, p.sigma2)[1]


def velocity_profile(
    t: object,
    duration: float = 1.0,
    change: float = 1.0,
    profile: MuscleProfile | None = None,
) -> FloatArray:
    """Eq. 1: the velocity of one control moving by ``change`` over ``duration`` seconds.

    Parameters
    ----------
    t : scalar or (m,) float, seconds from the segment's start; 0 outside [0, duration]
    duration : T > 0, seconds
    change : the change between the keys (any sign); the integral over [0, T] equals it
    profile : epsilon, sigma1, sigma2 (defaults when None)

    Returns
    -------
    (m,) float64 (or a 0-d array for scalar ``t``), units of ``change`` per second. v(0) = v(T) = 0 and the
    single peak is at ``epsilon * T``.
    """
    p = profile or MuscleProfile()
    if not duration > 0.0:
        raise MienError(f"velocity profile: duration must be > 0, got {duration!r}")
    tt = np.asarray(t, dtype=np.float64)
    u = np.atleast_1d(tt / duration)
    v = _shape(u, p) * (change / (duration * _area(p)))
    return v.reshape(tt.shape)


def muscle_ease(u: object, profile: MuscleProfile | None = None) -> FloatArray:
    """The position eq. 1 integrates to, as a fraction of the change: 0 at u = 0, 1 at u = 1, monotonic.

    Parameters
    ----------
    u : scalar or (m,) float, fraction of the segment's duration; clamped to [0, 1]
    profile : epsilon, sigma1, sigma2 (defaults when None)

    Returns
    -------
    float64 array of the shape of ``u``. Closed form through erf, exact to rounding.
    """
    p = profile or MuscleProfile()
    uu = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    e = p.epsilon
    omb1, area1 = _half_terms(e, p.sigma1)
    omb2, area2 = _half_terms(1.0 - e, p.sigma2)
    b1, b2 = 1.0 - omb1, 1.0 - omb2
    r2 = math.sqrt(2.0)
    s1, s2 = p.sigma1, p.sigma2
    # 1. Area of the left half from 0 to u (u <= epsilon).
    left = (s1 * math.sqrt(math.pi / 2.0) * (erf((np.minimum(uu, e) - e) / (r2 * s1)) + math.erf(e / (r2 * s1)))
            - b1 * np.minimum(uu, e)) / omb1
    # 2. Area of the right half from epsilon to u (u > epsilon), 0 before the peak.
    x = np.maximum(uu - e, 0.0)
    right = (s2 * math.sqrt(math.pi / 2.0) * erf(x / (r2 * s2)) - b2 * x) / omb2
    out = (left + right) / (area1 + area2)
    # Rounding can leave 1 - 1e-16 at u = 1; the keys must be hit exactly.
    out = np.where(uu >= 1.0, 1.0, np.where(uu <= 0.0, 0.0, np.clip(out, 0.0, 1.0)))
    return np.asarray(out, dtype=np.float64)



def relax_ease(u: FloatArray | float, profile: MuscleProfile | None = None) -> FloatArray:
    """The relaxation ease: the contraction ease mirrored in time, ``1 - muscle_ease(1 - u)``, which is the
    ease of ``profile.mirrored()`` (section 4: contraction and relaxation are mirror images)."""
    return 1.0 - muscle_ease(1.0 - np.asarray(u, dtype=np.float64), profile)

def _modes(interpolation: str | Sequence[str], n_segments: int) -> tuple[str, ...]:
    if isinstance(interpolation, str):
        modes: tuple[str, ...] = (interpolation,) * n_segments
    else:
        modes = tuple(interpolation)
        if len(modes) != n_segments:
            raise MienError(f"interpolation: expected {n_segments} modes (one per segment), got {len(modes)}")
    for m in modes:
        if m not in INTERPOLATIONS:
            raise MienError(f"interpolation: {m!r} is not one of {', '.join(INTERPOLATIONS)}")
    return modes


def interpolate(
    times: FloatArray,
    values: FloatArray,
    modes: Sequence[str],
    t: object,
    profile: MuscleProfile | None = None,
) -> FloatArray:
    """Sample keyed states at times ``t``; before the first key the first state, after the last the last.

    Parameters
    ----------
    times : (n,) strictly increasing seconds
    values : (n, 39) face states at the keys
    modes : (n - 1,) "linear" or "muscle" per segment
    t : scalar or (m,) seconds
    profile : the eq. 1 parameters for "muscle" segments

    Returns
    -------
    (39,) for scalar ``t``, else (m, 39) float64.
    """
    p = profile or MuscleProfile()
    tt = np.asarray(t, dtype=np.float64)
    scalar = tt.ndim == 0
    ts = np.atleast_1d(tt).ravel()
    n = len(times)
    if n == 1:
        out = np.repeat(values[:1], len(ts), axis=0)
        return out[0] if scalar else out
    # 1. Which segment each sample falls in, and its fraction u of that segment (clamped outside).
    # Clamped in time first: before the first key is the first state, after the last the last, and a far-off
    # t (1e308) must not overflow the fraction below.
    ts = np.clip(ts, times[0], times[-1])
    seg = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, n - 2)
    t0, t1 = times[seg], times[seg + 1]
    u = np.clip((ts - t0) / (t1 - t0), 0.0, 1.0)
    r0, r1 = values[seg], values[seg + 1]
    # 2. The weight per sample and control: u for linear segments, the ease for muscle ones, mirrored for
    #    the controls that relax (move back toward rest) in that segment.
    w = np.repeat(u[:, None], values.shape[1], axis=1)
    is_muscle = np.array([m == "muscle" for m in modes], dtype=bool)[seg]
    if is_muscle.any():
        um = u[is_muscle]
        ease_c = muscle_ease(um, p)
        ease_r = relax_ease(um, p)
        relax = np.abs(r1[is_muscle]) < np.abs(r0[is_muscle])
        w[is_muscle] = np.where(relax, ease_r[:, None], ease_c[:, None])
    out = r0 + w * (r1 - r0)
    # Exactly the key state at (and beyond) the keys, whatever rounding the blend does.
    out[u >= 1.0] = r1[u >= 1.0]
    out[u <= 0.0] = r0[u <= 0.0]
    return out[0] if scalar else out


def uniform_times(start: float, end: float, fps: float) -> FloatArray:
    """Times ``start + k / fps`` up to ``end``; ``end`` itself is appended when the step does not land on it."""
    if not (math.isfinite(fps) and fps > 0.0):
        raise MienError(f"fps must be a positive number, got {fps!r}")
    if not end >= start:
        raise MienError(f"time range {start!r}..{end!r} is empty")
    n = (end - start) * fps
    if not n < MAX_SAMPLES:
        raise MienError(f"{end - start:g} s at {fps:g} fps would be {n:.3g} samples, more than the "
                        f"{MAX_SAMPLES:,} Mien samples at once (lower the frame rate or shorten the motion)")
    k = int(math.floor(n + 1e-9))
    ts = start + np.arange(k + 1, dtype=np.float64) / fps
    if end - ts[-1] > 1e-9:
        ts = np.append(ts, end)
    else:
        ts[-1] = end  # land exactly on the last key
    return ts


class Motion:
    """Keyed face states over time.

    Attributes
    ----------
    times : (n,) float64, strictly increasing seconds, n >= 1
    values : (n, 39) float64 face states (not clamped here: composition and loading clamp)
    interpolation : (n - 1,) tuple of "linear" / "muscle", one per segment
    profile : :class:`MuscleProfile` for the "muscle" segments
    """

    times: FloatArray
    values: FloatArray
    interpolation: tuple[str, ...]
    profile: MuscleProfile

    def __init__(
        self,
        times: object,
        values: object,
        interpolation: str | Sequence[str] = "linear",
        profile: MuscleProfile | None = None,
    ) -> None:
        ts = np.array(times, dtype=np.float64).reshape(-1)
        vs = np.array(check_state(values, what="motion values"), dtype=np.float64)
        if vs.ndim == 1:
            vs = vs[None, :]
        if len(ts) == 0:
            raise MienError("a motion needs at least one key")
        if vs.shape != (len(ts), N_CONTROLS):
            raise MienError(f"motion values must be ({len(ts)}, 39) for {len(ts)} times, got {vs.shape}")
        if not np.isfinite(ts).all():
            raise MienError("motion times must be finite numbers")
        if np.abs(ts).max() > MAX_TIME:
            i = int(np.argmax(np.abs(ts) > MAX_TIME))
            raise MienError(f"motion times must lie within +-{MAX_TIME:g} s: times[{i}] = {float(ts[i]):g}")
        if len(ts) > 1 and not (np.diff(ts) > 0).all():
            i = int(np.argmax(np.diff(ts) <= 0))
            raise MienError(f"motion times must increase: times[{i + 1}] = {float(ts[i + 1])!r} after "
                            f"{float(ts[i])!r}")
        ts.setflags(write=False)
        vs.setflags(write=False)
        self.times = ts
        self.values = vs
        self.interpolation = _modes(interpolation, len(ts) - 1)
        self.profile = profile or MuscleProfile()

    # --- shape --------------------------------------------------------------------------------------
    @property
    def n_keys(self) -> int:
        return len(self.times)

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    @property
    def end_state(self) -> FloatArray:
        """(39,) the state the motion comes to: the last key."""
        return np.array(self.values[-1])

    # --- sampling -----------------------------------------------------------------------------------
    def sample(self, t: object) -> FloatArray:
        """The face state at ``t`` seconds: (39,) for a scalar, (m, 39) for (m,) times; clamped in time."""
        return interpolate(self.times, self.values, self.interpolation, t, self.profile)

    def resample(self, fps: float = DEFAULT_FPS) -> Motion:
        """Sampled at ``fps`` from the first key to the last (the paper's step 4), linear between samples."""
        ts = uniform_times(self.start, self.end, fps)
        return Motion(ts, self.sample(ts), "linear", self.profile)

    def moving(self, tol: float = 0.0) -> list[int]:
        """Indices of the controls whose value changes over the keys by more than ``tol``."""
        rng = self.values.max(axis=0) - self.values.min(axis=0)
        return [int(i) for i in np.flatnonzero(rng > tol)]

    def shifted(self, dt: float) -> Motion:
        """The same motion ``dt`` seconds later."""
        return Motion(self.times + dt, self.values, self.interpolation, self.profile)

    def __repr__(self) -> str:
        modes = sorted(set(self.interpolation)) or ["-"]
        return (f"{type(self).__name__}({self.n_keys} keys, {self.start:g}..{self.end:g} s, "
                f"{'/'.join(modes)})")


def simplify(motion: Motion, tol: float = 1e-12) -> Motion:
    """Drop keys that linear interpolation of their kept neighbours reproduces within ``tol`` (range-scaled).

    Ramer-Douglas-Peucker on the range-scaled states. Only for all-linear motions (a sampled motion); keeps
    the first and last key.
    """
    if any(m != "linear" for m in motion.interpolation):
        raise MienError("simplify works on linear motions only (resample first)")
    ts, f = motion.times, motion.values / SPAN
    keep = np.zeros(len(ts), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(ts) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        u = (ts[i + 1:j] - ts[i]) / (ts[j] - ts[i])
        line = f[i] + u[:, None] * (f[j] - f[i])
        err = np.abs(f[i + 1:j] - line).max(axis=1)
        k = int(np.argmax(err))
        if err[k] > tol:
            m = i + 1 + k
            keep[m] = True
            stack.extend([(i, m), (m, j)])
    return Motion(ts[keep], motion.values[keep], "linear", motion.profile)
