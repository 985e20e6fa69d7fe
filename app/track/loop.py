"""The closed loop of issue 14 ("How we will know it works"), shared by the tests
(``tests/test_track_loop.py``) and the docs' measured numbers (``scripts/make_doc_reference.py
--measure-track``): units rendered on a rigged head, tracked back onto it, and the recovered curves
compared with the rendered ones by the issue's criteria.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from facecore.controls import INDEX, NAMES, SPAN
from facecore.face import Face
from facecore.motion import uniform_times
from facecore.units import Unit

F64 = NDArray[np.float64]

#: 480x360 at 15 fps: the face about 90 pixels between the pupils; a blink (0.1 s closing, 0.05 s shut)
#: is two or three frames. Half the rendering of 640x480 at 20 fps (the tests' time is mostly rendering
#: on llvmpipe); at 20 fps, 480x360 measured within the detector's noise of 640x480.
FPS = 15.0
SIZE = (480, 360)
CAMERA_FOV = 25.0  # the render camera's (app.render.camera.Camera's default)
#: The criteria's thresholds (the issue's).
MIN_CORR = 0.9
KEY_TOL = 0.15  # of the control's range
HEAD_TOL_DEG = 3.0
STILL_TOL = 0.01  # of a range
STILL_S = 0.45  # the clips' rest at the start
KEY_CONTROLS = ("jaw_open", "eyelid_l", "eyelid_r", "zygomatic_major_l", "zygomatic_major_r")
HEAD = ("head_yaw", "head_pitch", "head_roll")


def moved(unit: Unit) -> list[str]:
    """The controls (not the head's) that ``unit`` moves by more than 2 % of their range."""
    t = uniform_times(unit.start, unit.end, FPS)
    v = unit.sample(t).reshape(len(t), -1)
    return [n for i, n in enumerate(NAMES) if np.ptp(v[:, i]) > 0.02 * SPAN[i] and n not in HEAD]


def corr_of(truth: ArrayLike, got: ArrayLike) -> float:
    """Pearson's correlation over time; 0 for a recovered curve that does not move."""
    a, b = np.asarray(truth, dtype=np.float64), np.asarray(got, dtype=np.float64)
    return float(np.corrcoef(a, b)[0, 1]) if b.std() > 0 else 0.0


def key_error(times: ArrayLike, truth: ArrayLike, got: ArrayLike, key_times: ArrayLike, name: str) -> float:
    """The worst error at the unit's keys (the frame nearest each), as a fraction of the control's range."""
    t = np.asarray(times, dtype=np.float64)
    at = [int(np.argmin(np.abs(t - k))) for k in np.asarray(key_times, dtype=np.float64)]
    err = np.abs(np.asarray(truth)[at] - np.asarray(got)[at])
    return float(err.max()) / float(SPAN[INDEX[name]])


def head_error(truth: ArrayLike, got: ArrayLike) -> float:
    """The worst error over the frames, degrees."""
    return float(np.abs(np.asarray(truth, dtype=np.float64) - np.asarray(got, dtype=np.float64)).max())


def still_spread(times: ArrayLike, truth: ArrayLike, got: ArrayLike) -> tuple[str, float]:
    """(control, spread) of the control that moves most over the clip's rest at the start (the first
    :data:`STILL_S` seconds, where the rendered face does not move), as a fraction of its range."""
    t = np.asarray(times, dtype=np.float64)
    g = np.asarray(got, dtype=np.float64)
    n = min(len(t), len(g))
    still = t[:n] <= STILL_S
    assert np.ptp(np.asarray(truth)[:n][still], axis=0).max() == 0.0, "the clip does not start at rest"
    spread = np.ptp(g[:n][still], axis=0) / SPAN
    worst = int(np.argmax(spread))
    return NAMES[worst], float(spread[worst])


def closed_loop(face: Face, units: Mapping[str, Unit], folder: str | os.PathLike[str]) -> dict[str, tuple[Any, Any]]:
    """Each unit rendered on ``face`` to ``folder/KEY.mp4`` (:data:`SIZE`, :data:`FPS`) and tracked back
    onto it: {key: (Clip, Tracked)}. Needs EGL and the detector."""
    from .clips import render_clip
    from .pipeline import track

    out = {}
    for key, unit in units.items():
        clip = render_clip(face, unit, os.path.join(os.fspath(folder), f"{key}.mp4"), SIZE, FPS)
        out[key] = (clip, track(clip.path, face, fov_deg=CAMERA_FOV))
    return out


def criteria(loops: Mapping[str, tuple[Any, Any]], units: Mapping[str, Unit]) -> dict[str, float]:
    """Every criterion's measured number, keyed ``CLIP.CONTROL.corr`` (correlation),
    ``CLIP.CONTROL.key`` (worst key error, % of the range), ``speech.HEAD_ANGLE.deg`` (worst error over
    the frames) and ``CLIP.still`` (worst spread at rest, % of a range)."""
    out: dict[str, float] = {}
    for key, unit in units.items():
        clip, got = loops[key]
        n = min(len(clip.times), len(got.times))
        times = clip.times[:n]
        for name in moved(unit):
            i = INDEX[name]
            out[f"{key}.{name}.corr"] = corr_of(clip.states[:n, i], got.states[:n, i])
            if name in KEY_CONTROLS:
                out[f"{key}.{name}.key"] = 100.0 * key_error(times, clip.states[:n, i], got.states[:n, i],
                                                             unit.times, name)
        if key == "speech":
            for name in HEAD:
                i = INDEX[name]
                out[f"{key}.{name}.deg"] = head_error(clip.states[:n, i], got.states[:n, i])
        out[f"{key}.still"] = 100.0 * still_spread(clip.times, clip.states, got.states)[1]
    return out


def write_head_ply(obj: str | os.PathLike[str], out: str | os.PathLike[str], kept: int) -> None:
    """An OBJ head's first ``kept`` vertices (in the file's own order) and the faces among them, quads
    split, as a PLY: for a production head whose vertex list ends in helper shells (eye occlusion, tear
    lines) and lashes that, drawn opaque, would hide the eyes from the detector. (trimesh's OBJ reader
    would give each face corner its own vertex: TECH_NOTES "Real meshes".)"""
    import trimesh

    verts: list[Sequence[float]] = []
    tris: list[list[int]] = []
    with open(obj, encoding="utf-8") as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
                tris += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    v, t = np.array(verts)[:kept], np.array(tris)
    t = t[(t < kept).all(axis=1)]
    trimesh.Trimesh(v, t, process=False).export(os.fspath(out))
