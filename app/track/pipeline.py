"""From landmarks over time to a motion unit (the steps are :mod:`facecore.track`'s module docstring).

:func:`track` runs the detector over a video or an image folder and hands the frames to
:func:`solve_frames`, which does the rest and can be called on its own (the studio's Track panel, tests
with recorded landmarks).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facecore.face import Face
from facecore.track import (
    OneEuro,
    TrackSolver,
    axis_units,
    bridge,
    facing,
    fapu_of,
    image_plane_displacement,
    image_plane_offsets,
    noise_level,
    pick_neutral,
    projection_rows,
    quiet_frames,
    refine_depth,
    similarity_fit,
    undo_perspective,
)
from facecore.units import Unit

from .layout import Layout, layout, to_points
from .stream import Frame, LandmarkStream, VideoError, record_camera

F64 = NDArray[np.float64]

#: Below this eye separation (pixels) Face Mesh's points are too coarse to read an expression from.
MIN_EYE_SEPARATION_PX = 20.0
#: The neutral stretch: this long (auto), or from the given time on.
NEUTRAL_WINDOW_S = 0.4
#: One Euro filter on the points in eye separations: 1 Hz at rest, opening up with speed (beta in
#: Hz per eye separation per second), so a 0.1 s blink passes.
MIN_CUTOFF_HZ = 1.5
BETA = 4.0
#: The cutoff of the filter's own speed estimate. One Euro's usual 1 Hz lets the speed of a 0.1 s blink
#: rise too late to open the filter (the lid then reads half shut at most).
SPEED_CUTOFF_HZ = 5.0
#: The lids' filter, on the lid gap over the neutral's (beta in Hz per gap per second): a blink (the
#: whole gap in about 0.1 s) passes at 20 Hz and more; its speed estimate is the frame-to-frame one.
LID_BETA = 2.0
LID_SPEED_CUTOFF_HZ = 50.0
#: The same for the head angles, beta in Hz per degree per second: a turn at 50 degrees/s passes at 26 Hz.
HEAD_BETA = 0.5
#: Gauss-Newton steps on the first frame (every later frame takes one, warm started).
FIRST_FRAME_STEPS = 8
#: The camera's vertical field of view when none is given: a webcam's or a phone's front camera.
DEFAULT_FOV_DEG = 50.0
#: Solve model-based in the image plane (:meth:`facecore.track.TrackSolver.step` with ``project``: the rig's
#: 3-D motion carried into the image through the head's pose) instead of on displacements read back into
#: the face's frame with depth 0. Exact on the rig's own projected points (every control recovered); on
#: the detector's points it measured mixed (speech on the built-in head: orbicularis_oris 0.63 -> 0.24;
#: on ICT: 0.61 -> 0.70, jaw 0.80 -> 0.82), so it is off. Measured again with the pose's slack and the
#: noise-scaled pull toward rest: orbicularis_oris in speech 0.60 -> 0.34 (built-in), 0.41 -> 0.59 (ICT),
#: the jaw 0.72 -> 0.69 and 0.76 -> 0.78; still mixed.
MODEL_BASED = False


@dataclass
class Tracked:
    """What tracking found: the unit, per-frame data and the counts its provenance reports."""

    unit: Unit
    times: F64  # (n,) seconds in the source
    states: F64  # (n, 39)
    found: NDArray[np.bool_]  # (n,) a face was detected in the frame (else bridged)
    neutral: tuple[float, float]  # seconds in the source
    eye_separation_px: float
    residual: F64  # (n,) worst solve residual per frame, mouth widths
    points_px: F64  # (n, k, 2) the feature points seen, image pixels (x right, y down; bridged frames too)
    fdps: tuple[str, ...]  # their names
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage (reported, never asserted)

    @property
    def bridged(self) -> int:
        return int((~self.found).sum())


def track(source: str | os.PathLike[str], face: Face, *, fps: float | None = None, start: float = 0.0,
          end: float | None = None, neutral: float | None = None, name: str | None = None,
          fov_deg: float | None = DEFAULT_FOV_DEG) -> Tracked:
    """Track the video file or image folder ``source`` onto ``face``; ``neutral``: the time (s) of the
    performer's neutral, or None to pick the most relaxed stretch."""
    path = Path(source)
    if not path.exists():
        raise VideoError(f"{source}: no such file or folder")
    if path.is_file() and path.stat().st_size == 0:
        raise VideoError(f"{source}: the file is empty")
    t0 = time.perf_counter()
    with LandmarkStream(path, fps=fps, start=start, end=end) as s:
        frames = list(s)
        width, height, rate = s.width, s.height, s.fps
    t1 = time.perf_counter()
    if not frames:
        raise VideoError(f"{source}: no frames between --start {start:g} s and --end "
                         f"{'the end' if end is None else f'{end:g} s'}")
    out = solve_frames(frames, width, height, face, neutral=neutral, source=str(source),
                       name=name or path.stem or "tracked", fps=rate, fov_deg=fov_deg)
    out.timings["detect_s"] = t1 - t0
    return out


def track_camera(index: int, face: Face, seconds: float, *, folder: str | os.PathLike[str],
                 neutral: float | None = None, name: str | None = None,
                 fov_deg: float | None = DEFAULT_FOV_DEG) -> Tracked:
    """Record ``seconds`` of camera ``index`` to ``folder/camera-N.mp4`` (the landmark worker's OpenCV),
    then track that take as any video (:func:`track`). Start the take with a second of relaxed face
    looking into the lens, for the automatic neutral."""
    path = Path(folder) / f"camera-{index}.mp4"
    record_camera(index, path, seconds)
    out = track(path, face, neutral=neutral, name=name or f"camera{index}", fov_deg=fov_deg)
    prov = out.unit.provenance["track"]  # type: ignore[index]
    prov["source"] = f"camera {index}"
    out.unit.description = f"tracked live from camera {index}"
    return out


def solve_frames(frames: Sequence[Frame], width: int, height: int, face: Face, *, neutral: float | None = None,
                 source: str = "<frames>", name: str = "tracked", fps: float = 25.0,
                 lay: Layout | None = None, fov_deg: float | None = None) -> Tracked:
    """The frames' landmarks -> :class:`Tracked` (steps 1-5 of :mod:`facecore.track`)."""
    t0 = time.perf_counter()
    lay = lay or layout()
    n = len(frames)
    times = np.array([f.time for f in frames], dtype=np.float64)
    lm = np.full((n, 478, 3), np.nan)
    for i, f in enumerate(frames):
        if f.landmarks is not None:
            lm[i] = f.landmarks
    pts = to_points(lm, width, height, lay)
    try:
        pts, found = bridge(pts)
    except Exception:
        raise VideoError(f"{source}: no face found in any of its {n} frame(s)") from None
    r35, r36 = lay.row("3.5"), lay.row("3.6")
    es = float(np.median(np.linalg.norm(pts[found, r35] - pts[found, r36], axis=1)))
    if not es >= MIN_EYE_SEPARATION_PX:
        raise VideoError(f"{source}: the face is too small ({es:.0f} px between the pupils; tracking needs "
                         f"at least {MIN_EYE_SEPARATION_PX:.0f} px, about a {4 * MIN_EYE_SEPARATION_PX:.0f} px "
                         f"wide face)")
    # 1. In eye separations. (The filter runs on what is left once the pose is out, step 4: filtering
    #    the points themselves would drag every expression point behind a fast head turn.)
    p = pts / es
    st = lay.stable
    centre = np.array([0.5 * width, -0.5 * height, 0.0]) / es
    focal = (0.5 * height / np.tan(np.radians(0.5 * fov_deg))) / es if fov_deg else None
    if focal is not None:
        # The camera is a pinhole, the maths below weak perspective: the difference (a nose 10 % larger
        # than the ears, a turned head's near side larger than its far side, a face off the axis seen
        # turned) is taken out first. Measured on the closed loops: the ICT head's worst yaw error
        # 7.4 -> 5.6 degrees, the built-in head's speech jaw 0.67 -> 0.72 (its yaw 3.1 -> 4.1).
        p = undo_perspective(p, centre, focal, st)
    fdp_rows = np.arange(len(lay.fdps))
    # 2. A rough pose against the first frame with a face, for picking the neutral.
    ref = p[int(np.argmax(found))]
    rough = np.empty_like(p)
    for i in range(n):
        s, rot, t = similarity_fit(p[i, st], ref[st])
        rough[i] = s * p[i] @ rot.T + t
    # 3. The neutral stretch.
    if neutral is None:
        turn = facing(p[:, lay.row("3.7")], p[:, lay.row("3.8")])
        a, b = pick_neutral(rough[:, fdp_rows], times, scale=1.0, mouth=(lay.row("2.2"), lay.row("2.3")),
                            window_s=NEUTRAL_WINDOW_S, turn=turn)
    else:
        inside = np.flatnonzero((times >= neutral - 1e-9) & (times < neutral + NEUTRAL_WINDOW_S))
        if not len(inside):
            raise VideoError(f"{source}: --neutral {neutral:g} s is outside the tracked frames "
                             f"({times[0]:.3f}..{times[-1]:.3f} s)")
        a, b = int(inside[0]), int(inside[-1]) + 1
    mid = p[(a + b) // 2]
    acc = np.zeros_like(mid)
    for i in range(a, b):
        s, rot, t = similarity_fit(p[i, st], mid[st])
        acc += s * p[i] @ rot.T + t
    neut = acc / (b - a)
    # 4. Pose per frame against the neutral; the pose taken out. The displacements are read in the image
    #    plane.
    disp = np.empty_like(p)
    poses = [similarity_fit(neut[st], p[i, st]) for i in range(n)]
    # The head's rotation from the whole upper face (lay.head): more points, less of the detector's error
    # on each; the expression is read through the stable points' pose above (layout.HEAD_POSE says why).
    head_rots = [similarity_fit(neut[lay.head], p[i, lay.head])[1] for i in range(n)]
    # The detector's depth of the neutral, corrected where the head's turning shows it wrong.
    neut = neut.copy()
    neut[:, 2] += refine_depth(p, neut, poses)
    seen = np.empty((n, len(neut), 2))
    for i, (s, rot, t) in enumerate(poses):
        disp[i] = image_plane_displacement(p[i], neut, s, rot, t)
        seen[i] = image_plane_offsets(p[i], neut, s, rot, t)
    # 5. Retarget and solve. The solver's thresholds follow the take's noise (the detector's jitter on the
    #    points, the irises and the lid gaps, before the filters), so a noisy webcam take stays as still as
    #    a render. It is read on the stillest frames (on the feature points' motion): over the whole clip
    #    the face's own motion (a turn, speech) would count as noise and blunt the solve where it moves.
    perf = fapu_of({k: neut[lay.row(k)] for k in ("3.5", "3.6", "9.15", "2.2", "8.3", "8.4")})
    gap0 = np.array([(neut[e[:, 0], 1] - neut[e[:, 1], 1]).mean() for e in lay.lids])
    gaps = gap0[None, :] + np.stack([(disp[:, e[:, 0], 1] - disp[:, e[:, 1], 1]).mean(axis=1) for e in lay.lids],
                                    axis=1)
    lid = gaps / np.maximum(gap0, 1e-9)
    irises = [lay.row("3.5"), lay.row("3.6")]
    still = quiet_frames(disp[:, fdp_rows, :2], found)
    ts = TrackSolver(face, lay.fdps, noise=noise_level(disp[:, fdp_rows, :2], found, still) / perf["MW"],
                     iris_noise=noise_level(disp[:, irises, :2], found, still) / perf["MW"],
                     lid_noise=noise_level(lid, found, still))
    angles = np.array([ts.head_angles(rot) for rot in head_rots])
    # The One Euro filters: on the displacements (eye separations) and on the head angles (degrees).
    f_disp = OneEuro(MIN_CUTOFF_HZ, BETA, SPEED_CUTOFF_HZ)
    f_head = OneEuro(MIN_CUTOFF_HZ, HEAD_BETA, SPEED_CUTOFF_HZ)
    f_seen = OneEuro(MIN_CUTOFF_HZ, BETA, SPEED_CUTOFF_HZ)
    for i in range(n):
        disp[i] = f_disp(disp[i], times[i])
        seen[i] = f_seen(seen[i], times[i])
        angles[i] = f_head(angles[i], times[i])
    rows = np.array([lay.row(k) for k in ts.ids])
    factor = axis_units(ts.ids, perf, ts.fapu)
    # The lids get a filter of their own, on the gap fraction: a blink closes the whole gap in a frame or
    # two, far faster than any other motion of the face, and the points' filter would halve it.
    f_lid = OneEuro(MIN_CUTOFF_HZ, LID_BETA, LID_SPEED_CUTOFF_HZ)
    for i in range(n):
        lid[i] = f_lid(lid[i], times[i])
    states = np.zeros((n, 39))
    residual = np.zeros(n)
    prev = np.zeros(39)
    t_solve = time.perf_counter()
    for i in range(n):
        # One Gauss-Newton step a frame from the last frame's state; the first frame, which has no last
        # frame, gets the steps it needs to settle (else the clip would start with a transient).
        for _ in range(FIRST_FRAME_STEPS if i == 0 else 1):
            if MODEL_BASED:
                g = np.sqrt(factor[:, 0] * factor[:, 1])[:, None]
                step = ts.step(seen[i, rows] * g, lid[i], prev, tuple(angles[i]),
                               project=projection_rows(poses[i][1], factor))
            else:
                step = ts.step(disp[i, rows] * factor, lid[i], prev, tuple(angles[i]))
            prev = step.state
        states[i], residual[i] = step.state, step.residual
    t_end = time.perf_counter()
    t_rel = np.round(times - times[0], 9)
    prov: dict[str, Any] = {
        "track": {
            "source": os.path.basename(source) or source,
            "detector": "MediaPipe Face Mesh 0.10.21 (478 landmarks, refined irises)",
            "frames": n, "detected": int(found.sum()), "bridged": int((~found).sum()),
            "fps": float(fps), "start": float(times[0]), "end": float(times[-1]),
            "size": [int(width), int(height)],
            "neutral": {"start": float(times[a]), "end": float(times[b - 1]),
                        "picked": "auto" if neutral is None else "given"},
            "face": face.name,
        }
    }
    unit = Unit(t_rel if n > 1 else np.array([0.0]), states, "linear", name=name,
                description=f"tracked from {os.path.basename(source) or source}", provenance=prov)
    seen = pts[:, :len(lay.fdps), :2] * np.array([1.0, -1.0])
    return Tracked(unit, times, states, found, (float(times[a]), float(times[b - 1])), es, residual, seen, lay.fdps,
                   {"prepare_s": t_solve - t0, "solve_s": t_end - t_solve, "frames": float(n)})
