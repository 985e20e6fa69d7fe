"""The presets: the paper's seven (SPEC.md section 6), the emotions, blink, visemes; composites re-derived."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.resources import presets_dir
from facecore.compose import add
from facecore.units import read_unit

PAPER = ["happy", "sad", "vowel_o", "yawn", "happy_o", "sad_o", "bittersweet"]
EMOTIONS = ["happiness", "sadness", "surprise", "fear", "anger", "disgust"]
VISEMES = ["rest", "a", "e", "i", "o", "u", "mbp", "fv", "l", "w"]
ALL = PAPER + EMOTIONS + ["blink"] + [f"viseme_{v}" for v in VISEMES]


def _load(name):
    return fc.load_unit(presets_dir() / f"{name}.yaml")


@pytest.mark.parametrize("name", ALL)
def test_preset_loads_cleanly_in_range(name):
    u, warns = read_unit(presets_dir() / f"{name}.yaml")
    assert warns == [] and u.name == name and u.description
    assert (u.values >= fc.LO).all() and (u.values <= fc.HI).all()
    assert np.array_equal(u.values[0], fc.zeros())  # every preset starts from rest
    muscles = u.values[:, : len(fc.MUSCLE_NAMES)]
    assert muscles.max() <= 0.3


def test_no_unexpected_preset_files():
    assert sorted(p.stem for p in presets_dir().glob("*.yaml")) == sorted(ALL)


@pytest.mark.parametrize("name, parts", [("happy_o", ("happy", "vowel_o")), ("sad_o", ("sad", "vowel_o")),
                                         ("bittersweet", ("happy", "sad"))])
def test_composites_are_add_of_their_parts(name, parts):
    u = _load(name)
    assert u.provenance == {"add": list(parts)}
    again = add(_load(parts[0]), _load(parts[1]))
    assert np.array_equal(u.times, again.times) and np.array_equal(u.values, again.values)
    assert u.interpolation == again.interpolation


def test_paper_controls():
    idx = fc.INDEX
    happy, sad, o = (_load(n).end_state for n in ("happy", "sad", "vowel_o"))
    moving = lambda r: {fc.NAMES[j] for j in np.flatnonzero(r)}  # noqa: E731
    assert moving(happy) == {"zygomatic_major_l", "zygomatic_major_r", "frontalis_inner_l", "frontalis_inner_r",
                             "frontalis_outer_l", "frontalis_outer_r"}
    # The paper's four (corrugator, lids, nasalis, depressor anguli) and the inner brow raise of FACS 1+4+15,
    # added because the four alone read as anger to a blind panel (issue 13 item 4, docs/units.md).
    assert moving(sad) == {"corrugator_l", "corrugator_r", "eyelid_l", "eyelid_r", "nasalis_l", "nasalis_r",
                           "depressor_anguli_l", "depressor_anguli_r", "frontalis_inner_l", "frontalis_inner_r"}
    assert 0 < sad[idx["eyelid_l"]] < 1  # "partly closed"
    assert moving(o) == {"jaw_open", "orbicularis_oris"}
    y = _load("yawn")
    keys = [0.75, 1.25, 1.5, 2.25, 2.5]
    for t, jaw, lid in zip(keys, [0.4, 0.8, 0.95, 1.0, 0.0], [0, 1, 1, 1, 0], strict=True):
        k = int(np.flatnonzero(np.isclose(y.times, t))[0])
        assert y.values[k, idx["jaw_open"]] == jaw
        assert y.values[k, idx["eyelid_l"]] == lid and y.values[k, idx["eyelid_r"]] == lid
    assert y.times.tolist() == [0.0, *keys]


def test_blink_and_visemes_are_short():
    b = _load("blink")
    assert b.duration <= 0.4 and b.sample(0.1)[fc.INDEX["eyelid_l"]] == 1.0 and b.end_state.max() == 0
    for v in VISEMES:
        assert _load(f"viseme_{v}").duration <= 0.3


def test_committed_presets_match_their_definitions():
    script = Path(__file__).resolve().parent.parent / "scripts" / "make_presets.py"
    r = subprocess.run([sys.executable, str(script), "--check", "--out", str(presets_dir())], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
