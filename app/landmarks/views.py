"""Views of a bare mesh for the landmark detector, and the ID buffer that takes a pixel back to the surface.

The mesh is wrapped in a :class:`facecore.face.Face` with an empty rig (nothing moves) and drawn by the
ordinary renderer with picking on: its pick pass writes each pixel's triangle (+1, 0 = background) into an
integer attachment and the interpolated surface point into a float one (``shade.frag``), which is the ID
buffer: a detector's landmark at pixel (x, y) is the surface point stored there, in the mesh's own units.

Cameras use :mod:`app.render.camera`'s conventions (yaw about +y from the front, +z, toward the subject's
left, +x). The colour image is rendered at ``supersample`` times the size and averaged down for the
detector; the ID buffer keeps the full resolution, so a landmark is read to a fraction of a detector pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facecore.face import Face
from facecore.rig import Rig

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
I32 = NDArray[np.int32]


@dataclass
class View:
    """One rendered view.

    Attributes
    ----------
    yaw_deg : the camera's yaw (0 = front, + toward the subject's left)
    image : (H, W, 3) uint8, top row first: what the detector sees
    triangle : (sH, sW) int32, the triangle under each ID-buffer pixel, -1 on the background
    world : (sH, sW, 3) float32, the surface point under each ID-buffer pixel (mesh units)
    direction : (3,) unit vector from the framed centre toward the camera
    eye : (3,) the camera position
    """

    yaw_deg: float
    image: NDArray[np.uint8]
    triangle: I32
    world: F32
    direction: F64
    eye: F64

    @property
    def scale(self) -> int:
        """ID-buffer pixels per image pixel."""
        return self.triangle.shape[0] // self.image.shape[0]

    def lift(self, xy_norm: F64) -> tuple[I32, F64]:
        """Surface points under normalised image coordinates (N, 2) in [0, 1] (x right, y down, as the
        detector reports them): (triangle (N,), -1 where the pixel is background, points (N, 3))."""
        h, w = self.triangle.shape
        xy = np.asarray(xy_norm, dtype=np.float64).reshape(-1, 2)
        px = np.clip(np.floor(xy[:, 0] * w).astype(np.int64), 0, w - 1)
        py = np.clip(np.floor(xy[:, 1] * h).astype(np.int64), 0, h - 1)
        tri = self.triangle[py, px].astype(np.int32)
        pts = self.world[py, px].astype(np.float64)
        return tri, pts

    def ray(self, xy_norm: F64, fov_deg: float, target: F64) -> F64:
        """Unit ray directions (N, 3) from the eye through normalised image points."""
        xy = np.asarray(xy_norm, dtype=np.float64).reshape(-1, 2)
        fwd = target - self.eye
        fwd = fwd / np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        h, w = self.image.shape[:2]
        t = math.tan(math.radians(fov_deg) / 2.0)
        sx = (2.0 * xy[:, 0] - 1.0) * t * (w / h)
        sy = (1.0 - 2.0 * xy[:, 1]) * t
        d = fwd[None, :] + sx[:, None] * right[None, :] + sy[:, None] * up[None, :]
        out: F64 = d / np.linalg.norm(d, axis=1, keepdims=True)
        return out


def bare_face(verts: F64, faces: NDArray[np.int64], labels: NDArray[np.int16] | None = None) -> Face:
    """A mesh as a :class:`Face` with an empty rig: what the renderer draws, unmoved."""
    n = len(verts)
    rig = Rig(n_vertices=n, muscles={}, sphincters={}, jaw=None, eyelids={}, eyes={}, tongue=None, head=None)
    return Face(verts, faces, rig, {}, labels, "landmarks")


FOV_DEG = 20.0


def camera_for(points: F64, yaw_deg: float, pitch_deg: float = 0.0, margin: float = 1.1,
               fov_deg: float = FOV_DEG):  # type: ignore[no-untyped-def]
    """An :class:`app.render.camera.Camera` at ``yaw_deg`` framing ``points`` (N, 3) in a square image."""
    from app.render.camera import Camera

    return Camera.around(points, yaw_deg, pitch_deg, 1.0, margin, fov_deg)


class ViewRenderer:
    """Renders a bare mesh from given cameras into (image, ID buffer) pairs, on the shared headless context."""

    def __init__(self, verts: F64, faces: NDArray[np.int64], labels: NDArray[np.int16] | None = None) -> None:
        from app.render.context import headless_context
        from app.render.renderer import FaceRenderer

        self.face = bare_face(verts, faces, labels)
        self.renderer = FaceRenderer(headless_context(), self.face)
        # A user's mesh may be wound either way, or not consistently: draw both sides.
        self.renderer.cull = False

    def render(self, camera, size: int, supersample: int = 2) -> View:  # type: ignore[no-untyped-def]
        s = max(1, int(supersample))
        big = (size * s, size * s)
        fr = self.renderer
        fr.draw(camera, big, pick=True, background=((0.36, 0.38, 0.42), (0.16, 0.17, 0.19)))
        img = fr.read_image().reshape(size, s, size, s, 3).astype(np.float32).mean(axis=(1, 3))
        image = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        ids, world = fr.pick_images()  # the face's triangle per pixel (-1: background) and its world point
        return View(float(camera.yaw_deg), image, np.ascontiguousarray(ids, dtype=np.int32), world,
                    camera.direction(), camera.eye())

    def release(self) -> None:
        self.renderer.release()
