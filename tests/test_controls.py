import numpy as np
import pytest

import facecore as fc
from facecore.controls import LATERAL


def test_39_controls_in_spec_order():
    assert fc.N_CONTROLS == 39
    assert fc.NAMES[:7] == ("frontalis_inner_l", "frontalis_inner_r", "frontalis_outer_l", "frontalis_outer_r",
                            "corrugator_l", "corrugator_r", "procerus")
    assert fc.NAMES[22] == "mentalis_r"
    assert fc.NAMES[23:] == (
        "eyelid_l", "eyelid_r", "eye_pitch_l", "eye_pitch_r", "eye_yaw_l", "eye_yaw_r", "orbicularis_oculi_l",
        "orbicularis_oculi_r", "orbicularis_oris", "jaw_open", "jaw_thrust", "jaw_slide", "tongue_raise",
        "head_pitch", "head_yaw", "head_roll")
    groups = [s.group for s in fc.CONTROLS]
    assert groups == ["FM"] * 23 + ["FE"] * 8 + ["FL"] + ["FJ"] * 3 + ["FT"] + ["FH"] * 3
    for s in fc.CONTROLS:
        assert s.lo < s.hi and s.unit and s.description and s.name


@pytest.mark.parametrize(("name", "lo", "hi"), [
    ("zygomatic_major_l", 0.0, 0.3), ("eyelid_r", 0.0, 1.0), ("eye_pitch_l", -45, 45), ("jaw_open", -0.3, 1.0),
    ("jaw_thrust", -0.1, 0.1), ("jaw_slide", -0.3, 0.3), ("tongue_raise", 0, 1), ("head_pitch", -45, 90),
    ("head_yaw", -90, 90), ("head_roll", -45, 45), ("orbicularis_oris", 0, 1)])
def test_paper_ranges(name, lo, hi):
    s = fc.CONTROLS[fc.INDEX[name]]
    assert (s.lo, s.hi) == (lo, hi)


def test_from_mapping_round_trip_and_unknown_name():
    r = fc.from_mapping({"jaw_open": 0.5, "zygomatic_major_l": 0.2})
    assert r.shape == (39,) and r[fc.INDEX["jaw_open"]] == 0.5
    assert fc.to_mapping(r, nonzero=True) == {"zygomatic_major_l": 0.2, "jaw_open": 0.5}
    with pytest.raises(fc.ControlError, match="zygomatic_majr_l.*did you mean 'zygomatic_major_l'"):
        fc.from_mapping({"zygomatic_majr_l": 0.1})
    with pytest.raises(fc.ControlError, match="not a number"):
        fc.from_mapping({"jaw_open": "wide"})


def test_clamp_and_nonfinite():
    r = fc.from_mapping({"jaw_open": 3.0, "head_yaw": -500}, clamp_range=True)
    assert r[fc.INDEX["jaw_open"]] == 1.0 and r[fc.INDEX["head_yaw"]] == -90
    bad = fc.zeros()
    bad[fc.INDEX["eyelid_l"]] = np.nan
    with pytest.raises(fc.ControlError, match="eyelid_l.*finite"):
        fc.clamp(bad)
    bad[fc.INDEX["eyelid_l"]] = np.inf
    with pytest.raises(fc.ControlError):
        fc.clamp(bad)
    with pytest.raises(fc.ControlError, match=r"shape"):
        fc.clamp(np.zeros(38))
    many = np.full((4, 39), 1000.0)
    assert np.array_equal(fc.clamp(many), np.broadcast_to(fc.HI, (4, 39)))


def test_mirror_swaps_sides_and_negates_laterals():
    r = fc.from_mapping({"zygomatic_major_l": 0.3, "eye_yaw_l": 10, "eye_pitch_r": 5, "jaw_slide": 0.1,
                         "head_yaw": 20, "head_roll": -7, "head_pitch": 15, "procerus": 0.2})
    m = fc.to_mapping(fc.mirror(r), nonzero=True)
    assert m == {"procerus": 0.2, "zygomatic_major_r": 0.3, "eye_pitch_l": 5.0, "eye_yaw_r": -10.0,
                 "jaw_slide": -0.1, "head_pitch": 15.0, "head_yaw": -20.0, "head_roll": 7.0}
    rng = np.random.default_rng(0)
    x = rng.uniform(fc.LO, fc.HI, size=(10, 39))
    assert np.array_equal(fc.mirror(fc.mirror(x)), x)
    assert set(LATERAL) == {"eye_yaw_l", "eye_yaw_r", "jaw_slide", "head_yaw", "head_roll"}
