"""Cameras: the three standard views framed on a face, and the orbit / pan / zoom math of the studio.

Math objects do math and hand bytes to GL, never the reverse (STYLE.md). Matrices are (4, 4) float64
numpy arrays acting on column vectors; :meth:`Camera.gl_bytes` gives the column-major float32 bytes GLSL
expects. Axes are SPEC.md section 1's: +y up, +z out of the face toward the viewer, +x to the subject's left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError
from facecore.face import Face

F64 = NDArray[np.float64]

#: View name -> (yaw, pitch) in degrees. Yaw turns the camera about +y from the front (+z) toward the
#: subject's left (+x): three_quarter shows the subject's left cheek, side the left profile.
VIEWS: dict[str, tuple[float, float]] = {"front": (0.0, 0.0), "three_quarter": (35.0, 5.0), "side": (90.0, 0.0)}


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> F64:
    """OpenGL perspective projection (4, 4)."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def look_at(eye: F64, target: F64, up: F64) -> F64:
    """World -> view matrix (4, 4): the camera at ``eye`` looking at ``target``, ``up`` roughly up."""
    fwd = target - eye
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    if np.linalg.norm(right) < 1e-9:  # looking straight along up: pick any perpendicular
        right = np.cross(fwd, np.array([0.0, 0.0, 1.0]))
    right = right / np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, -fwd
    m[:3, 3] = -m[:3, :3] @ eye
    return m


@dataclass
class Camera:
    """An orbit camera: ``target`` point, ``distance`` from it, ``yaw_deg`` / ``pitch_deg`` of the
    viewing direction (see :data:`VIEWS`), vertical field of view ``fov_deg``."""

    target: F64
    distance: float
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    fov_deg: float = 25.0

    # ------------------------------------------------------------------------------------ framing

    @classmethod
    def framed(cls, face: Face, view: str = "front", aspect: float = 1.0, margin: float = 1.12,
               positions: F64 | None = None, fov_deg: float = 25.0, region: str = "head") -> Camera:
        """A camera looking at ``face`` from the standard ``view``, close enough that the ``region``
        ("head", or "face": brows to chin, see :func:`framing_points`) fills the frame with ``margin``
        (1 = touching) in both directions for the image ``aspect`` (width / height)."""
        if view not in VIEWS:
            raise MienError(f"unknown view {view!r}; expected one of {', '.join(VIEWS)}")
        yaw, pitch = VIEWS[view]
        return cls.around(framing_points(face, positions, region), yaw, pitch, aspect, margin, fov_deg)

    @classmethod
    def around(cls, pts: F64, yaw_deg: float, pitch_deg: float = 0.0, aspect: float = 1.0, margin: float = 1.12,
               fov_deg: float = 25.0) -> Camera:
        """A camera at ``yaw_deg`` / ``pitch_deg`` aimed at the middle of ``pts`` (N, 3), just far enough that
        every point fits the frame of ``aspect`` (width / height) with ``margin``."""
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        cam = cls(target=(lo + hi) / 2.0, distance=1.0, yaw_deg=yaw_deg, pitch_deg=pitch_deg, fov_deg=fov_deg)
        # Each point must fit inside the frustum: seen from the distance d, a point at depth b toward the
        # camera and offset x across the view is at x / (d - b) of the half-angle's tangent.
        right, up, back = cam.basis()
        rel = pts - cam.target
        t = math.tan(math.radians(fov_deg) / 2.0)
        b = rel @ back
        need_w = b + np.abs(rel @ right) * margin / (t * aspect)
        need_h = b + np.abs(rel @ up) * margin / t
        cam.distance = float(max(need_w.max(), need_h.max(), b.max() * 1.5, 1e-3))
        return cam

    # ------------------------------------------------------------------------------------ matrices

    def direction(self) -> F64:
        """Unit vector from the target toward the camera."""
        y, p = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        return np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])

    def eye(self) -> F64:
        return np.asarray(self.target, dtype=np.float64) + self.distance * self.direction()

    def basis(self) -> tuple[F64, F64, F64]:
        """(right, up, back) unit vectors of the camera in world space."""
        v = self.view()
        return v[0, :3].copy(), v[1, :3].copy(), v[2, :3].copy()

    def view(self) -> F64:
        return look_at(self.eye(), np.asarray(self.target, dtype=np.float64), np.array([0.0, 1.0, 0.0]))

    def near_far(self) -> tuple[float, float]:
        return self.distance * 0.02, self.distance * 20.0

    def projection(self, aspect: float) -> F64:
        near, far = self.near_far()
        return perspective(self.fov_deg, aspect, near, far)

    def view_projection(self, aspect: float) -> F64:
        return self.projection(aspect) @ self.view()

    @staticmethod
    def gl_bytes(m: F64) -> bytes:
        """Column-major float32 bytes of a (4, 4) matrix, what ``uniform mat4`` takes."""
        return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()

    # ------------------------------------------------------------------------------------ interaction

    def orbit(self, dx_px: float, dy_px: float, deg_per_px: float = 0.4) -> Camera:
        """Turn about the target: dragging right turns the camera left around the face (the face seems to
        turn with the mouse), dragging up looks from below. Pitch stays within +-89 degrees."""
        pitch = float(np.clip(self.pitch_deg + dy_px * deg_per_px, -89.0, 89.0))
        return replace(self, yaw_deg=(self.yaw_deg - dx_px * deg_per_px + 180.0) % 360.0 - 180.0,
                       pitch_deg=pitch)

    def pan(self, dx_px: float, dy_px: float, viewport_h_px: float) -> Camera:
        """Move the target in the view plane so the point under the mouse follows it."""
        right, up, _ = self.basis()
        per_px = 2.0 * self.distance * math.tan(math.radians(self.fov_deg) / 2.0) / max(viewport_h_px, 1.0)
        target = np.asarray(self.target, dtype=np.float64) - right * dx_px * per_px + up * dy_px * per_px
        return replace(self, target=target)

    def zoom(self, factor: float) -> Camera:
        """Move toward (factor < 1) or away from the target; the distance stays positive."""
        return replace(self, distance=max(self.distance * factor, 1e-4))

    def project(self, points: F64, size: tuple[int, int]) -> F64:
        """Pixel coordinates (n, 2) (x right, y down from the top, as mouse coordinates) of world
        ``points`` (n, 3) in an image of ``size`` (w, h); the inverse of :meth:`ray`."""
        w, h = size
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        clip = np.hstack([p, np.ones((len(p), 1))]) @ self.view_projection(w / h).T
        ndc = clip[:, :2] / clip[:, 3:4]
        out: F64 = np.stack([(ndc[:, 0] + 1.0) * 0.5 * w - 0.5, (1.0 - ndc[:, 1]) * 0.5 * h - 0.5], axis=1)
        return out

    def ray(self, x_px: float, y_px: float, size: tuple[int, int]) -> tuple[F64, F64]:
        """World-space (origin, unit direction) through pixel (x, y) of an image of ``size`` (w, h), with
        y measured from the top, as mouse coordinates are."""
        w, h = size
        ndc_x = 2.0 * (x_px + 0.5) / w - 1.0
        ndc_y = 1.0 - 2.0 * (y_px + 0.5) / h
        t = math.tan(math.radians(self.fov_deg) / 2.0)
        right, up, back = self.basis()
        d = -back + right * ndc_x * t * (w / h) + up * ndc_y * t
        return self.eye(), d / np.linalg.norm(d)


#: Framing regions :meth:`Camera.framed` accepts.
REGIONS: tuple[str, ...] = ("face", "head")

# MPEG-4 FDP groups on the face proper: chin and inner lips, eyes, brows, cheeks, outer lips, nose.
_FACE_GROUPS = ("2", "3", "4", "5", "8", "9")


def framing_points(face: Face, positions: F64 | None = None, region: str = "head") -> F64:
    """The points a view frames.

    "head": the head without the base of the neck (head weight > 0.5 when the rig has a head, otherwise
    the whole mesh). "face": the vertices inside the box of the facial feature points (FDP groups 2-5, 8,
    9), raised to take in the forehead and widened to the cheeks, where an expression shows; the head
    when the face has too few feature points.
    """
    if region not in REGIONS:
        raise MienError(f"unknown framing {region!r}; expected one of {', '.join(REGIONS)}")
    pos = face.rest if positions is None else positions
    if region == "face":
        ids = [k for k in face.landmarks if k.split(".")[0] in _FACE_GROUPS]
        if len(ids) >= 4:
            lm = face.rest[[face.landmarks[k] for k in ids]]
            lo, hi = lm.min(axis=0), lm.max(axis=0)
            size = hi - lo
            lo = lo - np.array([0.12, 0.10, 0.0]) * size[1]
            hi = hi + np.array([0.12, 0.45, 0.0]) * size[1]
            inside = np.all((face.rest[:, :2] >= lo[:2]) & (face.rest[:, :2] <= hi[:2]), axis=1)
            if int(inside.sum()) >= 4:
                sel: F64 = pos[inside]
                return sel
    head = face.rig.head
    if head is not None:
        in_head = np.asarray(head.weights) > 0.5
        if int(in_head.sum()) >= 4:
            out: F64 = pos[in_head]
            return out
    return pos
