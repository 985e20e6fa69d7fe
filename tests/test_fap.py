"""MPEG-4 FAPs: the table, the FAP units, the mapping from our controls and back, and the text format."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import facecore as fc
from app.cli import main
from facecore import fap as F
from facecore.face import PARTS, Face
from facecore.units import load_unit

PRESETS = Path(__file__).resolve().parents[1] / "presets"
# The paper's reference presets (SPEC.md section 6) and the FACS emotions.
PAPER = ("happy", "sad", "vowel_o", "yawn", "happy_o", "sad_o", "bittersweet")
EMOTIONS = ("happiness", "sadness", "surprise", "fear", "anger", "disgust")

_AXES = np.array([0.075, 0.11, 0.09])


def _surface(x: float, y: float) -> np.ndarray:
    s = 1.0 - (x / _AXES[0]) ** 2 - (y / _AXES[1]) ** 2
    return np.array([x, y, _AXES[2] * np.sqrt(max(s, 0.0))])


def fap_face() -> Face:
    """The synthetic face with the feature points the FAP units and the lip/cheek/nose FAPs need."""
    f = fc.synthetic_face()
    assert f.labels is not None
    skin = np.flatnonzero(f.labels == PARTS.index("skin"))

    def near(p: np.ndarray) -> int:
        return int(skin[np.argmin(np.linalg.norm(f.rest[skin] - p, axis=1))])

    left = {"3.3": (0.032, 0.013), "2.4": (0.026, -0.055), "5.3": (0.045, -0.01), "4.3": (0.027, 0.05),
            "9.1": (0.012, -0.01), "2.6": (0.013, -0.05), "2.8": (0.013, -0.06), "8.5": (0.013, -0.048),
            "8.7": (0.013, -0.062), "5.1": (0.055, -0.03)}
    right = {"3.3": "3.4", "2.4": "2.5", "5.3": "5.4", "4.3": "4.4", "9.1": "9.2", "2.6": "2.7", "2.8": "2.9",
             "8.5": "8.6", "8.7": "8.8", "5.1": "5.2"}
    extra = {"9.15": near(_surface(0.0, -0.02)), "2.10": near(_surface(0.0, -0.08)),
             "8.1": near(_surface(0.0, -0.047)), "8.2": near(_surface(0.0, -0.063))}
    for k, (x, y) in left.items():
        extra[k] = near(_surface(x, y))
        extra[right[k]] = near(_surface(-x, y))
    tongue = np.flatnonzero(f.labels == PARTS.index("tongue"))
    extra["6.1"] = int(tongue[np.argmax(f.rest[tongue, 2])])
    return Face(f.rest, f.faces, f.rig, {**f.landmarks, **extra}, f.labels, "synthetic-fap")


@pytest.fixture(scope="module")
def face() -> Face:
    return fap_face()


@pytest.fixture(scope="module")
def mapping(face: Face) -> F.FapMapping:
    return F.FapMapping(face)


# ---------------------------------------------------------------------------------------------- table


def test_table_units_match_the_standard_groups() -> None:
    by_unit: dict[str, set[int]] = {}
    for s in F.FAPS:
        by_unit.setdefault(s.unit, set()).add(s.number)
    rng = lambda a, b: set(range(a, b + 1))  # noqa: E731
    assert by_unit["MNS"] == {3, 4, 5, 14, 16, 17, 18, 44, 46, 51, 52} | rng(8, 13) | rng(55, 60)
    assert by_unit["MW"] == {6, 7, 15, 43, 45, 53, 54}
    assert by_unit["IRISD"] == rng(19, 22) | {29, 30}
    assert by_unit["AU"] == rng(23, 26) | rng(47, 50)
    assert by_unit["ES"] == {27, 28} | rng(37, 40)
    assert by_unit["ENS"] == rng(31, 36) | {41, 42} | rng(61, 68)
    assert {s.number for s in F.FAPS if s.unidirectional} == {3, 14, 41, 42, 47}
    assert F.FAP_BY_NAME["open_jaw"].fdp == "2.1" and F.FAP_BY_NAME["stretch_r_cornerlip_o"].fdp == "8.4"
    # "left" is the subject's left, +x here; "right" -x.
    assert (F.FAP_BY_NAME["stretch_l_cornerlip"].axis, F.FAP_BY_NAME["stretch_l_cornerlip"].sign) == (0, 1)
    assert (F.FAP_BY_NAME["squeeze_l_eyebrow"].axis, F.FAP_BY_NAME["squeeze_l_eyebrow"].sign) == (0, -1)
    assert (F.FAP_BY_NAME["lower_t_midlip"].axis, F.FAP_BY_NAME["lower_t_midlip"].sign) == (1, -1)


def test_fapu_from_the_neutral_feature_points(face: Face) -> None:
    u = F.fapu(face)
    p = {k: face.rest[v] for k, v in face.landmarks.items()}
    assert u.irisd == pytest.approx((p["3.1"][1] - p["3.3"][1]) / 1024)
    assert u.es == pytest.approx((p["3.5"][0] - p["3.6"][0]) / 1024)
    assert u.ens == pytest.approx((p["3.5"][1] - p["9.15"][1]) / 1024)
    assert u.mns == pytest.approx((p["9.15"][1] - p["2.2"][1]) / 1024)
    assert u.mw == pytest.approx((p["8.3"][0] - p["8.4"][0]) / 1024)
    assert u.au == 1e-5
    assert 0.02 < u.mw * 1024 < 0.08 and 0.01 < u.mns * 1024 < 0.05  # a mouth a few cm wide


def test_fapu_names_missing_feature_points(synth: fc.Face) -> None:
    with pytest.raises(fc.MienError, match=r"lacks feature point\(s\) 3.3, 9.15"):
        F.fapu(synth)


# -------------------------------------------------------------------------------------------- mapping


def test_direct_faps(mapping: F.FapMapping, face: Face) -> None:
    r = fc.from_mapping({"eye_yaw_l": 10.0, "eye_pitch_r": 5.0, "head_pitch": 20.0, "head_yaw": -30.0,
                         "head_roll": 7.0, "eyelid_l": 0.5, "eyelid_r": 1.0, "jaw_slide": 0.1,
                         "jaw_thrust": 0.05})
    v = mapping.encode(r)[0]
    au = np.radians(1.0) / 1e-5
    assert v[22] == pytest.approx(10 * au) and v[24] == 0.0  # 23 yaw_l_eyeball: + to the subject's left
    assert v[25] == pytest.approx(-5 * au)  # 26 pitch_r_eyeball: + down, ours + up
    assert (v[47], v[48], v[49]) == pytest.approx((20 * au, -30 * au, 7 * au))
    assert (v[18], v[19]) == pytest.approx((512.0, 1024.0))  # lids: closure 1 = IRISD0 = 1024 units
    jaw = face.rig.jaw
    assert jaw is not None
    assert v[14] == pytest.approx(-0.1 * jaw.mouth_width / mapping.fapu.mw)  # 15 shift_jaw + right
    assert v[13] == pytest.approx(0.05 * jaw.mouth_width / mapping.fapu.mns)  # 14 thrust_jaw forward
    clench = mapping.encode(fc.from_mapping({"jaw_open": -0.2, "jaw_thrust": -0.05}))[0]
    assert clench[2] == 0.0 and clench[13] == 0.0  # unidirectional: clamped at 0


def test_open_jaw_is_the_chin_drop(mapping: F.FapMapping, face: Face) -> None:
    chin = face.landmarks["2.1"]
    for j in (0.2, 0.6, 1.0):
        drop = face.rest[chin, 1] - fc.deform(face, fc.from_mapping({"jaw_open": j}))[chin, 1]
        assert mapping.encode(fc.from_mapping({"jaw_open": j}))[0, 2] == pytest.approx(drop / mapping.fapu.mns)
    tip = mapping._tip
    assert tip is not None
    rise = fc.deform(face, fc.from_mapping({"tongue_raise": 0.7}))[tip, 1] - face.rest[tip, 1]
    assert rise > 0
    assert mapping.encode(fc.from_mapping({"tongue_raise": 0.7}))[0, 43] == pytest.approx(rise / mapping.fapu.mns)


@pytest.mark.parametrize("muscle", ["zygomatic_major_l", "frontalis_inner_r", "depressor_anguli_l",
                                    "orbicularis_oris", "orbicularis_oculi_l", "levator_labii_r"])
def test_measured_faps_are_feature_point_displacements(mapping: F.FapMapping, face: Face, muscle: str) -> None:
    r = fc.from_mapping({muscle: fc.HI[fc.INDEX[muscle]] * 0.8})
    moved = fc.deform(face, r) - face.rest
    v = mapping.encode(r)[0]
    seen = 0.0
    for num in mapping.measured:
        s = F.FAPS[num - 1]
        want = s.sign * moved[face.landmarks[s.fdp], s.axis] / mapping.fapu.metres(s.unit)
        want = max(want, 0.0) if s.unidirectional else want
        assert v[num - 1] == pytest.approx(want, abs=1e-9)
        seen = max(seen, abs(want))
    assert seen > 10  # each of these muscles moves some feature point by more than 10 FAP units


def _roundtrip(face: Face, mapping: F.FapMapping, name: str) -> tuple[F.FapStream, F.FapStream, object]:
    unit = load_unit(PRESETS / f"{name}.yaml")
    stream = F.unit_to_fap(face, unit, mapping=mapping)
    back = F.parse_fap(F.format_fap(stream))
    unit2, report = F.fap_to_unit(face, back, mapping=mapping)
    again = F.unit_to_fap(face, unit2, mapping=mapping)
    return stream, again, (unit, unit2, report)


@pytest.mark.parametrize("name", PAPER + EMOTIONS)
def test_preset_roundtrip_within_stated_tolerance(face: Face, mapping: F.FapMapping, name: str) -> None:
    """Export, write, read, import, export again: the tolerance docs/interop.md states.

    * every FAP value comes back within 1 FAP unit (the integer rounding of one trip);
    * the direct controls within their quantisation: lids 1/1024, angles 1e-5 rad, the jaw one FAP unit
      of chin drop;
    * the mesh within 2e-3 of the head height (integer FAPs and nearly parallel muscles: 1.05e-3 seen),
      apart from muscles no feature point sees (on this face: nasalis), which a FAP stream cannot carry.
    """
    stream, again, (unit, unit2, report) = _roundtrip(face, mapping, name)  # type: ignore[misc]
    assert again.n_frames == stream.n_frames
    assert np.abs(np.round(again.values) - np.round(stream.values)).max() <= 1.0
    assert report.ignored == []
    a = unit.sample(stream.times + unit.start)
    b = unit2.sample(again.times)
    for c, tol in [("eyelid_l", 1 / 1024), ("eyelid_r", 1 / 1024), ("head_pitch", 1e-3), ("eye_yaw_l", 1e-3)]:
        assert np.abs(a[:, fc.INDEX[c]] - b[:, fc.INDEX[c]]).max() <= tol, c
    jaw = fc.INDEX["jaw_open"]
    assert np.abs(a[:, jaw] - b[:, jaw]).max() <= 2e-3
    hidden = _LIN[mapping.visibility() < 0.05]
    a_seen = a.copy()
    a_seen[:, hidden] = 0.0
    worst = 0.0
    for k in range(0, stream.n_frames, 4):
        worst = max(worst, float(np.abs(fc.deform(face, a_seen[k]) - fc.deform(face, b[k])).max()))
    assert worst / face.height < 2e-3, worst / face.height


_LIN = np.array([fc.INDEX[n] for n in fc.MUSCLE_NAMES + fc.SPHINCTER_NAMES])


def test_hidden_muscles_are_the_ones_no_feature_point_sees(mapping: F.FapMapping) -> None:
    hidden = {fc.NAMES[i] for i in _LIN[mapping.visibility() < 0.05]}
    assert hidden == {"nasalis_l", "nasalis_r"}, hidden


def test_import_holds_untransmitted_faps_and_reports_unsupported(face: Face, mapping: F.FapMapping) -> None:
    mask = np.zeros((3, 68), dtype=bool)
    values = np.zeros((3, 68))
    mask[0, [18, 28]] = True  # close_t_l_eyelid and dilate_l_pupil (no counterpart here)
    values[0, 18] = 1024
    values[0, 28] = 100
    mask[2, 18] = True
    values[2, 18] = 256
    stream = F.FapStream("t", 25.0, mask, values)
    got = mapping.decode(stream)
    np.testing.assert_allclose(got.states[:, fc.INDEX["eyelid_l"]], [1.0, 1.0, 0.25])  # frame 1 holds frame 0
    assert got.ignored == [29]
    assert np.all(got.states[:, _LIN] == 0.0)  # no measured FAP sent: no muscle constraint, stays at rest


def test_import_solves_muscles_from_lip_faps(face: Face, mapping: F.FapMapping) -> None:
    r = fc.from_mapping({"zygomatic_major_l": 0.2, "zygomatic_major_r": 0.2})
    v = mapping.encode(r)
    stream = F.FapStream("smile", 25.0, np.ones((1, 68), dtype=bool) & _sent(mapping), np.round(v))
    got = mapping.decode(stream)
    zl, zr = fc.INDEX["zygomatic_major_l"], fc.INDEX["zygomatic_major_r"]
    assert got.states[0, zl] == pytest.approx(0.2, abs=0.01) and got.states[0, zr] == pytest.approx(0.2, abs=0.01)
    assert got.residual[0] <= 1.0


def _sent(m: F.FapMapping) -> np.ndarray:
    s = np.zeros(68, dtype=bool)
    s[[k - 1 for k in m.transmitted]] = True
    return s


# ------------------------------------------------------------------------------------------ the format


def _mask(*faps: int) -> str:
    return " ".join("1" if i + 1 in faps else "0" for i in range(68))


SAMPLE = f"""# a comment before the header
2.1 sample 25 2
{_mask(3, 19, 20)}
0 120 512 -3

{_mask(1, 19)}
1 3 7 50 0 1024
"""


def test_parse_sample() -> None:
    s = F.parse_fap(SAMPLE)
    assert (s.name, s.fps, s.n_frames) == ("sample", 25.0, 2)
    assert s.mask[0].sum() == 3 and s.values[0, 2] == 120 and s.values[0, 19] == -3
    assert list(s.visemes[1]) == [3, 7, 50, 0] and s.values[1, 18] == 1024
    np.testing.assert_allclose(s.held()[1, [2, 18, 19]], [120, 1024, -3])
    assert F.parse_fap(F.format_fap(s)).values.tolist() == s.values.tolist()


_MASK1 = _mask(19)


@pytest.mark.parametrize("text, where, reason", [
    ("", "line 1", "empty"),
    ("2.1 x 25\n", "line 1", "3 fields"),
    ("3.0 x 25 1\n", "line 1", "version '3.0'"),
    ("2.1 x fast 1\n", "line 1", "frame rate 'fast'"),
    ("2.1 x -5 1\n", "line 1", "positive"),
    ("2.1 x 25 0\n", "line 1", "frame count '0'"),
    ("2.1 x 25 2\n" + _MASK1 + "\n0 5\n", "line 3", "file ends after 1 of 2 frames"),
    ("2.1 x 25 1\n" + _MASK1 + "\n0 5\n" + _MASK1 + "\n", "line 4", "more than the 1 frames"),
    ("2.1 x 25 1\n0 1 0\n0 5\n", "line 2", "3 flags, expected 68"),
    ("2.1 x 25 1\n" + _MASK1.replace("1", "2") + "\n0 5\n", "line 2", "flag 19 is '2'"),
    ("2.1 x 25 1\n" + _MASK1 + "\nzero 5\n", "line 3", "frame number 'zero'"),
    ("2.1 x 25 1\n" + _MASK1 + "\n0 5 6\n", "line 3", "2 values, its mask sets 1"),
    ("2.1 x 25 1\n" + _MASK1 + "\n0 five\n", "line 3", "FAP 19 (close_t_l_eyelid) value 'five'"),
    ("2.1 x 25 1\n" + _MASK1 + "\n0 nan\n", "line 3", "not a finite number"),
    ("2.1 x 25 2\n" + _MASK1 + "\n0 5\n# gap\n" + _MASK1 + "\n2 5\n", "line 6", "frame number 2, expected 1"),
    ("2.1 x 25 1\n" + _mask(1, 19) + "\n0 1 2 x 4 5\n", "line 3", "viseme value 3"),
])
def test_malformed_files_fail_in_one_line(tmp_path: Path, text: str, where: str, reason: str) -> None:
    p = tmp_path / "bad.fap"
    p.write_text(text)
    with pytest.raises(fc.FileFormatError) as e:
        F.read_fap(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {where}: "), msg
    assert reason in msg and "\n" not in msg


def test_binary_and_missing_files(tmp_path: Path) -> None:
    p = tmp_path / "bin.fap"
    p.write_bytes(b"2.1 x 25 1\n\xff\xfe")
    with pytest.raises(fc.FileFormatError, match="not UTF-8"):
        F.read_fap(p)
    with pytest.raises(fc.FileFormatError, match="no such file"):
        F.read_fap(tmp_path / "missing.fap")


@st.composite
def streams(draw: st.DrawFn) -> F.FapStream:
    n = draw(st.integers(1, 4))
    mask = np.array(draw(st.lists(st.lists(st.booleans(), min_size=68, max_size=68), min_size=n, max_size=n)))
    values = np.array(draw(st.lists(st.lists(st.integers(-5000, 5000), min_size=68, max_size=68),
                                    min_size=n, max_size=n)), dtype=np.float64)
    vis = np.array(draw(st.lists(st.lists(st.integers(0, 99), min_size=4, max_size=4), min_size=n, max_size=n)))
    exp = np.array(draw(st.lists(st.lists(st.integers(0, 99), min_size=6, max_size=6), min_size=n, max_size=n)))
    name = draw(st.text(st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=12))
    fps = draw(st.sampled_from([25.0, 30.0, 12.5, 29.97]))
    values[:, :2] = 0
    return F.FapStream(name, fps, mask, np.where(mask, values, 0.0), vis, exp, draw(st.integers(0, 3)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams())
def test_format_parse_roundtrip(s: F.FapStream) -> None:
    back = F.parse_fap(F.format_fap(s))
    assert back.name == s.name and back.fps == s.fps and back.first_frame == s.first_frame
    np.testing.assert_array_equal(back.mask, s.mask)
    np.testing.assert_array_equal(back.values, s.values)
    np.testing.assert_array_equal(back.visemes[s.mask[:, 0]], s.visemes[s.mask[:, 0]])
    np.testing.assert_array_equal(back.expressions[s.mask[:, 1]], s.expressions[s.mask[:, 1]])


@settings(max_examples=150, deadline=None)
@given(streams(), st.data())
def test_mutated_files_parse_or_fail_cleanly(s: F.FapStream, data: st.DataObject) -> None:
    """Any edit of a valid file either still parses or raises one FileFormatError line with a line number."""
    text = F.format_fap(s)
    i = data.draw(st.integers(0, len(text)))
    j = data.draw(st.integers(i, min(len(text), i + 8)))
    junk = data.draw(st.text(st.sampled_from(list("0123456789 -.\nx#e")), max_size=6))
    try:
        F.parse_fap(text[:i] + junk + text[j:], "m.fap")
    except fc.FileFormatError as e:
        msg = str(e)
        assert msg.startswith("m.fap: line ") and "\n" not in msg


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_crash(blob: bytes) -> None:
    try:
        F.parse_fap(blob, "b.fap")
    except fc.FileFormatError as e:
        assert str(e).startswith("b.fap: ") and "\n" not in str(e)


# ------------------------------------------------------------------------------------------ the CLI


@pytest.fixture(scope="module")
def face_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("fapface") / "face.yaml"
    fc.save_face(fap_face(), p)
    return p


def test_export_then_import_a_preset(face_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fap = tmp_path / "yawn.fap"
    assert main(["export", "yawn", "-o", str(fap), "--face", str(face_file)]) == 0
    assert "64 frames at 25 fps" in capsys.readouterr().out
    head = fap.read_text().splitlines()[0]
    assert head == "2.1 yawn 25 64"
    back = tmp_path / "yawn_back.yaml"
    assert main(["import", str(fap), "-o", str(back), "--face", str(face_file)]) == 0
    assert "wrote" in capsys.readouterr().out
    u, u2 = load_unit(Path(__file__).parents[1] / "presets" / "yawn.yaml"), load_unit(back)
    assert u2.name == "yawn" and u2.n_keys == 64
    t = np.arange(64) / 25.0
    for c in ("jaw_open", "eyelid_l", "eyelid_r"):
        assert np.abs(u.sample(t)[:, fc.INDEX[c]] - u2.sample(t)[:, fc.INDEX[c]]).max() < 2e-3, c
    assert main(["export", "happy", "-o", str(tmp_path / "h.fap"), "--face", str(face_file), "--fps", "10"]) == 0
    assert F.read_fap(tmp_path / "h.fap").n_frames == 11


def test_import_reports_ignored_faps(face_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mask = " ".join("1" if i + 1 in (19, 29) else "0" for i in range(68))
    p = tmp_path / "pupil.fap"
    p.write_text(f"2.1 pupil 25 1\n{mask}\n0 512 40\n")
    out = tmp_path / "pupil.yaml"
    assert main(["import", str(p), "-o", str(out), "--face", str(face_file), "--name", "half_shut"]) == 0
    err = capsys.readouterr().err
    assert "29 dilate_l_pupil" in err and err.count("\n") == 1
    u = load_unit(out)
    assert u.name == "half_shut" and u.values[0, fc.INDEX["eyelid_l"]] == pytest.approx(0.5)


def test_malformed_fap_is_one_line_exit_2(face_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) \
        -> None:
    p = tmp_path / "bad.fap"
    p.write_text("2.1 bad 25 1\n0 0 1\n0 5\n")
    assert main(["import", str(p), "-o", str(tmp_path / "x.yaml"), "--face", str(face_file)]) == 2
    err = capsys.readouterr().err
    assert err == f"mien: {p}: line 2: mask of frame 0 has 3 flags, expected 68\n"
    assert not (tmp_path / "x.yaml").exists()
    assert main(["import", str(tmp_path / "x.bvh"), "-o", str(tmp_path / "x.yaml")]) == 2
    assert "unknown import type '.bvh'" in capsys.readouterr().err


def test_export_needs_the_fap_feature_points(synth: fc.Face, tmp_path: Path, capsys: pytest.CaptureFixture[str]) \
        -> None:
    f = tmp_path / "plain.yaml"
    fc.save_face(synth, f)
    assert main(["export", "happy", "-o", str(tmp_path / "h.fap"), "--face", str(f)]) == 2
    assert "lacks feature point(s) 3.3, 9.15" in capsys.readouterr().err


def test_builtin_head_roundtrip() -> None:
    """The paper's presets through FAPs on the built-in head, with the same tolerance as above; muscles that
    move no feature point along a FAP axis by 5 % of their largest skin displacement are invisible to FAPs
    and left out of the mesh comparison."""
    face = fc.default_face()
    m = F.FapMapping(face)
    hidden = _LIN[m.visibility() < 0.05]
    for name in PAPER:
        stream, again, (unit, unit2, _) = _roundtrip(face, m, name)  # type: ignore[misc]
        assert np.abs(np.round(again.values) - np.round(stream.values)).max() <= 1.0, name
        a, b = unit.sample(stream.times + unit.start), unit2.sample(again.times)
        a[:, hidden] = 0.0
        worst = max(float(np.abs(fc.deform(face, a[k]) - fc.deform(face, b[k])).max())
                    for k in range(0, stream.n_frames, 6))
        assert worst / face.height < 2e-3, (name, worst / face.height)


def test_export_warns_about_muscles_no_fap_carries(face_file: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", "sad", "-o", str(tmp_path / "s.fap"), "--face", str(face_file)]) == 0
    err = capsys.readouterr().err
    assert "FAPs carry nasalis_l (" in err and "nasalis_r (" in err and "poorly" in err, err
    assert err.count("\n") == 1
    assert main(["export", "happy", "-o", str(tmp_path / "h.fap"), "--face", str(face_file)]) == 0
    assert capsys.readouterr().err == ""


def test_export_warns_for_every_poorly_carried_muscle_on_the_builtin_head(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 18: the warning fires whenever a muscle FAPs carry poorly moves (sad uses nasalis, whose
    visibility on the built-in head is about 0.13, not 0), and names each one with its visibility."""
    face = fc.default_face()
    m = F.FapMapping(face)
    poor = {n for n, v in zip(F.LINEAR_NAMES, m.visibility(), strict=True) if v < F.POOR_VISIBILITY}
    assert {"nasalis_l", "nasalis_r"} <= poor
    assert main(["export", "sad", "-o", str(tmp_path / "s.fap")]) == 0
    err = capsys.readouterr().err
    assert "nasalis_l (0.1" in err and err.count("\n") == 1, err
    moving = {fc.NAMES[i] for i in fc.load_unit(Path(__file__).parents[1] / "presets" / "happy.yaml").moving()}
    assert main(["export", "happy", "-o", str(tmp_path / "h.fap")]) == 0
    assert (capsys.readouterr().err == "") == (not moving & poor)


def test_docs_table_matches_the_code() -> None:
    doc = (Path(__file__).resolve().parents[1] / "docs" / "interop.md").read_text()
    block = doc.split("<!-- fap-table")[1].split("<!-- /fap-table -->")[0]
    rows = [ln for ln in block.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    want = [f"| {s.number} | {s.name} | {s.unit or '-'} | {s.direction or '-'}{' (U)' if s.unidirectional else ''} "
            f"| {s.fdp or '-'} | {F.fap_source(s.number)} |" for s in F.FAPS]
    assert rows == want
