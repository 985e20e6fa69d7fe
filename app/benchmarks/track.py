"""Performance capture (issue 14): ``mien track`` end to end on a rendered 640x480 clip, the decode +
detect stage alone, and the per-frame solve. Needs the detector (``MIEN_LANDMARK_PYTHON``) and EGL for the
clip; without them the group reports why and the other groups still run."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from . import BenchContext, Row

SIZE = (640, 480)
FPS = 25.0


def rows(ctx: BenchContext) -> list[Row]:
    import facecore as fc
    from app.landmarks.detect import backend
    from app.track.clips import render_clip, speech_turn_clip
    from app.track.layout import layout
    from app.track.pipeline import track
    from app.track.stream import LandmarkStream
    from facecore.track import TrackSolver

    backend()  # raises DetectorMissing with the install hint
    face = fc.default_face()
    out: list[Row] = []
    # 1. The solve step alone: warm start, the rig's own displacements plus detector-like noise.
    ts = TrackSolver(face, layout().fdps)
    rng = np.random.default_rng(0)
    n = ctx.repeat(300, 60)
    times = []
    r = np.zeros(fc.N_CONTROLS)
    for k in range(n):
        t = k / FPS
        smile = 0.15 * max(0.0, np.sin(t))
        want = fc.from_mapping({"jaw_open": 0.4 * max(0.0, np.sin(3 * t)), "zygomatic_major_l": smile,
                                "zygomatic_major_r": smile, "eye_yaw_l": 10 * np.sin(t), "eye_yaw_r": 10 * np.sin(t)})
        d = ts._forward(want)[:ts.k] - ts.rest + rng.normal(0.0, 2e-4, (ts.k, 3))
        t0 = time.perf_counter()
        r = ts.step(d, [1.0, 1.0], r).state
        times.append(time.perf_counter() - t0)
    out.append(Row("track solve step median (built-in head)", 1e3 * float(np.median(times)), "ms",
                   f"{n} frames, 0.2 mm noise; target <= 2 ms"))
    out.append(Row("track solve step p90 (built-in head)", 1e3 * float(np.percentile(times, 90)), "ms", ""))
    # 2. A clip: a head turn during speech, rendered at 640x480.
    with tempfile.TemporaryDirectory(prefix="mien-bench-track-") as tmp:
        path = Path(tmp) / "clip.mp4"
        unit = speech_turn_clip(rest=0.5, duration=ctx.repeat(5, 2))
        render_clip(face, unit, path, SIZE, FPS)
        t0 = time.perf_counter()
        frames, stamps = [], []
        with LandmarkStream(path) as s:
            for f in s:
                frames.append(f)
                stamps.append(time.perf_counter())
        nf = len(frames)
        # From the first frame's arrival to the last's: the worker's start (Python, mediapipe's import,
        # the model) is the start-up below.
        out.append(Row("track decode+detect 640x480 (one worker, tracking mode)",
                       (nf - 1) / max(stamps[-1] - stamps[0], 1e-9), "fps",
                       f"{nf} frames; the worker's start-up ({stamps[0] - t0:.2f} s) not included"))
        t0 = time.perf_counter()
        res = track(path, face, fov_deg=25.0)
        wall = time.perf_counter() - t0
        out.append(Row("track end to end 640x480 (decode, detect, solve, incl. start-up)", nf / wall, "fps",
                       f"{nf} frames in {wall:.2f} s; target >= 15 fps"))
        solve = res.timings.get("solve_s", 0.0) + res.timings.get("prepare_s", 0.0)
        steady = nf / ((stamps[-1] - stamps[0]) * nf / max(nf - 1, 1) + solve)
        out.append(Row("track end to end 640x480 without start-ups", steady, "fps",
                       "detect + prepare + solve, no process or model start"))
        out.append(Row("track solve per frame in the pipeline", 1e3 * res.timings.get("solve_s", 0.0) / nf, "ms",
                       "incl. the One Euro filters"))
    return out
