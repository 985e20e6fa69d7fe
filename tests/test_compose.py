"""MUL, ADD (section 3.2), sequencing and the timeline of clips."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.compose import Clip, Timeline, add, concat, mul, same_times, seq
from facecore.errors import MienError
from facecore.units import Unit, pose_unit

J = fc.INDEX["jaw_open"]
Z = fc.INDEX["zygomatic_major_l"]
P = fc.INDEX["head_pitch"]


def _unit(name, times, **cols):
    v = fc.zeros(len(times))
    for k, col in cols.items():
        v[:, fc.INDEX[k]] = col
    return Unit(times, v, "linear", name=name)


def test_mul_scales_and_clamps_at_both_ends():
    u = _unit("u", [0, 1], jaw_open=[-0.2, 0.6], zygomatic_major_l=[0.1, 0.2], head_pitch=[-30, 60])
    m = mul(2.0, u).sample(u.times)  # clamped per frame, so compare at the original keys
    assert m[:, J].tolist() == pytest.approx([-0.3, 1.0])  # low end -0.4 -> -0.3, high end 1.2 -> 1.0
    assert m[:, Z].tolist() == pytest.approx([0.2, 0.3])  # 0.4 -> the 0.3 cap
    assert m[:, P].tolist() == pytest.approx([-45.0, 90.0])
    half = mul(0.5, u)
    assert half.values[:, J].tolist() == pytest.approx([-0.1, 0.3])
    assert np.array_equal(half.times, u.times) and half.provenance == {"mul": [0.5, "u"]}
    for bad in (0, -1, float("nan"), float("inf"), True):
        with pytest.raises(MienError, match="mul"):
            mul(bad, u)


def test_add_sums_and_clamps_at_both_ends():
    a = _unit("a", [0, 1, 2], jaw_open=[-0.2, 0.7, 0.1], head_pitch=[-40, 0, 80])
    b = _unit("b", [0, 1, 2], jaw_open=[-0.2, 0.7, 0.1], zygomatic_major_l=[0.2, 0.2, 0.2], head_pitch=[-40, 0, 20])
    s = add(a, b)
    k = s.sample(a.times)  # clamped per frame, so compare at the original keys
    assert k[:, J].tolist() == pytest.approx([-0.3, 1.0, 0.2])
    assert k[:, P].tolist() == pytest.approx([-45.0, 0.0, 90.0])
    assert k[:, Z].tolist() == pytest.approx([0.2, 0.2, 0.2])
    assert s.provenance == {"add": ["a", "b"]} and s.name == "a+b"


def test_add_with_different_times_is_an_error_saying_how_unless_resampled():
    a = _unit("a", [0, 1, 2], jaw_open=[0, 0.5, 0.5])
    b = _unit("b", [0, 1.5, 2], zygomatic_major_l=[0, 0.2, 0])
    c = _unit("c", [0, 2], zygomatic_major_l=[0, 0.2])
    with pytest.raises(MienError, match=r"key 1 is at 1 s in 'a' but at 1.5 s in 'b'.*resample"):
        add(a, b)
    with pytest.raises(MienError, match=r"'a' has 3 keys \(0..2 s\) and 'c' has 2"):
        add(a, c)
    assert same_times(a, a) is None
    r = add(a, b, resample=True, fps=10)
    assert r.provenance["add"] == ["a", "b"] and r.provenance["resample"] == {"fps": 10.0}
    for t in (0.0, 1.0, 1.5, 2.0):  # both units' keys are kept
        assert np.isclose(r.times, t).any()
    ts = np.linspace(0, 2, 41)
    assert np.allclose(r.sample(ts), np.clip(a.sample(ts) + b.sample(ts), fc.LO, fc.HI), atol=1e-12)
    # interpolation modes must match too
    a2 = Unit(a.times, a.values, ["muscle", "linear"], name="a2")
    with pytest.raises(MienError, match="segment 0 is muscle"):
        add(a2, a)


def test_seq_joins_equal_states_and_inserts_muscle_transitions():
    up = pose_unit(fc.from_mapping({"jaw_open": 0.5}), "up")
    down = _unit("down", [0, 1], jaw_open=[0.5, 0.0])
    j = seq(up, down)  # up ends where down starts: shared key, no transition
    assert j.times.tolist() == [0.0, 0.5, 1.0, 2.0] and j.interpolation == ("muscle", "linear", "linear")
    s = seq(up, up, transition=0.25)  # 0.5 -> rest needs a transition
    assert s.times.tolist() == [0.0, 0.5, 1.0, 1.25, 1.75, 2.25]
    assert s.interpolation[2] == "muscle"
    assert s.sample(1.25)[J] == 0.0 and s.sample(2.25)[J] == 0.5
    mid = s.sample(np.linspace(1.0, 1.25, 11))[:, J]
    assert (np.diff(mid) <= 0).all()  # a monotonic relaxation
    with pytest.raises(MienError, match="transition"):
        seq(up, up, transition=0)
    c = concat([up, up, up])
    assert c.provenance == {"seq": ["up", "up", "up"], "transition": 0.3}
    assert c.duration == pytest.approx(3 * 1.0 + 2 * 0.3)


def test_timeline_sums_active_clips_and_clamps():
    a = pose_unit(fc.from_mapping({"jaw_open": 0.6, "zygomatic_major_l": 0.2}), "a")
    b = pose_unit(fc.from_mapping({"jaw_open": 0.7}), "b")
    tl = Timeline([Clip(a, start=1.0), Clip(b, start=1.2, intensity=0.5, track=1)])
    assert np.array_equal(tl.evaluate(0.0), fc.zeros())  # nothing active: rest
    assert tl.evaluate(1.1)[J] == pytest.approx(a.sample(0.1)[J])
    t = 1.9
    assert tl.evaluate(t)[J] == pytest.approx(min(1.0, a.sample(0.9)[J] + 0.5 * b.sample(0.7)[J]))
    assert tl.evaluate(t, tracks=[1])[J] == pytest.approx(0.5 * b.sample(0.7)[J])
    big = Timeline([Clip(a, 0), Clip(a, 0), Clip(a, 0)])
    assert big.evaluate(1.0)[J] == 1.0 and big.evaluate(1.0)[Z] == 0.3  # clamped sums
    assert big.evaluate(1.0001)[J] == 0.0  # after its end a clip stops contributing
    assert tl.start == 1.0 and tl.end == pytest.approx(2.2) and tl.tracks == [0, 1]
    ts = np.linspace(0, 3, 31)
    out = tl.sample(ts)
    assert out.shape == (31, 39)
    assert np.allclose(out, np.stack([tl.evaluate(x) for x in ts]))
    baked = tl.to_unit(fps=20)
    assert baked.times[0] == 1.0 and baked.times[-1] == pytest.approx(2.2)
    assert np.allclose(baked.values, tl.sample(baked.times))


def test_clip_hold_and_release():
    a = pose_unit(fc.from_mapping({"jaw_open": 0.6}), "a")
    c = Clip(a, start=0.0, hold=1.0, release=0.5)
    assert c.end == pytest.approx(2.5)
    tl = Timeline([c])
    assert tl.evaluate(1.5)[J] == pytest.approx(0.6)
    rel = tl.sample(np.linspace(2.0, 2.5, 21))[:, J]
    assert rel[0] == pytest.approx(0.6) and rel[-1] == pytest.approx(0.0, abs=1e-12)
    assert (np.diff(rel) <= 1e-15).all()
    assert tl.evaluate(2.6)[J] == 0.0
    with pytest.raises(MienError, match="intensity"):
        Clip(a, intensity=-1)


def test_mul_and_add_clamp_every_frame_not_only_the_keys():
    """SPEC section 4: every control of every frame is scaled / summed, then clamped. A ramp 0 -> 0.3
    doubled reaches the 0.3 cap at mid-ramp, not only at the end key."""
    import facecore as fc
    from facecore.compose import add, mul
    from facecore.units import Unit

    z = fc.INDEX["zygomatic_major_l"]
    vals = np.zeros((2, 39))
    vals[1, z] = 0.3
    ramp = Unit(np.array([0.0, 1.0]), vals, "linear", None, name="ramp")
    doubled = mul(2.0, ramp)
    frames = np.linspace(0, 1, 31)
    want = np.clip(2.0 * ramp.sample(frames), fc.LO, fc.HI)
    np.testing.assert_allclose(doubled.sample(frames), want, atol=1e-12)
    assert doubled.sample(0.5)[z] == pytest.approx(0.3)
    np.testing.assert_allclose(add(ramp, ramp).sample(frames), want, atol=1e-12)
    # in range: keys, interpolation and times are kept as they are
    half = mul(0.5, ramp)
    np.testing.assert_array_equal(half.times, ramp.times)
    np.testing.assert_allclose(half.sample(frames), 0.5 * ramp.sample(frames), atol=1e-15)
