"""The mien/unit@1 format: exact round trip, one-line errors, clamping warnings, atomic saves, fuzzing."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import facecore as fc
from facecore.errors import FileFormatError
from facecore.motion import MuscleProfile
from facecore.units import Unit, UnitWarning, load_unit, pose_unit, read_unit, save_unit, unit_from_doc, unit_to_doc

GOOD = """\
schema: mien/unit@1
name: smile
description: a test
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
channels:
  zygomatic_major_l: [0.0, 0.25, 0.25]
  jaw_open: [0, -0.1, 0.2]
"""


def _write(tmp_path, text, name="u.yaml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_load_good_file(tmp_path):
    u = load_unit(_write(tmp_path, GOOD))
    assert isinstance(u, Unit) and u.name == "smile" and u.description == "a test"
    assert u.times.tolist() == [0.0, 0.5, 1.0]
    assert u.values.shape == (3, 39)
    assert u.values[:, fc.INDEX["jaw_open"]].tolist() == [0.0, -0.1, 0.2]
    assert (u.values[:, fc.INDEX["head_yaw"]] == 0).all()  # left-out controls are 0
    assert u.interpolation == ("muscle", "linear")
    assert u.end_state[fc.INDEX["zygomatic_major_l"]] == 0.25
    assert u.sample(5.0)[fc.INDEX["jaw_open"]] == 0.2
    assert fc.load_unit is load_unit  # the lazy export


def test_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    vals = rng.uniform(fc.LO, fc.HI, size=(5, 39))
    vals[:, 3] = 0.0  # a channel that is all zeros is left out and reads back as zeros
    u = Unit(np.cumsum(rng.uniform(0.01, 1, 5)), vals, ["muscle", "linear", "muscle", "muscle"],
             MuscleProfile(0.33, 0.17, 0.41), name="rand", description="ünïcode ok",
             provenance={"add": ["a", "b"], "resample": {"fps": 30.0}})
    p = tmp_path / "r.yaml"
    save_unit(u, p)
    v = load_unit(p)
    assert np.array_equal(v.times, u.times) and np.array_equal(v.values, u.values)
    assert v.interpolation == u.interpolation and v.profile == u.profile
    assert (v.name, v.description, v.provenance) == (u.name, u.description, u.provenance)
    text = p.read_text(encoding="utf-8")
    save_unit(v, p)
    assert p.read_text(encoding="utf-8") == text  # stable: saving again gives the same bytes
    keys = list(yaml.safe_load(text))
    assert keys == ["schema", "name", "description", "provenance", "times", "interpolation", "muscle", "channels"]
    assert "frontalis_outer_r" not in text  # column 3 is all zero
    assert "times: [" in text  # number lists on one line: human readable


@pytest.mark.parametrize(
    "edit, field, reason",
    [
        (lambda d: d["channels"].update(smile_l=[0, 0, 0]), "channels.smile_l", "unknown control"),
        (lambda d: d["channels"].update(jaw_open=[0, 1]), "channels.jaw_open", "has 2 values, expected 3"),
        (lambda d: d.update(times=[0.0, 0.5, 0.5]), "times[2]", "does not increase"),
        (lambda d: d.update(times=[0.0, 1.0, 0.5]), "times[2]", "does not increase"),
        (lambda d: d["channels"].update(jaw_open=[0, "wide", 0]), "channels.jaw_open[1]", "not a number"),
        (lambda d: d["channels"].update(jaw_open=[0, True, 0]), "channels.jaw_open[1]", "not a number"),
        (lambda d: d["channels"].update(jaw_open=[0, float("nan"), 0]), "channels.jaw_open[1]", "not a finite"),
        (lambda d: d.update(schema="mien/unit@2"), "schema", "version 2 is not supported"),
        (lambda d: d.update(schema="mien/face@1"), "schema", "mien/face file"),
        (lambda d: d.update(schema="unit"), "schema", "not a Mien schema"),
        (lambda d: d.pop("schema"), "schema", "missing"),
        (lambda d: d.update(interpolation="cubic"), "interpolation", "not one of linear, muscle"),
        (lambda d: d.update(interpolation=["muscle"]), "interpolation", "expected 2"),
        (lambda d: d.update(times=[]), "times", "empty"),
        (lambda d: d.update(name=""), "name", "non-empty"),
        (lambda d: d.update(chanels={}), "chanels", "did you mean 'channels'"),
        (lambda d: d.update(muscle={"epsilon": 1.5}), "muscle", "epsilon must be in [0.01, 0.99]"),
        (lambda d: d.update(provenance=["x"]), "provenance", "mapping"),
        (lambda d: d.pop("channels"), "channels", "missing"),
    ],
)
def test_every_problem_is_one_line_naming_file_field_reason(tmp_path, edit, field, reason):
    doc = yaml.safe_load(GOOD)
    edit(doc)
    p = _write(tmp_path, yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(FileFormatError) as e:
        load_unit(p)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(str(p)) and e.value.field == field and reason in msg, msg


def test_bad_yaml_missing_file_and_non_mapping(tmp_path):
    for text, reason in [("times: [0, 1\n", "not valid YAML"), ("", "empty"), ("- 1\n- 2\n", "got a list"),
                         ("!!python/object:os.system {}\n", "not valid YAML")]:
        with pytest.raises(FileFormatError, match=reason):
            load_unit(_write(tmp_path, text))
    with pytest.raises(FileFormatError, match="no such file"):
        load_unit(tmp_path / "nope.yaml")
    with pytest.raises(FileFormatError, match="folder"):
        load_unit(tmp_path)


def test_out_of_range_is_clamped_with_one_warning_per_control(tmp_path):
    text = GOOD.replace("[0.0, 0.25, 0.25]", "[0.0, 0.5, -1]").replace("[0, -0.1, 0.2]", "[0, -0.5, 2]")
    p = _write(tmp_path, text)
    u, warns = read_unit(p)
    assert u.values[:, fc.INDEX["zygomatic_major_l"]].tolist() == [0.0, 0.3, 0.0]
    assert u.values[:, fc.INDEX["jaw_open"]].tolist() == [0.0, -0.3, 1.0]
    assert len(warns) == 2 and all("\n" not in w and str(p) in w for w in warns)
    assert "channels.zygomatic_major_l" in warns[0] and "clamped" in warns[0]
    with pytest.warns(UnitWarning) as rec:
        load_unit(p)
    assert [str(w.message) for w in rec] == warns
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_unit(_write(tmp_path, GOOD, "ok.yaml"))  # an in-range file warns nothing


def test_atomic_save_keeps_the_old_file_on_a_crash(tmp_path, monkeypatch):
    p = tmp_path / "keep.yaml"
    save_unit(pose_unit(fc.from_mapping({"jaw_open": 0.3}), "old"), p)
    before = p.read_bytes()

    def boom(*a, **k):
        raise OSError("disk pulled out mid-save")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="mid-save"):
        save_unit(pose_unit(fc.from_mapping({"jaw_open": 0.9}), "new"), p)
    assert p.read_bytes() == before  # the old file survives intact
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.yaml"]  # and no temp file is left

    # a crash during the write itself (before the rename) too
    monkeypatch.undo()
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (_ for _ in ()).throw(OSError("power cut")))
    with pytest.raises(OSError, match="power cut"):
        save_unit(pose_unit(fc.from_mapping({"jaw_open": 0.9}), "new"), p)
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert p.read_bytes() == before and load_unit(p).name == "old"


def test_pose_unit_ramps_from_rest_with_the_muscle_profile():
    r = fc.from_mapping({"zygomatic_major_l": 0.25})
    u = pose_unit(r, "p")
    assert u.times.tolist() == [0.0, 0.5, 1.0] and u.interpolation == ("muscle", "linear")
    assert np.array_equal(u.values[0], fc.zeros()) and np.array_equal(u.end_state, r)
    assert pose_unit(r, "q", hold=0).n_keys == 2


def test_unit_to_doc_of_a_bare_motion():
    m = fc.Motion([0.0], fc.zeros())
    d = unit_to_doc(m)
    assert d["name"] == "motion" and d["channels"] == {} and d["interpolation"] == "linear"
    assert unit_from_doc(d).n_keys == 1


# --- property-based: nothing but the loader's own error escapes -------------------------------------------

_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
                     st.text(max_size=8), st.sampled_from(["mien/unit@1", "linear", "muscle", "jaw_open"]))
_keys = st.one_of(st.sampled_from(["schema", "name", "description", "times", "interpolation", "channels",
                                   "provenance", "muscle", "epsilon", "sigma1", "jaw_open", "eyelid_l"]),
                  st.text(max_size=6))
_docs = st.recursive(_scalars, lambda kids: st.one_of(st.lists(kids, max_size=5),
                                                      st.dictionaries(_keys, kids, max_size=6)), max_leaves=25)


@st.composite
def _unitish(draw):
    """Mostly-valid documents with random damage, so the fuzzer reaches the deep checks."""
    n = draw(st.integers(0, 4))
    doc = {"schema": draw(st.sampled_from(["mien/unit@1", "mien/unit@1", "mien/unit@9", "mien/x@1"])),
           "name": draw(st.one_of(st.just("u"), _scalars)),
           "times": draw(st.one_of(st.lists(st.floats(-2, 5), min_size=n, max_size=n), _docs)),
           "interpolation": draw(st.one_of(st.sampled_from(["linear", "muscle"]), _docs)),
           "channels": draw(st.one_of(st.dictionaries(st.sampled_from(["jaw_open", "eyelid_l", "nope"]),
                                                      st.lists(st.one_of(st.floats(), _scalars), max_size=5),
                                                      max_size=3), _docs))}
    if draw(st.booleans()):
        doc["muscle"] = draw(st.one_of(st.dictionaries(st.sampled_from(["epsilon", "sigma1", "sigma2", "x"]),
                                                       _scalars, max_size=3), _docs))
    if draw(st.booleans()):
        doc[draw(_keys)] = draw(_docs)
    return doc


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(_docs, _unitish()))
def test_fuzz_documents_only_raise_file_format_error(doc):
    try:
        u = unit_from_doc(doc, "fuzz.yaml", warn=lambda m: None)
    except FileFormatError as e:
        assert "\n" not in str(e) and str(e).startswith("fuzz.yaml")
        return
    assert u.values.shape == (len(u.times), 39)
    assert (u.values >= fc.LO).all() and (u.values <= fc.HI).all()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300), st.text(max_size=300).map(lambda s: s.encode("utf-8", "replace")),
                 st.sampled_from([GOOD.encode()[:k] for k in range(0, len(GOOD), 7)])))
def test_fuzz_bytes_only_raise_file_format_error(tmp_path, data):
    p = tmp_path / "f.yaml"
    p.write_bytes(data)
    try:
        load_unit(p, warn=lambda m: None)
    except FileFormatError as e:
        assert "\n" not in str(e)
