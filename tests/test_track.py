"""Tracking maths without the detector (facecore.track, app.track.pipeline on given landmarks): the pose
fit and its signs against the rig, the filter, bridging, the neutral pick, the per-frame solve."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.solve import solver_for
from facecore.track import (
    OneEuro,
    TrackSolver,
    bridge,
    head_angles,
    head_rotation,
    image_plane_displacement,
    noise_level,
    pick_neutral,
    projection_rows,
    quiet_frames,
    ray_rotation,
    refine_depth,
    similarity_fit,
    undo_perspective,
)


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


def test_similarity_fit_recovers_a_transform() -> None:
    rng = np.random.default_rng(1)
    src = rng.normal(size=(12, 3))
    rot = head_rotation(20.0, -10.0, 5.0)
    dst = 1.7 * src @ rot.T + [3.0, -1.0, 2.0]
    s, r, t = similarity_fit(src, dst)
    assert s == pytest.approx(1.7) and np.allclose(r, rot) and np.allclose(t, [3.0, -1.0, 2.0])


@pytest.mark.parametrize("angles", [(25.0, 0.0, 0.0), (0.0, 12.0, 0.0), (0.0, 0.0, -8.0), (-20.0, 8.0, 4.0)])
def test_head_angles_match_the_rig(head: fc.Face, angles: tuple[float, float, float]) -> None:
    """Turn the rig's head by known angles, fit the rest feature points to the turned ones: the angles
    come back with their signs (SPEC: + yaw toward the subject's left, + pitch nods down)."""
    assert head_angles(head_rotation(*angles)) == pytest.approx(angles)
    s = solver_for(head)
    r = fc.from_mapping({"head_yaw": angles[0], "head_pitch": angles[1], "head_roll": angles[2]})
    face_ids = [i for i, k in enumerate(s.ids) if k.split(".")[0] in ("3", "4", "9")]  # on the head
    _, rot, _ = similarity_fit(s.rest[face_ids], s.points(r)[face_ids])
    from app.track.layout import layout

    assert TrackSolver(head, layout().fdps).head_angles(rot) == pytest.approx(angles, abs=0.01)
    if angles[0] > 0:  # the nose tip moves to +x, the subject's left
        assert s.points(r)[s.index["9.3"], 0] > s.rest[s.index["9.3"], 0]


def test_ray_rotation_off_axis_looks_turned() -> None:
    assert np.allclose(ray_rotation([0.0, 0.0], 500.0), np.eye(3))
    yaw, pitch, roll = head_angles(ray_rotation([100.0, 0.0], 500.0))
    assert yaw == pytest.approx(np.degrees(np.arctan(100 / 500))) and abs(pitch) < 1e-9 and abs(roll) < 1e-9


def test_image_plane_displacement_and_depth_refinement() -> None:
    rng = np.random.default_rng(2)
    neutral = rng.normal(size=(10, 3))
    wrong = neutral.copy()
    wrong[:, 2] += rng.normal(scale=0.3, size=10)  # the detector's depth is off
    obs, poses = [], []
    for yaw in np.linspace(-25, 25, 11):
        rot = head_rotation(yaw, 0.3 * yaw, 0.0)
        obs.append(2.0 * neutral @ rot.T + [1.0, 2.0, 0.0])
        poses.append((2.0, rot, np.array([1.0, 2.0, 0.0])))
    obs_a = np.array(obs)
    fixed = wrong.copy()
    fixed[:, 2] += refine_depth(obs_a, wrong, poses, ridge_deg=0.1)
    assert np.abs(fixed[:, 2] - neutral[:, 2]).max() < 0.01
    d = np.zeros_like(neutral)
    d[3] = [0.2, -0.1, 0.0]
    s, rot, t = poses[2]
    seen = s * (neutral + d) @ rot.T + t
    assert np.allclose(image_plane_displacement(seen, neutral, s, rot, t), d)


def test_one_euro_still_at_rest_and_quick_on_a_blink() -> None:
    rng = np.random.default_rng(3)
    f = OneEuro(1.5, 4.0)
    dt = 1 / 25
    rest = [f(0.01 * rng.normal(), k * dt) for k in range(50)]
    assert np.std(rest[10:]) < 0.5 * 0.01  # half the raw noise's
    f = OneEuro(1.5, 4.0)
    ys = [f(0.0 if k < 10 else 0.3, k * dt) for k in range(14)]
    assert ys[11] > 0.2  # two frames after a step of 0.3 (a lid closing) most of it is there


def test_bridge_fills_gaps_and_counts() -> None:
    p = np.arange(5 * 2 * 3, dtype=float).reshape(5, 2, 3)
    p[[0, 2]] = np.nan
    out, found = bridge(p)
    assert list(found) == [False, True, False, True, True]
    assert np.allclose(out[0], out[1]) and np.allclose(out[2], 0.5 * (out[1] + out[3]))
    with pytest.raises(fc.MienError):
        bridge(np.full((3, 2, 3), np.nan))


def test_pick_neutral_finds_the_relaxed_stretch() -> None:
    t = np.arange(40) / 20.0
    shapes = np.zeros((40, 3, 3))
    shapes[:15, 2, 1] = -0.5  # mouth open (row 2 the lower lip, row 1 the upper)
    shapes[30:, 0, 0] = np.sin(np.arange(10))  # moving
    a, b = pick_neutral(shapes, t, scale=1.0, mouth=(1, 2), window_s=0.4)
    assert a >= 15 and b <= 30


def test_track_solver_round_trip(head: fc.Face) -> None:
    """Displacements the rig itself makes come back as the state that made them, frame by frame from a
    warm start (the lids from their gap), within 10 % of each range; the pull toward rest that keeps
    noise from waking the muscles picks which move, and those are fitted again without it, so even the
    brows (which it would shrink most) come back at their size."""
    from app.track.layout import layout

    ts = TrackSolver(head, layout().fdps)
    want = fc.from_mapping({"jaw_open": 0.4, "zygomatic_major_l": 0.2, "zygomatic_major_r": 0.2,
                            "frontalis_inner_l": 0.2, "frontalis_inner_r": 0.2, "eye_yaw_l": 10, "eye_yaw_r": 10})
    d = ts._forward(want)[:ts.k] - ts.rest
    r = np.zeros(39)
    for _ in range(8):
        r = ts.step(d, [1.0, 1.0], r, (5.0, -3.0, 1.0)).state
    for name in ("jaw_open", "zygomatic_major_l", "eye_yaw_l"):
        i = fc.INDEX[name]
        assert abs(r[i] - want[i]) < 0.1 * fc.SPAN[i], name
    # A muscle that moves few points far (the brows: frontalis 0.2 moves 4.1 by 3 mm), which the pull
    # toward rest alone would shrink most.
    brow = fc.INDEX["frontalis_inner_l"]
    assert r[brow] == pytest.approx(want[brow], abs=0.02)
    assert r[fc.INDEX["head_yaw"]] == 5.0 and r[fc.INDEX["eyelid_l"]] == 0.0
    shut = ts.step(d, [0.0, 1.0], r).state
    assert shut[fc.INDEX["eyelid_l"]] > 0.9 and shut[fc.INDEX["eyelid_r"]] < 0.05


def test_a_pose_error_left_by_the_fit_is_not_read_as_expression(head: fc.Face) -> None:
    """What a pose fit leaves on a turned head (the whole face lifted by 2 mm, on top of an expression)
    is taken up by the solve's slack: the expression comes back within 3 % of each range; without the
    slack it does not (the brows and the jaw take the lift)."""
    from app.track.layout import layout

    ts = TrackSolver(head, layout().fdps)
    want = fc.from_mapping({"jaw_open": 0.3, "zygomatic_major_l": 0.15, "zygomatic_major_r": 0.15,
                            "frontalis_inner_l": 0.2, "frontalis_inner_r": 0.2})
    d = ts._forward(want)[:ts.k] - ts.rest + [0.0, 0.002, 0.0]
    names = ("jaw_open", "zygomatic_major_l", "frontalis_inner_l")
    got = {}
    for slack in (True, False):
        with pytest.MonkeyPatch.context() as monkey:
            monkey.setattr(fc.track, "POSE_SLACK", slack)
            r = np.zeros(39)
            for _ in range(10):
                r = ts.step(d, [1.0, 1.0], r).state
        got[slack] = {n: abs(r[fc.INDEX[n]] - want[fc.INDEX[n]]) / fc.SPAN[fc.INDEX[n]] for n in names}
    assert max(got[True].values()) < 0.03, got[True]
    assert max(got[False].values()) > 0.1, got[False]


def test_a_gaze_back_at_straight_ahead_can_look_the_other_way(head: fc.Face) -> None:
    """The eyes' pull toward straight ahead has a kink at 0: a gaze that comes back to 0 leaves it again
    on whichever side the eyes look (the step picks the side the data pulls to). Right, ahead, left, up,
    ahead, down, each held a few frames, all come back."""
    from app.track.layout import layout

    ts = TrackSolver(head, layout().fdps)
    r = np.zeros(39)
    for yaw, pitch in ((10.0, 0.0), (0.0, 0.0), (-10.0, 0.0), (0.0, 8.0), (0.0, 0.0), (0.0, -8.0)):
        want = fc.from_mapping({"eye_yaw_l": yaw, "eye_yaw_r": yaw, "eye_pitch_l": pitch, "eye_pitch_r": pitch})
        d = ts._forward(want)[:ts.k] - ts.rest
        for _ in range(6):
            r = ts.step(d, [1.0, 1.0], r).state
        for name in ("eye_yaw_l", "eye_yaw_r", "eye_pitch_l", "eye_pitch_r"):
            assert r[fc.INDEX[name]] == pytest.approx(want[fc.INDEX[name]], abs=1.0), (yaw, pitch, name)


def test_model_based_step_recovers_a_turned_face(head: fc.Face) -> None:
    """What the camera sees the rig's own points do on a head turned 30 degrees (the depth part of each
    motion showing as sideways motion) comes back as the state that made it, through the image-plane step
    (``project``): exactly, with no pull toward rest."""
    from app.track.layout import layout

    ts = TrackSolver(head, layout().fdps, sparsity=0.0)
    want = fc.from_mapping({"jaw_open": 0.3, "zygomatic_major_l": 0.4, "orbicularis_oris": 0.3})
    rot = ts.head_frame @ head_rotation(30.0, -5.0, 0.0) @ ts.head_frame.T
    factor = np.full((ts.k, 3), 1.0)
    pm = projection_rows(rot, factor)
    seen = np.einsum("kab,kb->ka", pm, ts._forward(want)[:ts.k] - ts.rest)
    r = np.zeros(39)
    for _ in range(10):
        r = ts.step(seen, [1.0, 1.0], r, project=pm).state
    for name in ("jaw_open", "zygomatic_major_l", "orbicularis_oris"):
        assert r[fc.INDEX[name]] == pytest.approx(want[fc.INDEX[name]], abs=0.02), name
    with pytest.raises(fc.MienError, match="image-plane step"):
        ts.step(seen[:3], [1.0, 1.0], r, project=pm)


def test_undo_perspective_makes_a_pinhole_view_weak_perspective() -> None:
    """A face seen through a pinhole camera (off the axis, nose nearer than the ears): once undone, the
    image is the weak-perspective one, a scaled copy of the face's x, y about the face's own depth."""
    rng = np.random.default_rng(5)
    face = rng.normal(scale=0.05, size=(20, 3))  # metres, z toward the camera
    at = np.array([0.08, -0.03, -0.6])  # the face's centre before the camera
    focal = 800.0
    cam = face + at
    img = focal * cam[:, :2] / -cam[:, 2:3]  # pinhole, pixels from the optical centre
    dist = -(at[2] + face[:, 2].mean())  # the face's (its points' mean) distance
    z_img = focal * face[:, 2] / dist  # the detector's relative depth, in the image's scale
    pts = np.concatenate([img, z_img[:, None]], axis=1)[None]
    weak = undo_perspective(pts, [0.0, 0.0], focal, np.arange(20))[0]
    want = focal * (face[:, :2] + at[:2]) / dist  # one scale for every point
    err = np.abs(weak[:, :2] - want).max()
    raw = np.abs(img - want).max()
    assert err < 1e-9 * focal and raw > 5.0, (err, raw)  # exact; the pinhole's differs by pixels


def test_noise_level_reads_the_white_noise_under_a_moving_face() -> None:
    """The take's noise is read under the face's own motion (a slow sway of every point, a blink of four
    of them) to within 15 %, bridged frames (straight lines, no noise) left out when they are marked; the
    standard deviation of the frame-to-frame steps, which the motion inflates, reads the quieter take 1.5x
    too high or worse; and a face moving all the while for most of the take is read on its stillest
    frames."""
    rng = np.random.default_rng(3)
    t = np.arange(150) / 15.0
    motion = 0.05 * np.sin(2 * np.pi * 0.5 * t)[:, None, None] * rng.uniform(-1.0, 1.0, (1, 40, 2))
    motion[60:63, :4, 1] -= 0.3  # a blink: the lid points drop for three frames
    for sigma in (0.003, 0.01):
        x = motion + rng.normal(0.0, sigma, motion.shape)
        assert noise_level(x) == pytest.approx(sigma, rel=0.15)
        naive = float(np.diff(x, axis=0).std() / np.sqrt(2.0))
        assert sigma > 0.005 or naive > 1.5 * sigma
        bridged = x.copy()
        gone = np.zeros(len(x), dtype=bool)
        gone[20:80] = True  # frames without a face, filled in by straight lines as bridge() does
        bridged[20:80] = x[19] + (x[80] - x[19]) * (np.arange(1, 61) / 61.0)[:, None, None]
        assert noise_level(bridged, ~gone) == pytest.approx(sigma, rel=0.15)
        assert noise_level(bridged) < 0.8 * sigma  # unmarked, the straight lines read as no noise
    assert noise_level(motion) < 0.15 * 0.003 and noise_level(x[:2]) == 0.0  # the motion alone: next to none
    # A face that moves all the while for most of the take (speech: every point, 6 Hz): read over the
    # whole take the motion counts as noise; on the stillest frames of the take it does not.
    speech = motion.copy()
    speech[40:140] += 0.02 * np.sin(2 * np.pi * 6.0 * t[40:140])[:, None, None] * rng.uniform(-1.0, 1.0, (1, 40, 2))
    x = speech + rng.normal(0.0, 0.003, speech.shape)
    still = quiet_frames(x)
    assert noise_level(x) > 1.5 * 0.003 and still[:40].mean() > 0.7 and still[45:135].mean() < 0.1
    assert noise_level(x, None, still) == pytest.approx(0.003, rel=0.2)


def test_a_noisy_take_stays_still_with_its_noise_measured(head: fc.Face) -> None:
    """A still face seen through a noisy detector (white noise of 1 % of the mouth width on every point
    and 5 % on the lid gaps, three times that on the irises: a webcam's rather than a render's), filtered as
    the pipeline filters it: solved with the noise the take measures on itself (as the pipeline does),
    no control moves by 1 % of its range (the gaze included); with a render's thresholds the noise wakes
    muscles. The thresholds grow with the noise, from their floors."""
    from app.track import pipeline as pl
    from app.track.layout import layout

    ids = layout().fdps
    sd, sd_lid = 0.01, 0.05
    quiet = TrackSolver(head, ids)
    rng = np.random.default_rng(11)
    frames, fps = 45, 15.0
    raw = np.concatenate([rng.normal(0.0, sd * quiet.mw, (frames, quiet.k, 2)), np.zeros((frames, quiet.k, 1))],
                         axis=2)
    raw[:, quiet.pupil_rows] *= 3.0  # the irises, read from a few pixels each, jitter more
    raw_lids = 1.0 + rng.normal(0.0, sd_lid, (frames, 2))
    # what the pipeline measures (step 5): on the stillest frames, in mouth widths
    still = quiet_frames(raw[:, :, :2])
    noise = noise_level(raw[:, :, :2], None, still) / quiet.mw
    iris = noise_level(raw[:, quiet.pupil_rows, :2], None, still) / quiet.mw
    lid = noise_level(raw_lids, None, still)
    assert noise == pytest.approx(sd, rel=0.25) and iris == pytest.approx(3.0 * sd, rel=0.3)
    assert lid == pytest.approx(sd_lid, rel=0.3)
    loud = TrackSolver(head, ids, noise=noise, lid_noise=lid, iris_noise=iris)
    assert quiet.sparsity == fc.track.SPARSITY and quiet.deadband == fc.track.LID_DEADBAND
    assert loud.sparsity == pytest.approx(fc.track.NOISE_SPARSITY * noise) and loud.sparsity > quiet.sparsity
    assert loud.deadband == pytest.approx(fc.track.NOISE_LID * lid) and loud.deadband > quiet.deadband
    f_pts = OneEuro(pl.MIN_CUTOFF_HZ, pl.BETA, pl.SPEED_CUTOFF_HZ)
    f_lid = OneEuro(pl.MIN_CUTOFF_HZ, pl.LID_BETA, pl.LID_SPEED_CUTOFF_HZ)
    d = [f_pts(x, i / fps) for i, x in enumerate(raw)]
    lids = [f_lid(x, i / fps) for i, x in enumerate(raw_lids)]
    spread = {}
    for name, ts in (("quiet", quiet), ("loud", loud)):
        r, states = np.zeros(39), []
        for i in range(frames):
            r = ts.step(d[i], lids[i], r).state
            states.append(r)
        spread[name] = float((np.ptp(np.array(states), axis=0) / fc.SPAN).max())
    assert spread["loud"] < 0.01 < spread["quiet"], spread


def _turned(lm: np.ndarray, rot: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Face Mesh landmarks (normalised, y down) turned rigidly by ``rot`` (camera axes) about their
    centre, as a weak-perspective camera sees it."""
    w, h = size
    px = lm * np.array([w, -h, -w])  # pixels, y up, z toward the camera
    c = px.mean(axis=0)
    out: np.ndarray = ((px - c) @ rot.T + c) / np.array([w, -h, -w])
    return out


def test_the_head_turn_is_read_from_the_whole_upper_face(head: fc.Face) -> None:
    """A performer's head turning while the mouth opens: through the whole pipeline the head's angles are
    those of a still mouth, and within the filter's lag of the turn; and with the detector's own error on each
    point, the upper face's 179 points read the turn closer than the 12 stable points
    alone, through the same pipeline (what the closed loops measure as a degree of yaw)."""
    from pathlib import Path

    from app.track.layout import layout
    from app.track.pipeline import solve_frames
    from app.track.stream import Frame

    size = (480, 360)
    neutral = np.load(Path(__file__).parent / "data" / "facemesh_neutral.npy").astype(np.float64)
    lay = layout()
    ts = TrackSolver(head, lay.fdps)
    mouth = [0, 13, 14, 17, 37, 39, 40, 61, 78, 84, 87, 91, 146, 178, 181, 185, 191, 267, 269, 270, 291, 308,
             314, 317, 321, 375, 402, 405, 409, 415, 152, 148, 176, 149, 150, 377, 400, 378, 379, 199, 175]
    idx = [fc.INDEX[n] for n in ("head_yaw", "head_pitch", "head_roll")]
    angles = {}
    for speaking in (False, True):
        frames, want = [], []
        for k in range(40):
            a = 0.0 if k < 12 else 25.0 * np.sin(np.pi * (k - 12) / 28.0)
            rot = ts.head_frame @ head_rotation(a, 0.3 * a, -0.15 * a) @ ts.head_frame.T
            lm = neutral.copy()
            if speaking:  # the jaw opening and closing, its points down by up to 3.6 pixels
                lm[mouth, 1] += 0.01 * (k >= 12) * np.sin(np.pi * (k - 12) / 7.0) ** 2
            frames.append(Frame(k, k / 15.0, _turned(lm, rot, size)))
            want.append(ts.head_angles(rot))
        angles[speaking] = solve_frames(frames, *size, head, fps=15.0, fov_deg=None).states[:, idx]
        # within the head filter's lag at the fastest turn (40 degrees a second)
        assert np.abs(angles[speaking] - np.array(want)).max() < 0.5
    assert np.abs(angles[True] - angles[False]).max() < 1e-9  # the mouth's motion is not in them
    # The detector's error, independent per point (a pixel's worth), through the whole pipeline: the angles
    # read from the upper face against the same pipeline reading them from the stable points alone.
    import dataclasses

    rng = np.random.default_rng(2)
    frames, want = [], []
    for k in range(40):
        a = 0.0 if k < 12 else 20.0 * min(1.0, (k - 12) / 6.0)
        rot = ts.head_frame @ head_rotation(a, 0.25 * a, -0.15 * a) @ ts.head_frame.T
        noisy = _turned(neutral, rot, size) + rng.normal(0.0, 1.0 / size[0], neutral.shape)
        frames.append(Frame(k, k / 15.0, noisy))
        want.append(ts.head_angles(rot))
    worst = {}
    for name, read in (("stable", dataclasses.replace(lay, head=lay.stable)), ("upper face", lay)):
        got = solve_frames(frames, *size, head, fps=15.0, fov_deg=None, lay=read).states[:, idx]
        worst[name] = float(np.abs(got - np.array(want))[20:].max())  # once the turn is held
    assert worst["upper face"] < 0.75 * worst["stable"], worst


def test_a_rig_whose_lid_points_ignore_the_eyelid_reads_the_gap_directly(head: fc.Face) -> None:
    """A lid curve that does not fall (the rig's eyelid does not move its lid points) would read every
    narrowing as a shut lid; the gap's fraction is then read as the closure."""
    from app.track.layout import layout

    ts = TrackSolver(head, layout().fdps)
    ts.gap_curve = [1.0 - ts.closure, 1.0 - ts.closure]
    r = ts.step(np.zeros((ts.k, 3)), [0.7, 1.0], np.zeros(39)).state
    assert r[fc.INDEX["eyelid_l"]] == pytest.approx(0.3 - 0.02, abs=0.03)  # less the dead band
    assert r[fc.INDEX["eyelid_r"]] == 0.0


# ----------------------------------------------------------------------------------- the live webcam

def test_no_camera_is_one_line_naming_it(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``mien track --camera N`` where camera N does not exist: one line naming it and why, exit 2,
    nothing written; the studio's Webcam button gets the same reason (and is greyed out with it)."""
    import contextlib
    import io

    from app.cli import main
    from app.track import stream

    monkeypatch.setattr("app.track.stream.os.path.exists", lambda p: not str(p).startswith("/dev/video"))
    monkeypatch.setattr("app.track.stream.sys.platform", "linux")
    assert stream.camera_reason(3) is not None and "/dev/video3" in str(stream.camera_reason(3))
    assert "0 or more" in str(stream.camera_reason(-1))
    out = tmp_path / "take.yaml"
    for args, expect in ((["--camera", "3"], "camera 3: no such camera (no /dev/video3"),
                         (["--camera", "0", "clip.mp4"], "not both"), ([], "or --camera N")):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            assert main(["track", *args, "-o", str(out)]) == 2
        assert len(err.getvalue().strip().splitlines()) == 1 and expect in err.getvalue(), err.getvalue()
        assert not out.exists()
    with pytest.raises(stream.VideoError, match="camera 3: no such camera"):
        stream.record_camera(3, tmp_path / "x.mp4", 1.0)
    monkeypatch.setattr("app.track.stream.os.path.exists", lambda p: True)
    assert stream.camera_reason(0) is None


def test_the_studio_webcam_button_says_why(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("imgui_bundle")
    from app.studio.document import Document
    from app.studio.panels import track as panel
    from app.studio.state import StudioState
    from app.track import stream

    monkeypatch.setattr(stream, "camera_reason", lambda index=0: f"camera {index}: no such camera (test)")
    st = StudioState(Document(fc.default_face(), None), screenshot_mode=True)
    assert panel.camera_reason() == "camera 0: no such camera (test)"
    panel.open_camera(st)
    assert st.track is not None and not st.track.busy and st.track.message == "camera 0: no such camera (test)"


def _frames(scale: float) -> list:  # type: ignore[type-arg]
    """Face Mesh-like landmarks: the rig's own feature points projected, at ``scale`` of the image."""
    from app.track.stream import Frame

    lm = np.zeros((478, 3))
    lm[:, :2] = 0.5 + scale * np.random.default_rng(4).normal(size=(478, 2))
    return [Frame(k, k / 25.0, lm.copy()) for k in range(5)]


def test_face_too_small_and_no_face(head: fc.Face) -> None:
    from app.track.pipeline import solve_frames
    from app.track.stream import Frame, VideoError

    with pytest.raises(VideoError, match="too small"):
        solve_frames(_frames(0.005), 640, 480, head, source="tiny.mp4")
    with pytest.raises(VideoError, match="no face found in any of its 3 frame"):
        solve_frames([Frame(k, k / 25, None) for k in range(3)], 640, 480, head, source="blank.mp4")
