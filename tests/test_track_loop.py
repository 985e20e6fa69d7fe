"""Closed-loop tracking (issue 14, "How we will know it works"): units no preset contains are rendered to
MP4 on two rigged heads (the built-in head, and ICT-FaceKit's neutral head rigged by ``mien rig``), tracked
back with ``mien track``'s pipeline onto the same head and the curves compared with the rendered ones.
Needs the detector (mediapipe 0.10.21 here or in ``MIEN_LANDMARK_PYTHON``) and EGL; skipped with the
reason otherwise (the ICT head also when ``../shared/meshes/ict_facekit/`` is not there). Where a target is
not reached the assertion is an ``xfail`` with the measured number (docs/track.md lists them all, made by
``scripts/make_doc_reference.py``). Not strict: the detector's numbers move by a few hundredths with any
change to the look of the renders (and could with another CPU's kernels), and a miss that turns into a
pass is reported as XPASS, not a failure; a criterion that is met stays a plain assertion.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import facecore as fc
from app.track.clips import facs_clip, speech_turn_clip
from app.track.loop import (
    CAMERA_FOV,
    FPS,
    HEAD,
    HEAD_TOL_DEG,
    KEY_CONTROLS,
    KEY_TOL,
    MIN_CORR,
    SIZE,
    STILL_TOL,
    corr_of,
    head_error,
    key_error,
    moved,
    still_spread,
)

pytestmark = [pytest.mark.gl, pytest.mark.slow]

UNITS = {"facs": facs_clip(0), "speech": speech_turn_clip()}
HEADS = ("builtin", "ict")


def _detector() -> None:
    from app.landmarks.detect import DetectorMissing, backend

    try:
        backend()
    except DetectorMissing as e:
        pytest.skip(f"no landmark detector: {e}")


_LOOPS: dict[str, dict[str, tuple[object, object]]] = {}


@pytest.fixture(scope="session")
def gl_context() -> None:
    _detector()
    try:
        from app.render.context import headless_context

        headless_context()
    except Exception as e:  # no EGL here
        pytest.skip(f"no OpenGL context: {e}")


def _face(request: pytest.FixtureRequest, head: str) -> fc.Face:
    if head == "ict":
        face: fc.Face = request.getfixturevalue("ict_face")  # tests/conftest.py: rigged once a session
        return face
    return fc.default_face()


@pytest.fixture
def loops(request: pytest.FixtureRequest, gl_context: None,
          tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[object, object]]:
    """The head's units rendered and tracked back, once a session: {clip: (Clip, Tracked)}."""
    head = request.node.callspec.params.get("head", "builtin") if hasattr(request.node, "callspec") else "builtin"
    if head not in _LOOPS:
        from app.track.loop import closed_loop

        _LOOPS[head] = closed_loop(_face(request, head), UNITS, tmp_path_factory.mktemp(f"track_{head}"))
    return _LOOPS[head]


def _pair(loops, key: str, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    clip, got = loops[key]
    n = min(len(clip.times), len(got.times))
    i = fc.INDEX[name]
    return clip.times[:n], clip.states[:n, i], got.states[:n, i]


# Measured on this machine (480x360, 15 fps; the same numbers as docs/track.md, from
# ``scripts/make_doc_reference.py --measure-track``): where a target is missed, or met with no margin (a
# correlation under 0.95, a key error over 12 %, a head angle over 2.7 degrees), per (head, clip, control).
# The renderer's look (shading, wrinkles, bulges) moves these by a few hundredths, and so does where its
# passes run (the CPU's pictures differ from the shaders' by one level in a few pixels: half a degree of yaw).
CORR_MISSED: dict[tuple[str, str, str], float] = {
    ("builtin", "facs", "depressor_anguli_l"): 0.38, ("builtin", "facs", "depressor_anguli_r"): 0.8,
    ("builtin", "facs", "eyelid_r"): 0.94, ("builtin", "facs", "frontalis_inner_l"): 0.93,
    ("builtin", "facs", "frontalis_inner_r"): 0.68, ("builtin", "facs", "levator_labii_l"): 0.67,
    ("builtin", "facs", "levator_labii_nasi_l"): 0.65, ("builtin", "facs", "levator_labii_nasi_r"): 0.85,
    ("builtin", "facs", "levator_labii_r"): 0.82, ("builtin", "facs", "nasalis_l"): 0.0,
    ("builtin", "facs", "nasalis_r"): 0.0, ("builtin", "facs", "orbicularis_oculi_l"): 0.9,
    ("builtin", "facs", "orbicularis_oculi_r"): 0.94, ("builtin", "facs", "orbicularis_oris"): 0.89,
    ("builtin", "facs", "zygomatic_major_r"): 0.93, ("builtin", "speech", "eyelid_l"): 0.87,
    ("builtin", "speech", "eyelid_r"): 0.81, ("builtin", "speech", "jaw_open"): 0.75,
    ("builtin", "speech", "orbicularis_oris"): 0.59, ("ict", "facs", "depressor_anguli_l"): 0.29,
    ("ict", "facs", "depressor_anguli_r"): 0.0, ("ict", "facs", "frontalis_inner_l"): 0.5,
    ("ict", "facs", "frontalis_inner_r"): 0.0, ("ict", "facs", "levator_labii_l"): 0.11,
    ("ict", "facs", "levator_labii_nasi_l"): 0.15, ("ict", "facs", "levator_labii_nasi_r"): 0.49,
    ("ict", "facs", "levator_labii_r"): -0.18, ("ict", "facs", "nasalis_l"): 0.0,
    ("ict", "facs", "nasalis_r"): 0.0, ("ict", "facs", "orbicularis_oculi_l"): 0.78,
    ("ict", "facs", "orbicularis_oculi_r"): 0.92, ("ict", "facs", "orbicularis_oris"): 0.84,
    ("ict", "facs", "procerus"): 0.4, ("ict", "facs", "zygomatic_major_r"): 0.92,
    ("ict", "speech", "jaw_open"): 0.83, ("ict", "speech", "orbicularis_oris"): 0.55,
}
#: worst error at a key, % of the range
KEY_MISSED: dict[tuple[str, str, str], float] = {
    ("builtin", "facs", "eyelid_l"): 21.8, ("builtin", "facs", "eyelid_r"): 40.5,
    ("builtin", "facs", "zygomatic_major_l"): 33.1, ("builtin", "facs", "zygomatic_major_r"): 28.0,
    ("builtin", "speech", "eyelid_l"): 23.2, ("builtin", "speech", "eyelid_r"): 32.8,
    ("builtin", "speech", "jaw_open"): 18.3, ("ict", "facs", "eyelid_l"): 52.9,
    ("ict", "facs", "eyelid_r"): 65.3, ("ict", "facs", "zygomatic_major_l"): 53.2,
    ("ict", "facs", "zygomatic_major_r"): 63.8, ("ict", "speech", "eyelid_l"): 80.1,
    ("ict", "speech", "eyelid_r"): 72.0, ("ict", "speech", "jaw_open"): 18.0,
}
#: worst error over the frames, degrees
HEAD_MISSED: dict[tuple[str, str], float] = {
    ("builtin", "head_pitch"): 3.18, ("builtin", "head_yaw"): 3.44,
    ("ict", "head_pitch"): 3.23, ("ict", "head_yaw"): 3.35,
}
STILL_MISSED: dict[tuple[str, str], float] = {}  # worst spread at rest, % of a range: none


def _reason(measured: float, what: str, missed: bool) -> str:
    return f"measured {what} {measured:g}" + (" (the target missed)" if missed else ": met, with no margin")


def _cases(table: dict[tuple[str, str, str], float], what: str, missed: Any,
           names: tuple[str, ...] | None = None) -> list[Any]:
    out = []
    for head in HEADS:
        for k, unit in UNITS.items():
            for n in moved(unit):
                if names is not None and n not in names:
                    continue
                m = table.get((head, k, n))
                mark = () if m is None else pytest.mark.xfail(strict=False, reason=_reason(m, what, missed(m)))
                out.append(pytest.param(head, k, n, marks=mark, id=f"{head}-{k}-{n}"))
    return out


@pytest.mark.parametrize(("head", "key", "name"), _cases(CORR_MISSED, "correlation", lambda m: m < MIN_CORR))
def test_moved_control_correlates(loops, head: str, key: str, name: str) -> None:  # type: ignore[no-untyped-def]
    _, truth, got = _pair(loops, key, name)
    corr = corr_of(truth, got)
    assert corr >= MIN_CORR, f"{head} {key}: {name} correlates {corr:.2f}"


@pytest.mark.parametrize(("head", "key", "name"),
                         _cases(KEY_MISSED, "worst key error (% of the range)",
                                lambda m: m > 100 * KEY_TOL, KEY_CONTROLS))
def test_keys_within_15_percent(loops, head: str, key: str, name: str) -> None:  # type: ignore[no-untyped-def]
    times, truth, got = _pair(loops, key, name)
    err = key_error(times, truth, got, UNITS[key].times, name)
    assert err <= KEY_TOL, f"{head} {key}: {name} misses a key by {100 * err:.1f} % of its range"


@pytest.mark.parametrize(("head", "name"), [
    pytest.param(h, n, id=f"{h}-{n}", marks=() if (h, n) not in HEAD_MISSED else pytest.mark.xfail(
        strict=False, reason=_reason(HEAD_MISSED[(h, n)], "worst error (degrees)", HEAD_MISSED[(h, n)] > HEAD_TOL_DEG)))
    for h in HEADS for n in HEAD])
def test_head_turn_within_3_degrees(loops, head: str, name: str) -> None:  # type: ignore[no-untyped-def]
    """Every frame of the head turn during speech (yaw +-30, a 10 degree nod, 5 degrees of roll); this also
    checks the signs of the pose against the rig (a sign flip would miss by up to 60 degrees)."""
    _, truth, got = _pair(loops, "speech", name)
    err = head_error(truth, got)
    assert err <= HEAD_TOL_DEG, f"{head}: {name} misses by {err:.2f} degrees"


#: How much worse than its table a missed criterion may measure before the test below fails: its xfail
#: says what was measured, and this holds it there (a change that lost a control the tables call missed
#: would otherwise pass unseen). The renders' detector numbers move by a few hundredths with their look.
WORSE_CORR, WORSE_KEY, WORSE_DEG = 0.15, 5.0, 0.5


def _tabled() -> list[Any]:
    out = [pytest.param(h, k, n, "corr", v, id=f"{h}-{k}-{n}-corr") for (h, k, n), v in CORR_MISSED.items()]
    out += [pytest.param(h, k, n, "key", v, id=f"{h}-{k}-{n}-key") for (h, k, n), v in KEY_MISSED.items()]
    out += [pytest.param(h, "speech", n, "deg", v, id=f"{h}-{n}-deg") for (h, n), v in HEAD_MISSED.items()]
    return out


@pytest.mark.parametrize(("head", "key", "name", "kind", "table"), _tabled())
def test_a_missed_criterion_is_no_worse_than_its_table(loops, head: str, key: str, name: str, kind: str,  # type: ignore[no-untyped-def]
                                                       table: float) -> None:
    times, truth, got = _pair(loops, key, name)
    if kind == "corr":
        assert corr_of(truth, got) >= table - WORSE_CORR, f"{head} {key}: {name} correlates {corr_of(truth, got):.2f}"
    elif kind == "key":
        err = 100.0 * key_error(times, truth, got, UNITS[key].times, name)
        assert err <= table + WORSE_KEY, f"{head} {key}: {name} key error {err:.1f} %"
    else:
        assert head_error(truth, got) <= table + WORSE_DEG, f"{head}: {name} off by {head_error(truth, got):.2f} deg"


@pytest.mark.parametrize(("head", "key"), [
    pytest.param(h, k, id=f"{h}-{k}", marks=() if (h, k) not in STILL_MISSED else pytest.mark.xfail(
        strict=False, reason=_reason(STILL_MISSED[(h, k)], "spread at rest (% of a range)", True)))
    for h in HEADS for k in UNITS])
def test_still_stretch_stays_still(loops, head: str, key: str) -> None:  # type: ignore[no-untyped-def]
    """The first 0.45 s of each clip is the face at rest: no control drifts or jitters by more than 1 %
    of its range there."""
    clip, got = loops[key]
    worst, spread = still_spread(clip.times, clip.states, got.states)
    assert spread <= STILL_TOL, f"{head} {key}: {worst} moves {100 * spread:.2f} % at rest"


@pytest.mark.parametrize("head", HEADS)
@pytest.mark.parametrize("key", list(UNITS))
def test_provenance(loops, head: str, key: str) -> None:  # type: ignore[no-untyped-def]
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


def test_a_camera_take_is_recorded_then_tracked(loops, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    """The webcam path with a video standing in for the camera (OpenCV opens both alike): the worker
    records the take's frames at the source's rate, and the take is tracked as camera N."""
    from app.track import pipeline, stream

    clip, _ = loops["speech"]
    heads = []

    def record(index: int, path: Path, seconds: float) -> dict[str, object]:
        heads.append(stream.record_source(clip.path, path, seconds, f"camera {index}"))
        return heads[-1]

    monkeypatch.setattr(pipeline, "record_camera", record)
    got = pipeline.track_camera(0, fc.default_face(), 0.6, folder=tmp_path, fov_deg=CAMERA_FOV)
    assert heads[0]["frames"] == round(0.6 * FPS) and (heads[0]["width"], heads[0]["height"]) == SIZE
    assert (tmp_path / "camera-0.mp4").is_file()
    assert got.unit.provenance is not None and got.unit.provenance["track"]["source"] == "camera 0"
    assert len(got.times) == round(0.6 * FPS) and got.bridged == 0
    with pytest.raises(stream.VideoError, match="camera 0: a take is more than 0"):
        stream.record_source(clip.path, tmp_path / "t.mp4", 0.0, "camera 0")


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
                         "--start", "0.2", "--end", "2.0", "--name", "take1", "--neutral", "0.2")
    assert code == 0, se
    unit = fc.load_unit(out)
    assert unit.name == "take1" and unit.provenance["track"]["start"] == pytest.approx(0.2)
    assert unit.provenance["track"]["neutral"]["picked"] == "given"
    assert unit.provenance["track"]["neutral"]["start"] == pytest.approx(0.2)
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
