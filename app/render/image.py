"""``render_image``: one picture of a face in a face state, offscreen, for the CLI, docs and tests."""

from __future__ import annotations

import weakref
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from facecore.face import Face

from .camera import Camera
from .context import headless_context
from .cpu_passes import auto_passes
from .renderer import FaceRenderer

# One renderer per face per process: building buffers and programs costs far more than a frame, and a GIF
# renders many frames of one face.
_renderers: weakref.WeakKeyDictionary[Face, FaceRenderer] = weakref.WeakKeyDictionary()


def renderer_for(face: Face) -> FaceRenderer:
    """The shared headless context's renderer for ``face`` (made on first use), its per-change passes on
    the CPU where that context is a software rasteriser (:func:`app.render.cpu_passes.auto_passes`: a
    frame of a video or a dataset image deforms the whole head)."""
    fr = _renderers.get(face)
    if fr is None:
        ctx = headless_context()
        fr = FaceRenderer(ctx, face)
        fr.passes = auto_passes(str(ctx.info.get("GL_RENDERER", "")))
        _renderers[face] = fr
    return fr


def render_image(face: Face, r: object, size: tuple[int, int] = (640, 640), view: str = "front", *,
                 camera: Camera | None = None, overlays: Iterable[str] = (), wireframe: bool = False,
                 supersample: int = 2, region: str = "head", wrinkles: bool = True,
                 key_light: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> NDArray[np.uint8]:
    """The face in state ``r`` (39,) as an (H, W, 3) uint8 image, top row first.

    ``view``: front / three_quarter / side, framed on the rest ``region`` ("head" or "face"; a turning
    head moves in a still frame); ``camera`` overrides both. ``supersample``: render at that many times
    the size and average down (anti-aliasing that works on every GL, llvmpipe included). ``wrinkles``:
    draw the wrinkle shading (:attr:`FaceRenderer.wrinkles`; no difference on a neutral face).
    ``key_light``: (yaw, pitch, strength) of the key light (:attr:`FaceRenderer.key_light`; the default is
    the studio's).
    """
    w, h = int(size[0]), int(size[1])
    if w <= 0 or h <= 0:
        raise ValueError(f"image size must be positive, got {size}")
    fr = renderer_for(face)
    fr.update(r)
    fr.wrinkles = bool(wrinkles)
    fr.key_light = (float(key_light[0]), float(key_light[1]), float(key_light[2]))
    cam = camera or Camera.framed(face, view, aspect=w / h, region=region)
    s = max(1, int(supersample))
    fr.draw(cam, (w * s, h * s), overlays=overlays, wireframe=wireframe)
    img = fr.read_image()
    if s > 1:
        img = img.reshape(h, s, w, s, 3).astype(np.float32).mean(axis=(1, 3))
        img = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    return img
