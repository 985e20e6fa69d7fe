"""Segmentation where the motion comes to rest (section 3.1)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.resources import presets_dir
from facecore.compose import concat, seq
from facecore.errors import MienError
from facecore.motion import Motion
from facecore.segment import find_rests, rest_steps, segment


def _preset(name):
    return fc.load_unit(presets_dir() / f"{name}.yaml")


@pytest.mark.parametrize("names", [("happy", "sad", "vowel_o"), ("happiness", "disgust", "fear"),
                                   ("sadness", "happy_o", "bittersweet")])
def test_three_presets_concatenated_segment_back_into_three(names):
    units = [_preset(n) for n in names]
    motion = concat(units)
    parts = segment(motion)
    assert len(parts) == 3, [p.name for p in parts]
    for part, u in zip(parts, units, strict=True):
        # each unit comes back with its end state (within the threshold's reach) ...
        assert np.abs((part.end_state - u.end_state) / fc.SPAN).max() < 0.02, (part.name, u.name)
        assert part.times[0] == 0.0
    # ... and the parts tile the motion: their durations add up to it
    assert sum(p.duration for p in parts) == pytest.approx(motion.duration)
    assert parts[1].provenance["segment"]["source"] == motion.name


def test_rejoining_the_parts_gives_back_the_motion():
    motion = concat([_preset("happy"), _preset("sad"), _preset("vowel_o")])
    parts = segment(motion)
    again = parts[0]
    for p in parts[1:]:
        again = seq(again, p)  # they join at shared states
    ts = np.linspace(0, motion.duration, 200)
    assert np.abs(again.sample(ts) - motion.sample(ts)).max() < 0.02


def test_threshold_and_min_rest_parameters():
    v = fc.zeros(61)
    t = np.arange(61) / 30
    lid = fc.INDEX["eyelid_l"]
    v[:, lid] = np.minimum(1.0, 3.0 * np.abs(t - 1.0))  # lid open at t = 1 s, shut before and after
    v[28:33, lid] = 0.0  # held open for 4 steps (0.13 s)
    m = Motion(t, v)
    d = rest_steps(v)
    assert d[0] == 0 and d[25] == pytest.approx(0.1) and d[30] == 0.0
    assert len(segment(m, min_rest=0.1)) == 2
    assert len(segment(m, min_rest=0.2)) == 1  # the rest is too short
    assert len(segment(m, threshold=1.0, min_rest=0.1)) == 1  # everything is still: one unit
    rests = find_rests(t, v, threshold=0.01, min_rest=0.1)
    assert (29, 32) in rests and rests[0][0] == 0 and rests[-1][1] == 60  # held shut at both ends too
    with pytest.raises(MienError):
        segment(m, threshold=0)


def test_still_motion_is_one_unit_and_a_sampled_motion_keeps_its_step():
    m = Motion([0, 1, 2], fc.zeros(3))
    assert len(segment(m)) == 1
    moving = concat([_preset("happy"), _preset("sad")]).resample(25)
    parts = segment(moving)
    assert len(parts) == 2
    seg = parts[1].provenance["segment"]
    assert (seg["start"] * 25) == pytest.approx(round(seg["start"] * 25))  # cut on the 25 fps grid
