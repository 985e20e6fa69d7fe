"""FACS action units -> controls, the code parser, and the emotion presets built from it."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.resources import presets_dir
from facecore.errors import MienError
from facecore.facs import ACTION_UNITS, EMOTIONS, INTENSITIES, au_state, facs_state, facs_unit, parse_facs

REQUIRED = [1, 2, 4, 5, 6, 7, 9, 10, 12, 15, 16, 17, 20, 23, 24, 25, 26, 27, 43, 45]


def test_required_action_units_are_mapped_with_known_controls():
    for au in REQUIRED:
        assert au in ACTION_UNITS and ACTION_UNITS[au].controls, au
        for name in ACTION_UNITS[au].controls:
            assert name in fc.INDEX


@pytest.mark.parametrize("au, control", [(1, "frontalis_inner_l"), (2, "frontalis_outer_r"), (4, "corrugator_l"),
                                         (9, "levator_labii_nasi_r"), (10, "levator_labii_l"),
                                         (12, "zygomatic_major_r"), (15, "depressor_anguli_l"),
                                         (16, "depressor_labii_r"), (17, "mentalis_l"), (20, "risorius_r"),
                                         (23, "orbicularis_oris"), (26, "jaw_open"), (43, "eyelid_l"),
                                         (6, "orbicularis_oculi_r")])
def test_action_units_drive_the_anatomical_muscles(au, control):
    assert facs_state(f"{au}E")[fc.INDEX[control]] > 0


def test_parser_intensities_sides_and_errors():
    assert parse_facs("1+2+5B+26") == [(1, 0.6, None), (2, 0.6, None), (5, 0.4, None), (26, 0.6, None)]
    assert parse_facs("AU12E + L4a") == [(12, 1.0, None), (4, 0.2, "L")]
    z = fc.INDEX["zygomatic_major_l"]
    assert facs_state("12E")[z] == pytest.approx(0.3)
    assert facs_state("12A")[z] == pytest.approx(0.3 * INTENSITIES["A"])
    one = facs_state("R12E")
    assert one[fc.INDEX["zygomatic_major_r"]] == pytest.approx(0.3) and one[z] == 0
    for bad, why in [("12+99", "AU99 is not mapped"), ("12F", "not an action unit"), ("", "expected"),
                     ("1++2", "not an action unit")]:
        with pytest.raises(MienError, match=why):
            facs_state(bad)


def test_au5_cancels_lid_narrowing_and_alone_stays_in_range():
    lid = fc.INDEX["eyelid_l"]
    assert facs_state("7")[lid] > 0
    assert facs_state("5E+7")[lid] < facs_state("7")[lid]
    alone = facs_state("5E")
    assert alone[lid] == 0 and (alone >= fc.LO).all() and alone[fc.INDEX["frontalis_outer_l"]] > 0
    assert au_state(5)[lid] < 0  # the unclamped increment is a lid opening


def test_sums_clamp_and_facs_unit_is_a_pose():
    s = facs_state("6E+7E")
    assert s[fc.INDEX["orbicularis_oculi_l"]] == 1.0  # 0.6 + 0.4, clamped at 1
    u = facs_unit("1+2+5B+26", "surprise_test")
    assert u.interpolation == ("muscle", "linear") and u.provenance == {"facs": "1+2+5B+26"}
    assert np.array_equal(u.end_state, facs_state("1+2+5B+26"))


@pytest.mark.parametrize("name", list(EMOTIONS))
def test_emotion_presets_agree_with_their_facs_prototype(name):
    """The preset is the FACS code in its provenance (the prototype's AUs, in order; the intensities are
    retuned for readability in scripts/make_presets.py), and says so in its description."""
    u = fc.load_unit(presets_dir() / f"{name}.yaml")
    code = u.provenance["facs"]
    assert set(u.provenance) == {"facs"}
    assert np.array_equal(u.end_state, facs_state(code))
    assert u.description == EMOTIONS[name][1]
    assert [au for au, _, _ in parse_facs(code)] == [au for au, _, _ in parse_facs(EMOTIONS[name][0])]
    # the AU numbers are SPEC.md section 6's prototype
    spec = {"happiness": "6+12", "sadness": "1+4+15", "surprise": "1+2+5+26", "fear": "1+2+4+5+7+20+26",
            "anger": "4+5+7+23", "disgust": "9+15+16"}[name]
    assert [au for au, _, _ in parse_facs(code)] == [int(x) for x in spec.split("+")]
