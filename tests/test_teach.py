"""Teach and playback (facecore.teach, mien teach): teach files, key solving, eq. 5 sampling, the CLI.
Runs on the synthetic face; the built-in head's yawn is in test_solve_head.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from facecore.face import Face
from facecore.teach import (
    FDP_IDS,
    TeachKey,
    TeachSpec,
    load_teach,
    save_teach,
    spec_from_states,
    teach,
    teach_file,
)
from facecore.units import load_unit

YAWN_T = [0.75, 1.25, 1.5, 2.25, 2.5]
YAWN_JAW = [0.4, 0.8, 0.95, 1.0, 0.0]
YAWN_LID = [0.0, 1.0, 1.0, 1.0, 0.0]


def yawn_states() -> np.ndarray:
    return np.array([fc.from_mapping({"jaw_open": j, "eyelid_l": e, "eyelid_r": e})
                     for j, e in zip(YAWN_JAW, YAWN_LID, strict=True)])


@pytest.fixture(scope="module")
def face_file(synth: Face, tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("faces") / "synth.yaml"
    fc.save_face(synth, p)
    return p


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------------ teaching


@pytest.mark.parametrize("solver", ["lsq", "paper"])
def test_yawn_taught_from_points_on_the_synthetic_face(synth: Face, solver: str) -> None:
    spec = spec_from_states(synth, YAWN_T, yawn_states(), name="yawn")
    res = teach(synth, spec, solver, fps=30)
    ks = res.key_states
    np.testing.assert_allclose(ks[:, fc.INDEX["jaw_open"]], YAWN_JAW, atol=0.02)
    np.testing.assert_allclose(ks[:, fc.INDEX["eyelid_l"]], YAWN_LID, atol=0.02)
    np.testing.assert_allclose(ks[:, fc.INDEX["eyelid_r"]], YAWN_LID, atol=0.02)
    assert [k.t for k in res.report] == YAWN_T
    assert res.worst < 0.01 * synth.rig.jaw.mouth_width
    # Step 4: equal steps of 1/30 s from the first key to the last, the key times themselves kept.
    u = res.unit
    assert u.name == "yawn" and u.start == 0.75 and u.end == 2.5
    np.testing.assert_allclose(np.diff(u.times)[:-1], 1 / 30, atol=1e-9)
    # Eq. 5: every sample lies on the piecewise linear curves through the keys (the keyed unit); keys that
    # fall on the 1/30 s grid (all but 1.5 s, which is 22.5 frames after 0.75 s) are samples themselves.
    np.testing.assert_allclose(u.values, res.keyed.sample(u.times), atol=1e-12)
    mid = 0.5 * (YAWN_T[0] + YAWN_T[1])
    np.testing.assert_allclose(res.keyed.sample(mid), 0.5 * (ks[0] + ks[1]), atol=1e-12)
    for t, r in zip(res.key_times, ks, strict=True):
        if t != 1.5:
            np.testing.assert_allclose(u.values[np.argmin(np.abs(u.times - t))], r, atol=1e-9)


def test_teach_displacement_mode_and_one_key(synth: Face) -> None:
    r = fc.from_mapping({"zygomatic_major_l": 0.2, "zygomatic_major_r": 0.2})
    spec = spec_from_states(synth, [0.0], r[None], mode="displacement")
    assert spec.keys[0].points["3.5"] == pytest.approx(np.zeros(3))
    res = teach(synth, spec)
    assert res.unit.n_keys == 1
    assert res.worst < 1e-5


def test_unreachable_targets_are_reported_not_raised(synth: Face) -> None:
    far = synth.rest[synth.landmarks["2.1"]] + np.array([0.0, -0.3, 0.0])  # 30 cm below the chin
    spec = TeachSpec([TeachKey(0.0, {"2.1": synth.rest[synth.landmarks["2.1"]]}), TeachKey(1.0, {"2.1": far})])
    for solver in ("lsq", "paper"):
        res = teach(synth, spec, solver)
        assert res.report[0].worst < 1e-9
        assert res.report[1].worst > 0.2 and res.report[1].worst_id == "2.1"
        assert 0.2 < res.report[1].worst < 0.3  # closer than the rest pose is, but far off
        assert np.all(res.key_states >= fc.LO) and np.all(res.key_states <= fc.HI)
        assert "worst residual" in res.report[1].line()


def test_teach_rejects_a_point_the_face_lacks_and_bad_arguments(synth: Face) -> None:
    spec = TeachSpec([TeachKey(0.0, {"6.1": np.zeros(3)})], source="x.yaml")
    with pytest.raises(fc.FileFormatError, match=r"x.yaml: keyframes\[0\].points.6.1: .*no feature point 6.1"):
        teach(synth, spec)
    ok = TeachSpec([TeachKey(0.0, {"2.1": np.zeros(3)})])
    with pytest.raises(fc.MienError, match="unknown solver"):
        teach(synth, ok, "magic")
    with pytest.raises(fc.MienError, match="fps"):
        teach(synth, ok, fps=0)


# --------------------------------------------------------------------------------------------- files


def test_teach_file_round_trip_and_face_relative_to_the_file(synth: Face, face_file: Path,
                                                            tmp_path: Path) -> None:
    spec = spec_from_states(synth, YAWN_T, yawn_states(), name="yawn",
                            description="jaw and lids")
    spec.face = face_file
    path = tmp_path / "sub" / "yawn.teach.yaml"
    save_teach(spec, path)
    text = path.read_text()
    assert "schema: mien/teach@1" in text and "face: ../" in text
    back = load_teach(path)
    assert back.name == "yawn" and back.description == "jaw and lids" and back.mode == "position"
    assert back.face is not None and back.face.resolve() == face_file.resolve()
    assert [k.t for k in back.keys] == YAWN_T
    for a, b in zip(spec.keys, back.keys, strict=True):
        assert a.points.keys() == b.points.keys()
        for k in a.points:
            np.testing.assert_array_equal(a.points[k], b.points[k])  # exact float round trip
    res = teach_file(path, fps=10)
    np.testing.assert_allclose(res.key_states[:, fc.INDEX["jaw_open"]], YAWN_JAW, atol=0.02)


BAD = [
    ("schema: mien/unit@1\nkeyframes: []\n", "schema"),
    ("schema: mien/teach@1\n", "keyframes: missing"),
    ("schema: mien/teach@1\nkeyframes: []\n", "keyframes: missing or not a non-empty list"),
    ("schema: mien/teach@1\nmode: relative\nkeyframes: [{t: 0, points: {'2.1': [0, 0, 0]}}]\n", "mode: 'relative'"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, points: {'12.1': [0, 0, 0]}}]\n",
     r"keyframes\[0\].points.12.1: not an MPEG-4 feature point"),
    ("schema: mien/teach@1\nkeyframes: [{t: 1, points: {'2.1': [0, 0, 0]}}, {t: 1, points: {'2.1': [0, 0, 0]}}]\n",
     r"keyframes\[1\].t: times must increase"),
    ("schema: mien/teach@1\nkeyframes: [{t: 1, points: {'2.1': [0, 0, 0]}}, {t: 0.5, points: {'2.1': [0, 0, 0]}}]\n",
     r"keyframes\[1\].t: times must increase"),
    ("schema: mien/teach@1\nkeyframes: [{t: zero, points: {'2.1': [0, 0, 0]}}]\n", r"keyframes\[0\].t: 'zero'"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, points: {'2.1': [0, 0]}}]\n",
     r"keyframes\[0\].points.2.1: expected a list of three numbers"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, points: {'2.1': [0, .nan, 0]}}]\n", "not all finite"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, points: {}}]\n", r"keyframes\[0\].points: missing"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, pts: {'2.1': [0, 0, 0]}}]\n", r"keyframes\[0\].pts: unknown field"),
    ("schema: mien/teach@1\nkeyframe: []\n", "keyframe: unknown field"),
    ("schema: mien/teach@1\nface: 3\nkeyframes: [{t: 0, points: {'2.1': [0, 0, 0]}}]\n", "face: expected"),
    ("schema: mien/teach@1\nkeyframes: [[0, 1]]\n", r"keyframes\[0\]: expected a mapping"),
    ("schema: mien/teach@1\nkeyframes: [{t: 0, points: {'2.1': [0, 0, 0]\n", "not valid YAML"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_teach_files_are_one_line_errors(tmp_path: Path, text: str, message: str) -> None:
    p = write(tmp_path / "bad.teach.yaml", text)
    with pytest.raises(fc.FileFormatError, match=message) as e:
        load_teach(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


def test_fdp_table() -> None:
    assert {"2.1", "2.14", "3.12", "7.1", "8.10", "9.15", "11.6"} <= FDP_IDS
    assert not {"2.15", "7.2", "12.1", "8.0"} & FDP_IDS


# ----------------------------------------------------------------------------------------------- CLI


def test_cli_teach_writes_a_unit_and_prints_each_key(synth: Face, face_file: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    spec = spec_from_states(synth, YAWN_T, yawn_states(), name="yawn")
    src = tmp_path / "yawn.teach.yaml"
    save_teach(spec, src)
    out = tmp_path / "yawn.yaml"
    assert main(["teach", str(src), "-o", str(out), "--face", str(face_file), "--fps", "20",
                 "--solver", "paper"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 6 and all("worst residual" in ln for ln in lines)
    assert lines[0].startswith("t =   0.750 s")
    u = load_unit(out)
    assert u.name == "yawn" and u.provenance is not None and u.provenance["teach"]["solver"] == "paper"
    assert u.n_keys == int(round((2.5 - 0.75) * 20)) + 1
    np.testing.assert_allclose(u.sample(1.5)[fc.INDEX["jaw_open"]], 0.95, atol=0.02)


def test_cli_teach_errors_are_one_line(tmp_path: Path, face_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = write(tmp_path / "bad.teach.yaml", "schema: mien/teach@1\nkeyframes: [{t: 0, points: {'99.1': [0, 0, 0]}}]\n")
    assert main(["teach", str(bad), "-o", str(tmp_path / "u.yaml"), "--face", str(face_file)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "99.1" in err and "not an MPEG-4 feature point" in err
    assert not (tmp_path / "u.yaml").exists()
