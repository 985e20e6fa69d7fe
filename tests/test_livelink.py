"""Live Link Face CSV in and out (app/export/livelink.py, mien import, mien export --format livelink).

The header is the app's; a unit written as a take and read back gives back the controls the ARKit table
can express; a take read and written back gives back its weights when they are the table's own; a
malformed take is one line naming the file and the line, exit 2, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from app.export.livelink import (
    BLENDSHAPE_COUNT,
    HEADER,
    SHAPE_COLUMNS,
    format_livelink,
    format_timecode,
    looks_like_livelink,
    parse_livelink,
    read_livelink,
    take_from_controls,
)
from facecore.arkit import ARKIT_INDEX, ARKIT_NAMES, TABLE, to_controls
from facecore.errors import FileFormatError
from facecore.units import load_unit

# The header line exactly as Live Link Face writes it (JawRight before JawLeft, MouthRight before MouthLeft).
APP_HEADER = (
    "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,EyeLookInLeft,EyeLookOutLeft,EyeLookUpLeft,"
    "EyeSquintLeft,EyeWideLeft,EyeBlinkRight,EyeLookDownRight,EyeLookInRight,EyeLookOutRight,EyeLookUpRight,"
    "EyeSquintRight,EyeWideRight,JawForward,JawRight,JawLeft,JawOpen,MouthClose,MouthFunnel,MouthPucker,"
    "MouthRight,MouthLeft,MouthSmileLeft,MouthSmileRight,MouthFrownLeft,MouthFrownRight,MouthDimpleLeft,"
    "MouthDimpleRight,MouthStretchLeft,MouthStretchRight,MouthRollLower,MouthRollUpper,MouthShrugLower,"
    "MouthShrugUpper,MouthPressLeft,MouthPressRight,MouthLowerDownLeft,MouthLowerDownRight,MouthUpperUpLeft,"
    "MouthUpperUpRight,BrowDownLeft,BrowDownRight,BrowInnerUp,BrowOuterUpLeft,BrowOuterUpRight,CheekPuff,"
    "CheekSquintLeft,CheekSquintRight,NoseSneerLeft,NoseSneerRight,TongueOut,HeadYaw,HeadPitch,HeadRoll,"
    "LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll"
)
PRESETS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "presets").glob("*.yaml"))
# Shapes the inverse gives back as they were (tests/test_arkit.py::test_bounded_solve_recovers_weights).
CANONICAL = ["eyeBlinkLeft", "eyeBlinkRight", "eyeLookUpLeft", "eyeLookOutRight", "jawOpen", "jawLeft",
             "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthUpperUpRight", "mouthLowerDownLeft",
             "browDownLeft", "browInnerUp", "browOuterUpRight", "noseSneerLeft", "mouthPucker", "cheekSquintLeft"]


def test_header_is_the_apps() -> None:
    assert ",".join(HEADER) == APP_HEADER
    assert BLENDSHAPE_COUNT == 61 == len(HEADER) - 2
    assert sorted(c[0].lower() + c[1:] for c in SHAPE_COLUMNS) == sorted(ARKIT_NAMES)
    assert looks_like_livelink(APP_HEADER + "\n") and looks_like_livelink(b"\xef\xbb\xbf\ntimecode,x\n")
    assert not looks_like_livelink("frame,time,jaw_open\n0,0,0\n")


def test_timecode_is_frames_within_the_second() -> None:
    assert format_timecode(0.0, 60) == "00:00:00:00.000"
    assert format_timecode(1.5, 60) == "00:00:01:30.000"
    assert format_timecode(3723 + 29 / 30, 30) == "01:02:03:29.000"
    text = APP_HEADER + "\n" + "\n".join(f"14:03:{s:02d}:{f:02d}.500,61" + ",0" * 61
                                         for s in (21, 22) for f in range(30))
    take = parse_livelink(text)
    assert take.fps == 30 and take.fps_inferred and not take.fps_guessed  # frames reach 29.5, cross a second
    np.testing.assert_allclose(take.times, np.arange(60) / 30)
    at60 = parse_livelink(text, fps=60).times
    assert at60[1] == pytest.approx(1 / 60) and at60[30] == pytest.approx(1.0)  # 14:03:22:00.5 - 14:03:21:00.5


def _take_text(weights: np.ndarray, angles: np.ndarray, fps: int = 60) -> str:
    return format_livelink(np.arange(len(weights)) / fps, weights, angles, fps)


def test_columns_are_matched_by_name_in_any_order_and_case() -> None:
    w = np.zeros((2, 52))
    w[1, ARKIT_INDEX["jawLeft"]] = 0.4
    w[1, ARKIT_INDEX["mouthRight"]] = 0.2
    take = parse_livelink(_take_text(w, np.zeros((2, 9))))
    np.testing.assert_allclose(take.weights, w)  # the swapped pairs land on the right shapes
    rows = [r.split(",") for r in _take_text(w, np.zeros((2, 9))).splitlines()]
    perm = [0, *np.random.default_rng(1).permutation(np.arange(1, len(rows[0])))]
    rows[0] = [c.lower() if k % 2 else c for k, c in enumerate(rows[0])]
    shuffled = "\n".join(",".join(r[j] for j in perm) for r in rows)
    np.testing.assert_allclose(parse_livelink(shuffled).weights, w)


def test_import_maps_shapes_head_and_eyes() -> None:
    w = np.zeros((3, 52))
    w[1, ARKIT_INDEX["mouthSmileLeft"]] = 1.0
    w[2, ARKIT_INDEX["eyeLookUpLeft"]] = 0.5  # 15 degrees by the table
    ang = np.zeros((3, 9))
    ang[1, :3] = np.radians([20.0, -10.0, 5.0])  # head yaw, pitch, roll
    c = parse_livelink(_take_text(w, ang)).controls()
    np.testing.assert_allclose(c[1, fc.INDEX["zygomatic_major_l"]], 0.3)
    np.testing.assert_allclose(c[1, [fc.INDEX[n] for n in ("head_yaw", "head_pitch", "head_roll")]], [20, -10, 5])
    assert c[2, fc.INDEX["eye_pitch_l"]] == pytest.approx(15.0)  # no eye angles in the take: the shapes say
    ang[2, 4] = np.radians(12.0)  # LeftEyePitch: the take's own measurement wins
    c2 = parse_livelink(_take_text(w, ang)).controls()
    assert c2[2, fc.INDEX["eye_pitch_l"]] == pytest.approx(12.0)


def test_angles_in_radians_or_degrees(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Mien writes radians; a take whose angles go beyond pi is in degrees (no head turns 180 degrees);
    --angles says which when the values cannot."""
    w = np.zeros((3, 52))
    rad = np.zeros((3, 9))
    rad[1, 0], rad[2, 0] = np.radians(20.0), np.radians(-35.0)  # head yaw
    deg = np.degrees(rad)
    for a, unit in ((rad, "radians"), (deg, "degrees")):
        take = parse_livelink(_take_text(w, a))
        assert take.angle_unit == unit and take.angle_unit_inferred
        np.testing.assert_allclose(take.controls()[:, fc.INDEX["head_yaw"]], [0, 20, -35], atol=1e-6)
    small = np.zeros((2, 9))
    small[1, 0] = 1.2  # 1.2 degrees, or 1.2 radians: the values alone cannot tell
    src = tmp_path / "small.csv"
    src.write_text(_take_text(np.zeros((2, 52)), small))
    assert main(["import", str(src), "-o", str(tmp_path / "r.yaml")]) == 0
    assert "angles read as radians (all within pi" in capsys.readouterr().out
    assert load_unit(tmp_path / "r.yaml").values[1, fc.INDEX["head_yaw"]] == pytest.approx(np.degrees(1.2))
    assert main(["import", str(src), "-o", str(tmp_path / "d.yaml"), "--angles", "degrees"]) == 0
    assert load_unit(tmp_path / "d.yaml").values[1, fc.INDEX["head_yaw"]] == pytest.approx(1.2)


@pytest.mark.parametrize("preset", PRESETS)
def test_unit_to_take_to_unit(preset: str, tmp_path: Path) -> None:
    """Every preset through a take and back: the controls come back but for what the table cannot express,
    and that part is exactly what the solve reported it could not carry."""
    src = fc.load_unit(Path(__file__).resolve().parents[1] / "presets" / f"{preset}.yaml")
    take = tmp_path / "take.csv"
    assert main(["export", str(src_path(preset)), "-o", str(take), "--format", "livelink"]) == 0
    assert main(["import", str(take), "-o", str(tmp_path / "back.yaml")]) == 0
    back = load_unit(tmp_path / "back.yaml")
    t = back.times
    want = src.sample(t + src.start)
    got = back.values
    _, _, res = take_from_controls(t, want)
    # What the take says is the unit minus what the shapes could not carry (to the 9 digits written).
    np.testing.assert_allclose(got, np.clip(want + res, fc.LO, fc.HI), atol=1e-6 * fc.SPAN.max())
    # The head and eye angles travel in their own columns, exactly.
    exact = [fc.INDEX[n] for n in ("head_yaw", "head_pitch", "head_roll", "eye_yaw_l", "eye_pitch_l",
                                   "eye_yaw_r", "eye_pitch_r")]
    np.testing.assert_allclose(got[:, exact], want[:, exact], atol=1e-6)


def src_path(preset: str) -> Path:
    return Path(__file__).resolve().parents[1] / "presets" / f"{preset}.yaml"


def test_expressible_units_round_trip(tmp_path: Path) -> None:
    """A unit whose states the table can make (any in-range sum of shapes, a turning head) comes back
    within 1e-3 of each control's range; happiness (FACS 6+12) is such a unit."""
    rng = np.random.default_rng(5)
    w = rng.uniform(0, 0.8, (12, 52)) * (rng.uniform(size=(12, 52)) < 0.3)
    w = w[np.all((w @ TABLE >= fc.LO) & (w @ TABLE <= fc.HI), axis=1)]
    states = to_controls(w)
    states[:, fc.INDEX["head_yaw"]] = np.linspace(-40, 40, len(states))
    for name, values in (("random", states), ("happy", fc.load_unit(src_path("happy")).values)):
        unit = fc.Unit(np.arange(len(values)) / 30.0, values, "linear", name=name)
        fc.save_unit(unit, tmp_path / f"{name}.yaml")
        assert main(["export", str(tmp_path / f"{name}.yaml"), "-o", str(tmp_path / f"{name}.csv"),
                     "--format", "livelink", "--fps", "30"]) == 0
        assert main(["import", str(tmp_path / f"{name}.csv"), "-o", str(tmp_path / f"{name}_back.yaml")]) == 0
        back = load_unit(tmp_path / f"{name}_back.yaml")
        err = np.abs((back.values - values) / fc.SPAN).max()
        assert err < 1e-3, (name, err)


def test_take_to_unit_to_take_gives_back_the_weights(tmp_path: Path) -> None:
    """A take on shapes the inverse recovers, with head angles and eye angles that agree with its eyeLook
    weights, read and written back: the same weights and angles."""
    rng = np.random.default_rng(11)
    k = 30
    w = np.zeros((k, 52))
    idx = [ARKIT_INDEX[n] for n in CANONICAL]
    w[:, idx] = rng.uniform(0, 0.8, (k, len(idx))) * (rng.uniform(size=(k, len(idx))) < 0.5)
    ang = np.zeros((k, 9))
    ang[:, 0] = np.radians(rng.uniform(-30, 30, k))
    ang[:, 4] = np.radians(30 * w[:, ARKIT_INDEX["eyeLookUpLeft"]])  # LeftEyePitch
    ang[:, 6] = np.radians(-30 * w[:, ARKIT_INDEX["eyeLookOutRight"]])  # RightEyeYaw
    src = tmp_path / "take.csv"
    src.write_text(_take_text(w, ang, 60))
    assert main(["import", str(src), "-o", str(tmp_path / "u.yaml")]) == 0
    assert main(["export", str(tmp_path / "u.yaml"), "-o", str(tmp_path / "again.csv"), "--format",
                 "livelink"]) == 0
    again = read_livelink(tmp_path / "again.csv")
    np.testing.assert_allclose(again.times, np.arange(k) / 60, atol=1e-9)
    np.testing.assert_allclose(again.weights, w, atol=2e-4)
    np.testing.assert_allclose(again.angles, ang, atol=1e-8)


def test_cli_reports_and_warns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    short = tmp_path / "short.csv"
    short.write_text(APP_HEADER + "\n" + "\n".join(f"10:00:00:{f:02d}.000,61" + ",0" * 61 for f in range(5)))
    assert main(["import", str(short), "-o", str(tmp_path / "s.yaml")]) == 0
    cap = capsys.readouterr()
    assert "60 fps (guessed)" in cap.out and "give --fps" in cap.err
    assert main(["import", str(short), "-o", str(tmp_path / "s.yaml"), "--fps", "30"]) == 0
    assert load_unit(tmp_path / "s.yaml").times[-1] == pytest.approx(4 / 30)
    out_of_range = tmp_path / "over.csv"
    out_of_range.write_text(APP_HEADER + "\n00:00:00:00.000,61,1.5" + ",0" * 60 + "\n")
    assert main(["import", str(out_of_range), "-o", str(tmp_path / "o.yaml")]) == 0
    assert "1 blendshape value(s) outside [0, 1] clamped" in capsys.readouterr().err
    # A unit with a one-sided inner brow: the shapes cannot carry it, and the export says so.
    fc.save_unit(fc.pose_unit(fc.from_mapping({"frontalis_inner_l": 0.25}), "brow"), tmp_path / "brow.yaml")
    assert main(["export", str(tmp_path / "brow.yaml"), "-o", str(tmp_path / "brow.csv"), "--format",
                 "livelink"]) == 0
    assert "frontalis_inner" in capsys.readouterr().err


GOOD_ROW = "00:00:00:00.000,61" + ",0" * 61


@pytest.mark.parametrize(("text", "where", "reason"), [
    ("", "line 1", "empty"),
    ("\n\n", "line 1", "empty"),
    (APP_HEADER.replace("JawOpen", "JawOpn") + "\n" + GOOD_ROW, "line 1, column 20", "did you mean 'JawOpen'"),
    (APP_HEADER + ",JawOpen\n" + GOOD_ROW, "line 1, column 64", "appears twice"),
    ("BlendShapeCount,Timecode\n61,00:00:00:00", "line 1", "first column must be 'Timecode'"),
    (APP_HEADER + "\n", "line 1", "no frames"),
    (APP_HEADER + "\n" + GOOD_ROW + "\n" + GOOD_ROW[:-2], "line 3", "62 fields, the header has 63"),
    (APP_HEADER + "\n" + GOOD_ROW.replace(",0,0", ",0,x", 1), "line 2, column 4 (EyeLookDownLeft)", "is not a number"),
    (APP_HEADER + "\n" + GOOD_ROW.replace(",0", ",nan", 1), "line 2, column 3 (EyeBlinkLeft)", "not a finite"),
    (APP_HEADER + "\n" + GOOD_ROW.replace("00:00:00:00.000", "0:0:0"), "line 2, column 1 (Timecode)",
     "not a timecode"),
    (APP_HEADER + "\n" + GOOD_ROW.replace("00:00:00:00", "00:61:00:00"), "line 2, column 1", "not a timecode"),
    (APP_HEADER + "\n" + GOOD_ROW.replace(",61,", ",6.5,"), "line 2, column 2 (BlendShapeCount)",
     "not a count"),
    (APP_HEADER + "\n" + GOOD_ROW + "\n" + GOOD_ROW, "line 3, column 1 (Timecode)", "does not come after"),
])
def test_malformed_takes_fail_in_one_line(text: str, where: str, reason: str) -> None:
    with pytest.raises(FileFormatError) as e:
        parse_livelink(text, "take.csv")
    msg = str(e.value)
    assert msg.startswith(f"take.csv: {where}") and reason in msg and "\n" not in msg, msg


@pytest.mark.parametrize(("name", "content", "extra", "reason"), [
    ("missing.csv", None, [], "no such file"),
    ("empty.csv", "", [], "empty"),
    ("bad.csv", APP_HEADER + "\n" + GOOD_ROW + "\n" + GOOD_ROW[:-2], [], "line 3: 62 fields"),
    ("frame.csv", APP_HEADER + "\n" + GOOD_ROW.replace(":00.000", ":45.000"), ["--fps", "30"],
     "frame 45 does not exist at 30 fps"),
    ("mien.csv", "frame,time,jaw_open\n0,0,0.5\n", ["--fps", "30"], "--fps and --angles apply to Live Link"),
])
def test_cli_import_malformed_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str,
                                     content: str | None, extra: list[str], reason: str) -> None:
    src = tmp_path / name
    if content is not None:
        src.write_text(content)
    out = tmp_path / "unit.yaml"
    assert main(["import", str(src), "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err and str(src) in err and len(err.splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.parametrize(("argv", "reason"), [
    (["export", "happy", "-o", "{d}/x.csv", "--format", "livelink", "--fps", "29.97"], "whole number"),
    (["export", "happy", "-o", "{d}/x.glb", "--format", "livelink"], "name the output .csv"),
    (["export", "happy", "-o", "{d}/x.fap", "--format", "controls"], "--format applies to .csv"),
])
def test_cli_export_livelink_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
                                       reason: str) -> None:
    assert main([a.replace("{d}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err and len(err.splitlines()) == 1, err
    assert not list(tmp_path.iterdir())


def test_control_csv_still_imports(tmp_path: Path) -> None:
    """Mien's own control CSV is not mistaken for a take."""
    assert main(["export", "happy", "-o", str(tmp_path / "c.csv")]) == 0
    assert main(["import", str(tmp_path / "c.csv"), "-o", str(tmp_path / "c.yaml")]) == 0
    assert load_unit(tmp_path / "c.yaml").n_keys > 2
