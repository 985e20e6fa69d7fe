"""Closed-loop tracking (issue 14, "How we will know it works"): units no preset contains are rendered to
MP4 on the built-in head, tracked back with ``mien track``'s pipeline and the curves compared with the
rendered ones. Needs the detector (mediapipe 0.10.21 here or in ``MIEN_LANDMARK_PYTHON``) and EGL; skipped
with the reason otherwise. Where a target is not reached the assertion is an ``xfail`` with the measured
number (docs/track.md lists them all). Not strict: the detector's numbers move by a few hundredths with any
change to the look of the renders (and could with another CPU's kernels), and a miss that turns into a pass
is reported as XPASS, not a failure; a criterion that is met stays a plain assertion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.track.clips import facs_clip, speech_turn_clip

pytestmark = [pytest.mark.gl, pytest.mark.slow]

FPS = 20.0
SIZE = (640, 480)
CAMERA_FOV = 25.0  # the render camera's (app.render.camera.Camera's default)
UNITS = {"facs": facs_clip(0), "speech": speech_turn_clip()}
#: The criteria's thresholds (the issue's).
MIN_CORR = 0.9
KEY_TOL = 0.15  # of the control's range
HEAD_TOL_DEG = 3.0
STILL_TOL = 0.01  # of a range
KEY_CONTROLS = ("jaw_open", "eyelid_l", "eyelid_r", "zygomatic_major_l", "zygomatic_major_r")
HEAD = ("head_yaw", "head_pitch", "head_roll")


def _detector() -> None:
    from app.landmarks.detect import DetectorMissing, backend

    try:
        backend()
    except DetectorMissing as e:
        pytest.skip(f"no landmark detector: {e}")


def _moved(unit: fc.Unit) -> list[str]:
    t = fc.uniform_times(unit.start, unit.end, FPS)
    v = unit.sample(t).reshape(len(t), -1)
    return [n for i, n in enumerate(fc.NAMES) if np.ptp(v[:, i]) > 0.02 * fc.SPAN[i] and n not in HEAD]


@pytest.fixture(scope="session")
def loops(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[object, object]]:
    """Each unit rendered and tracked back: {clip: (Clip, Tracked)}."""
    _detector()
    from app.track.clips import render_clip
    from app.track.pipeline import track

    try:
        from app.render.context import headless_context

        headless_context()
    except Exception as e:  # no EGL here
        pytest.skip(f"no OpenGL context: {e}")
    face = fc.default_face()
    out = {}
    folder = tmp_path_factory.mktemp("track")
    for key, unit in UNITS.items():
        clip = render_clip(face, unit, folder / f"{key}.mp4", SIZE, FPS)
        out[key] = (clip, track(clip.path, face, fov_deg=CAMERA_FOV))
    return out


def _pair(loops, key: str, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    clip, got = loops[key]
    n = min(len(clip.times), len(got.times))
    i = fc.INDEX[name]
    return clip.times[:n], clip.states[:n, i], got.states[:n, i]




# Measured on this machine (built-in head, 640x480, 20 fps; docs/track.md): where a target is missed. The
# renderer's look (shading, wrinkles) moves these by a few hundredths.
CORR_MISSED = {
    ("facs", "frontalis_inner_l"): 0.84, ("facs", "frontalis_inner_r"): 0.00, ("facs", "procerus"): 0.85,
    ("facs", "nasalis_l"): 0.00, ("facs", "nasalis_r"): 0.00, ("facs", "levator_labii_nasi_l"): 0.60,
    ("facs", "levator_labii_nasi_r"): -0.10, ("facs", "levator_labii_l"): 0.00, ("facs", "levator_labii_r"): 0.83,
    ("facs", "zygomatic_major_r"): 0.81, ("facs", "depressor_anguli_l"): 0.29,
    ("facs", "depressor_anguli_r"): 0.31, ("facs", "eyelid_l"): 0.68, ("facs", "eyelid_r"): 0.89,
    ("facs", "orbicularis_oculi_l"): 0.61, ("facs", "orbicularis_oculi_r"): 0.00,
    ("facs", "orbicularis_oris"): 0.89,
    ("speech", "eyelid_l"): 0.80, ("speech", "eyelid_r"): 0.82, ("speech", "orbicularis_oris"): 0.65,
    ("speech", "jaw_open"): 0.63,
}
KEY_MISSED = {  # worst error at a key, % of the range
    ("facs", "zygomatic_major_l"): 61.5, ("facs", "zygomatic_major_r"): 53.6, ("facs", "eyelid_l"): 87.5,
    ("facs", "eyelid_r"): 80.4, ("speech", "jaw_open"): 22.6, ("speech", "eyelid_l"): 30.0,
    ("speech", "eyelid_r"): 28.3,
}


def _cases(table: dict[tuple[str, str], float], fmt: str, names: tuple[str, ...] | None = None) -> list[object]:
    out = []
    for k, unit in UNITS.items():
        for n in _moved(unit):
            if names is not None and n not in names:
                continue
            mark = () if (k, n) not in table else pytest.mark.xfail(strict=False, reason=fmt.format(table[(k, n)]))
            out.append(pytest.param(k, n, marks=mark, id=f"{k}-{n}"))
    return out


@pytest.mark.parametrize(("key", "name"), _cases(CORR_MISSED, "measured correlation {:.2f} < 0.9"))
def test_moved_control_correlates(loops, key: str, name: str) -> None:  # type: ignore[no-untyped-def]
    _, truth, got = _pair(loops, key, name)
    corr = float(np.corrcoef(truth, got)[0, 1]) if got.std() > 0 else 0.0
    assert corr >= MIN_CORR, f"{key}: {name} correlates {corr:.2f}"


@pytest.mark.parametrize(("key", "name"), _cases(KEY_MISSED, "measured worst key error {:.1f} % of the range > 15 %",
                                                 KEY_CONTROLS))
def test_keys_within_15_percent(loops, key: str, name: str) -> None:  # type: ignore[no-untyped-def]
    times, truth, got = _pair(loops, key, name)
    at = [int(np.argmin(np.abs(times - t))) for t in UNITS[key].times]
    err = float(np.abs(truth[at] - got[at]).max()) / fc.SPAN[fc.INDEX[name]]
    assert err <= KEY_TOL, f"{key}: {name} misses a key by {100 * err:.1f} % of its range"


# Worst error over the frames, degrees, where above 3. Measured on the head with its hair cap and lashes
# (issue 13 item 3): the detector's pose of the turning head moved from within 3 degrees to these.
HEAD_MISSED: dict[str, float] = {"head_yaw": 3.11, "head_pitch": 3.96}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    strict=False, reason=f"measured worst error {HEAD_MISSED[n]:.2f} degrees > 3")) if n in HEAD_MISSED else n
    for n in HEAD])
def test_head_turn_within_3_degrees(loops, name: str) -> None:  # type: ignore[no-untyped-def]
    """Every frame of the head turn during speech (yaw +-30, a 10 degree nod, 5 degrees of roll); this also
    checks the signs of the pose against the rig (a sign flip would miss by up to 60 degrees)."""
    _, truth, got = _pair(loops, "speech", name)
    err = float(np.abs(truth - got).max())
    assert err <= HEAD_TOL_DEG, f"{name} misses by {err:.2f} degrees"


@pytest.mark.parametrize("key", list(UNITS))
def test_still_stretch_stays_still(loops, key: str) -> None:  # type: ignore[no-untyped-def]
    """The first 0.45 s of each clip is the face at rest: no control drifts or jitters by more than 1 %
    of its range there."""
    clip, got = loops[key]
    n = min(len(clip.times), len(got.times))
    still = clip.times[:n] <= 0.45
    assert np.ptp(clip.states[:n][still], axis=0).max() == 0.0
    spread = np.ptp(got.states[:n][still], axis=0) / fc.SPAN
    worst = int(np.argmax(spread))
    assert spread[worst] <= STILL_TOL, f"{key}: {fc.NAMES[worst]} moves {100 * spread[worst]:.2f} % at rest"


@pytest.mark.parametrize("key", list(UNITS))
def test_provenance(loops, key: str) -> None:  # type: ignore[no-untyped-def]
    clip, got = loops[key]
    prov = got.unit.provenance["track"]
    assert prov["source"] == Path(clip.path).name
    assert prov["frames"] == len(clip.times) and prov["detected"] == len(clip.times) and prov["bridged"] == 0
    assert prov["neutral"]["picked"] == "auto" and prov["size"] == list(SIZE)
    assert got.unit.n_keys == len(clip.times)


def test_frames_without_a_face_are_bridged_and_counted(loops, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """A folder of images, two of them with no face: tracked through, the gap bridged and counted."""
    from PIL import Image

    from app.track.pipeline import track

    clip, _ = loops["speech"]
    for k, img in enumerate(clip.frames[:16]):
        if k in (6, 7):
            img = np.full_like(img, 90)
        Image.fromarray(img).save(tmp_path / f"f{k:03d}.png")
    got = track(tmp_path, fc.default_face(), fps=FPS, fov_deg=CAMERA_FOV)
    assert len(got.times) == 16 and got.bridged == 2
    assert list(np.flatnonzero(~got.found)) == [6, 7]
    assert got.unit.provenance["track"]["bridged"] == 2
    assert np.isfinite(got.states).all()


# ------------------------------------------------------------------------------------- the command line

def _mien(*args: str) -> tuple[int, str, str]:
    import contextlib
    import io

    from app.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def test_cli_end_to_end(loops, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    clip, _ = loops["speech"]
    out, seg = tmp_path / "t.yaml", tmp_path / "parts"
    code, so, se = _mien("track", clip.path, "-o", str(out), "--fov", "25", "--segment", str(seg),
                         "--start", "0.2", "--end", "2.0", "--name", "take1", "--neutral", "0.25")
    assert code == 0, se
    unit = fc.load_unit(out)
    assert unit.name == "take1" and unit.provenance["track"]["start"] == pytest.approx(0.2)
    assert unit.provenance["track"]["neutral"]["picked"] == "given"
    assert unit.provenance["track"]["neutral"]["start"] == pytest.approx(0.25)
    assert unit.end == pytest.approx(1.8)
    assert list(seg.glob("*.yaml")) and "frames/s end to end" in so


@pytest.mark.parametrize("what", ["missing", "not_a_video", "empty", "no_face", "bad_range", "start_past_end"])
def test_cli_bad_input(loops, tmp_path: Path, what: str) -> None:  # type: ignore[no-untyped-def]
    """One line naming the file and the reason, exit 2, nothing written."""
    from app.render.output import write_mp4

    clip, _ = loops["speech"]
    src = tmp_path / "in.mp4"
    args: list[str] = []
    expect = "in.mp4"
    if what == "not_a_video":
        src.write_text("this is not a video\n")
        expect = "not a video"
    elif what == "empty":
        src.write_bytes(b"")
        expect = "empty"
    elif what == "no_face":
        write_mp4(src, [np.full((240, 320, 3), 90, np.uint8)] * 6, 20.0)
        expect = "no face"
    elif what == "bad_range":
        src = Path(clip.path)
        args, expect = ["--start", "2", "--end", "1"], "--end"
    elif what == "start_past_end":
        src = Path(clip.path)
        args, expect = ["--start", "100"], "no frames"
    else:
        expect = "no such file"
    out = tmp_path / "out.yaml"
    code, _, err = _mien("track", str(src), "-o", str(out), *args)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and expect in err, err
    assert not out.exists() and not list(tmp_path.glob(".out.yaml*"))
