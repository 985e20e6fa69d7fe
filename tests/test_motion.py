"""The muscle velocity profile (eq. 1) and keyed motions: sampling, resampling, interpolation modes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

import facecore as fc
from facecore.errors import MienError
from facecore.motion import Motion, MuscleProfile, muscle_ease, simplify, uniform_times, velocity_profile

PROFILES = [MuscleProfile(), MuscleProfile(0.2, 0.05, 0.7), MuscleProfile(0.7, 0.4, 0.1), MuscleProfile(0.5, 3, 8)]


@pytest.mark.parametrize("p", PROFILES, ids=str)
@pytest.mark.parametrize("T, change", [(1.0, 1.0), (0.4, -0.25), (2.5, 0.95)])
def test_velocity_profile_zero_at_ends_one_peak_integral(p, T, change):
    # v(0) = v(T) = 0
    assert velocity_profile(0.0, T, change, p) == pytest.approx(0.0, abs=1e-12)
    assert velocity_profile(T, T, change, p) == pytest.approx(0.0, abs=1e-12)
    # one peak, at eps*T: increasing before, decreasing after (in magnitude)
    t = np.linspace(0, T, 20001)
    v = np.abs(velocity_profile(t, T, change, p))
    k = int(np.argmax(v))
    assert t[k] == pytest.approx(p.epsilon * T, abs=T / 10000)
    assert (np.diff(v[: k + 1]) >= -1e-12).all() and (np.diff(v[k:]) <= 1e-12).all()
    # integral over [0, T] is the change between the keys (quad with the kink at the peak as a break)
    f = lambda s: float(velocity_profile(s, T, change, p))  # noqa: E731
    total = quad(f, 0, p.epsilon * T, epsabs=1e-13)[0] + quad(f, p.epsilon * T, T, epsabs=1e-13)[0]
    assert total == pytest.approx(change, rel=1e-9, abs=1e-12)
    # continuous at the peak (the project's choice of per-side amplitude)
    e = p.epsilon * T
    assert velocity_profile(e - 1e-9, T, change, p) == pytest.approx(velocity_profile(e + 1e-9, T, change, p), rel=1e-6)
    # zero outside [0, T]
    assert velocity_profile(-0.1, T, change, p) == 0.0 and velocity_profile(T + 0.1, T, change, p) == 0.0


@pytest.mark.parametrize("p", PROFILES, ids=str)
def test_ease_integrates_velocity_monotonic_hits_keys(p):
    T, r0, r1 = 0.8, 0.05, 0.29
    t = np.linspace(0, T, 4001)
    pos = r0 + (r1 - r0) * muscle_ease(t / T, p)
    assert pos[0] == r0 and pos[-1] == r1  # hits both keys exactly
    assert (np.diff(pos) >= 0).all()  # monotonic
    # the ease is the integral of the velocity: compare with cumulative trapezoid integration
    v = velocity_profile(t, T, r1 - r0, p)
    cum = r0 + np.concatenate([[0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(t))])
    assert np.abs(cum - pos).max() < 1e-6


def test_profile_validation_and_mirror():
    with pytest.raises(MienError, match="epsilon"):
        MuscleProfile(epsilon=1.0)
    with pytest.raises(MienError, match="sigma1"):
        MuscleProfile(sigma1=0.0)
    with pytest.raises(MienError, match="duration"):
        velocity_profile(0.1, 0.0)
    p = MuscleProfile(0.3, 0.1, 0.25)
    m = p.mirrored()
    assert (m.epsilon, m.sigma1, m.sigma2) == pytest.approx((0.7, 0.25, 0.1))
    t = np.linspace(0, 1, 101)
    assert np.allclose(velocity_profile(t, 1, 1, m), velocity_profile(1 - t, 1, 1, p))
    from facecore.motion import muscle_ease, relax_ease

    np.testing.assert_allclose(relax_ease(t, p), muscle_ease(t, m), atol=1e-9)


def _two_keys(a: dict[str, float], b: dict[str, float], mode: str) -> Motion:
    return Motion([1.0, 2.0], np.stack([fc.from_mapping(a), fc.from_mapping(b)]), mode)


def test_sample_clamps_in_time_and_linear_is_eq2():
    m = _two_keys({"jaw_open": 0.2}, {"jaw_open": 0.6}, "linear")
    j = fc.INDEX["jaw_open"]
    assert m.sample(0.0)[j] == 0.2 and m.sample(-5)[j] == 0.2
    assert m.sample(3.0)[j] == 0.6 and m.sample(1e9)[j] == 0.6
    assert m.sample(1.25)[j] == pytest.approx(0.3)
    out = m.sample([0.5, 1.5, 2.5])
    assert out.shape == (3, 39) and out[:, j] == pytest.approx([0.2, 0.4, 0.6])


def test_muscle_contraction_and_relaxation_are_mirrored():
    up = _two_keys({"zygomatic_major_l": 0.0}, {"zygomatic_major_l": 0.3}, "muscle")
    down = _two_keys({"zygomatic_major_l": 0.3}, {"zygomatic_major_l": 0.0}, "muscle")
    j = fc.INDEX["zygomatic_major_l"]
    t = np.linspace(1, 2, 41)
    a = up.sample(t)[:, j]
    b = down.sample(t)[:, j]
    # relaxing retraces the contraction backwards in time
    assert np.allclose(b, a[::-1], atol=1e-12)
    # and the default contraction is fast first (peak at 0.4): past half the change before mid-segment
    assert up.sample(1.5)[j] > 0.15
    # not the linear path
    assert abs(up.sample(1.3)[j] - 0.09) > 1e-3


def test_per_segment_modes_and_checks():
    r = fc.zeros(3)
    r[:, fc.INDEX["jaw_open"]] = [0, 1, 0]
    m = Motion([0, 1, 2], r, ["linear", "muscle"])
    assert m.interpolation == ("linear", "muscle")
    assert m.sample(0.5)[fc.INDEX["jaw_open"]] == pytest.approx(0.5)
    with pytest.raises(MienError, match="increase"):
        Motion([0, 1, 1], r)
    with pytest.raises(MienError, match="2 modes"):
        Motion([0, 1, 2], r, ["linear"])
    with pytest.raises(MienError, match="cubic"):
        Motion([0, 1, 2], r, "cubic")
    with pytest.raises(MienError, match=r"\(3, 39\)"):
        Motion([0, 1, 2], fc.zeros(2))


def test_resample_includes_both_ends_and_matches_sample():
    r = fc.zeros(2)
    r[1, fc.INDEX["eyelid_l"]] = 1
    m = Motion([0.0, 0.35], r, "muscle")
    s = m.resample(30)
    assert s.times[0] == 0.0 and s.times[-1] == 0.35
    assert np.allclose(np.diff(s.times)[:-1], 1 / 30)
    assert np.allclose(s.values, m.sample(s.times))
    assert uniform_times(0, 1, 4).tolist() == [0, 0.25, 0.5, 0.75, 1.0]
    one = Motion([2.0], fc.zeros())
    assert one.duration == 0 and one.sample(7).shape == (39,) and one.resample(30).n_keys == 1


def test_simplify_drops_only_redundant_keys():
    t = np.linspace(0, 1, 31)
    r = fc.zeros(31)
    r[:, fc.INDEX["jaw_open"]] = np.minimum(t, 0.5)  # a ramp then a hold: 3 keys carry it
    m = simplify(Motion(t, r))
    assert m.n_keys == 3
    assert np.allclose(m.sample(t), r)
