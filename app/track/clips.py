"""Closed-loop material for tracking (tests, ``mien bench``, docs/track.gif): units no preset contains,
rendered to video on a rigged head with :mod:`app.render`, to be tracked back and compared."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facecore.controls import INDEX, N_CONTROLS
from facecore.face import Face
from facecore.facs import facs_state
from facecore.units import Unit

F64 = NDArray[np.float64]

#: The action units random combinations are drawn from (the lid ones, 43/45, come as a separate blink).
POOL = ("1", "2", "4", "6", "9", "10", "12", "15", "17", "20", "23", "26", "R12", "L2")


def facs_clip(seed: int = 0, poses: int = 3, rest: float = 0.5, ramp: float = 0.35, hold: float = 0.3) -> Unit:
    """Rest, then ``poses`` random FACS combinations (two to four AUs at random intensities B-E), each
    ramped in, held and left for the next, with a blink in the middle; rest again at the end."""
    rng = np.random.default_rng(seed)
    times, states, codes = [0.0, rest], [np.zeros(N_CONTROLS)] * 2, []
    t = rest
    for k in range(poses):
        aus = rng.choice(len(POOL), size=int(rng.integers(2, 5)), replace=False)
        code = "+".join(POOL[i] + "BCDE"[int(rng.integers(0, 4))] for i in sorted(aus))
        codes.append(code)
        s = facs_state(code)
        times += [t + ramp, t + ramp + hold]
        states += [s, s]
        t += ramp + hold
        if k == poses // 2 - 1 or poses == 1:  # a blink between two poses
            b = s.copy()
            b[INDEX["eyelid_l"]] = b[INDEX["eyelid_r"]] = 1.0
            times += [t + 0.1, t + 0.15, t + 0.3]
            states += [b, b, s]
            t += 0.3
    times += [t + ramp, t + ramp + rest]
    states += [np.zeros(N_CONTROLS)] * 2
    return Unit(times, np.array(states), "linear", name=f"facs_mix_{seed}",
                description="random FACS combinations: " + ", ".join(codes), provenance={"facs_mix": codes})


def speech_turn_clip(rest: float = 0.5, duration: float = 2.5, yaw: float = 30.0) -> Unit:
    """Rest, then a head turn (yaw to +``yaw`` and -``yaw`` degrees, a nod, a little roll) while the jaw
    and lips move as in speech, with a blink; back to rest."""
    key_t = rest + np.arange(0.0, duration + 1e-9, 0.125)
    u = (key_t - rest) / duration
    vals = np.zeros((len(key_t), N_CONTROLS))
    jaw = np.array([0.05, 0.35, 0.15, 0.45, 0.1, 0.3, 0.05, 0.4, 0.2, 0.5, 0.1, 0.35, 0.05, 0.3, 0.15, 0.4,
                    0.1, 0.3, 0.05, 0.2, 0.0])
    vals[:, INDEX["jaw_open"]] = np.resize(jaw, len(key_t)) * np.sin(np.pi * u) ** 0.5
    vals[:, INDEX["orbicularis_oris"]] = 0.3 * np.clip(np.sin(2 * np.pi * 2 * u), 0, None)
    vals[:, INDEX["head_yaw"]] = yaw * np.sin(2 * np.pi * u)
    vals[:, INDEX["head_pitch"]] = 10.0 * np.sin(np.pi * u) ** 2 * np.cos(2 * np.pi * u)
    vals[:, INDEX["head_roll"]] = 5.0 * np.sin(np.pi * u)
    blink = np.argmin(np.abs(u - 0.55))
    vals[blink, [INDEX["eyelid_l"], INDEX["eyelid_r"]]] = 1.0
    times = np.concatenate([[0.0], key_t, [key_t[-1] + rest]])
    values = np.vstack([np.zeros(N_CONTROLS), vals, np.zeros(N_CONTROLS)])
    values[-2] = 0.0
    return Unit(times, values, "linear", name="speech_turn",
                description="a head turn during speech", provenance={"closed_loop": "speech_turn"})


@dataclass
class Clip:
    path: str
    times: F64  # (n,) frame times
    states: F64  # (n, 39) the rendered states
    frames: list[NDArray[np.uint8]]  # (h, w, 3) the rendered images


def render_clip(face: Face, unit: Unit, path: str | os.PathLike[str], size: tuple[int, int] = (640, 480),
                fps: float = 20.0) -> Clip:
    """Render ``unit`` on ``face`` to an MP4 at ``path`` (front camera framing the whole head, still, so a
    turning head turns in the frame as before a real camera)."""
    from app.render.camera import Camera
    from app.render.image import render_image
    from app.render.output import write_mp4
    from facecore.motion import uniform_times

    times = uniform_times(unit.start, unit.end, fps)
    states = unit.sample(times).reshape(len(times), -1)
    cam = Camera.framed(face, "front", aspect=size[0] / size[1], region="head", margin=1.05)
    frames = [render_image(face, r, size, camera=cam, supersample=1) for r in states]
    write_mp4(path, frames, fps)
    return Clip(str(path), times, states, frames)


def side_by_side(clip: Clip, face: Face, states: F64, points_px: F64 | None = None,
                 size: tuple[int, int] = (320, 240)) -> list[NDArray[np.uint8]]:
    """Frames of the rendered clip (left, with the tracked feature points drawn on it when given) beside
    the tracked unit rendered again (right), each scaled to ``size``."""
    from PIL import Image, ImageDraw

    from app.render.camera import Camera
    from app.render.image import render_image

    cam = Camera.framed(face, "front", aspect=size[0] / size[1], region="head", margin=1.05)
    out = []
    for k, src in enumerate(clip.frames[:len(states)]):
        h, w = src.shape[:2]
        left = Image.fromarray(src).resize(size, Image.Resampling.LANCZOS)
        if points_px is not None:
            draw = ImageDraw.Draw(left)
            for x, y in points_px[k]:
                u, v = x * size[0] / w, y * size[1] / h
                draw.ellipse((u - 1.5, v - 1.5, u + 1.5, v + 1.5), fill=(80, 230, 120))
        right = render_image(face, states[k], size, camera=cam, supersample=1)
        out.append(np.concatenate([np.asarray(left), right], axis=1))
    return out


def docs_gif(path: str | os.PathLike[str] = "docs/track.gif") -> None:
    """docs/track.gif: the head turn during speech rendered (left, the feature points the tracker saw drawn
    on it), tracked back and rendered again (right); 10 fps. Needs the detector and EGL."""
    import tempfile

    from app.render.output import write_gif
    from app.track.pipeline import track
    from facecore.head import default_face

    face = default_face()
    with tempfile.TemporaryDirectory(prefix="mien-track-gif-") as tmp:
        clip = render_clip(face, speech_turn_clip(), os.path.join(tmp, "clip.mp4"))
        got = track(clip.path, face, fov_deg=25.0)
    frames = side_by_side(clip, face, got.states, got.points_px, size=(256, 192))
    write_gif(path, frames[::2], 10.0)
