"""The face's own frame and units, from its feature points, and the feature points the template reads.

Face frame and units (:class:`FaceFrame`): x from the right pupil to the left (3.6 -> 3.5), y up from the
chin (2.1) to the eyes, orthogonalised, z = x cross y (out of the face). Offsets along x and z are in eye
separations ``es`` (ES0, 3.5 to 3.6), along y in eye-to-chin heights ``eh``. A head scaled anisotropically
therefore gets a rig scaled the same way.

Required feature points (:data:`REQUIRED`) are the ones the template reads; the rest of SPEC.md section 3
is optional (stored when given, used when present: 7.1 for the head pivot, 10.x for the jaw hinge, 8.5-8.8
and 2.10 refine the lips and chin, otherwise they are interpolated by :func:`estimate_optional`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import MienError

F64 = NDArray[np.float64]

# Feature points the template cannot do without, in SPEC.md order.
REQUIRED: tuple[str, ...] = (
    "2.1", "2.2", "2.3", "3.1", "3.2", "3.3", "3.4", "3.5", "3.6", "3.7", "3.8", "3.11", "3.12",
    "4.1", "4.2", "4.3", "4.4", "4.5", "4.6", "8.1", "8.2", "8.3", "8.4", "9.3", "9.15",
)


@dataclass(frozen=True)
class FaceFrame:
    """The face's own frame from its feature points: origin between the pupils, unit axes, units."""

    origin: F64
    ex: F64
    ey: F64
    ez: F64
    es: float  # eye separation (m)
    eh: float  # eye-to-chin height (m)

    @property
    def rot(self) -> F64:
        """(3, 3) rows ex, ey, ez: world -> frame directions."""
        return np.stack([self.ex, self.ey, self.ez])

    def local(self, p: F64) -> F64:
        """Points (..., 3) in frame units: (x / es, y / eh, z / es) relative to the origin."""
        q = (np.asarray(p) - self.origin) @ self.rot.T
        out: F64 = q / np.array([self.es, self.eh, self.es])
        return out

    def world_offset(self, d: object) -> F64:
        """An offset (dx [es], dy [eh], dz [es]) as a world vector."""
        dx, dy, dz = (float(v) for v in np.asarray(d, dtype=np.float64))
        out: F64 = self.ex * dx * self.es + self.ey * dy * self.eh + self.ez * dz * self.es
        return out


def face_frame(points: Mapping[str, F64]) -> FaceFrame:
    """The frame of :class:`FaceFrame` from feature point positions (needs 3.5, 3.6, 2.1)."""
    pl, pr, chin = (np.asarray(points[k], dtype=np.float64) for k in ("3.5", "3.6", "2.1"))
    ex = pl - pr
    es = float(np.linalg.norm(ex))
    if es <= 0:
        raise MienError("feature points 3.5 and 3.6 (the pupils) coincide")
    ex = ex / es
    mid = 0.5 * (pl + pr)
    up = mid - chin
    up = up - (up @ ex) * ex
    eh = float(np.linalg.norm(up))
    if eh <= 0:
        raise MienError("feature point 2.1 (chin) lies on the line through the pupils")
    ey = up / eh
    ez = np.cross(ex, ey)
    return FaceFrame(mid, ex, ey, ez, es, eh)


def on_midline(fr: FaceFrame, p: F64) -> F64:
    """``p`` moved along the frame's x onto the midline (a midline muscle on a symmetric face stays
    exactly symmetric, whichever of two equally near vertices the snap found)."""
    out: F64 = p - ((p - fr.origin) @ fr.ex) * fr.ex
    return out


# Left/right feature point pairs per group (odd ids are the subject's left, SPEC.md section 3).
_PAIRS: dict[str, list[tuple[int, int]]] = {
    "2": [(4, 5), (6, 7), (8, 9)], "3": [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14)],
    "4": [(1, 2), (3, 4), (5, 6)], "5": [(1, 2), (3, 4)], "8": [(3, 4), (5, 6), (7, 8), (9, 10)],
    "9": [(1, 2), (4, 5), (6, 7), (13, 14)], "10": [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10)]}


def mirror_fdp(pt: str) -> str:
    """The feature point on the other side (odd ids are the subject's left, SPEC.md section 3; 11.2/11.3
    are the exception: 11.2 is right, 11.3 left); a midline point is its own mirror."""
    g, i = pt.split(".")
    n = int(i)
    if g == "11":
        return {"2": "11.3", "3": "11.2"}.get(i, pt)
    for a, b in _PAIRS.get(g, []):
        if n == a:
            return f"{g}.{b}"
        if n == b:
            return f"{g}.{a}"
    return pt


def missing_required(landmarks: Mapping[str, object]) -> list[str]:
    """The ids of :data:`REQUIRED` that ``landmarks`` lacks, in SPEC.md order."""
    return [k for k in REQUIRED if k not in landmarks]


def estimate_optional(points: dict[str, F64]) -> dict[str, F64]:
    """Fill in the optional feature points the template uses from the required ones (when not given)."""
    p = dict(points)
    for oc, c in (("8.5", "8.3"), ("8.6", "8.4")):
        if oc not in p:
            p[oc] = 0.5 * (p["8.1"] + p[c])
    for oc, c in (("8.7", "8.3"), ("8.8", "8.4")):
        if oc not in p:
            p[oc] = 0.5 * (p["8.2"] + p[c])
    for nos, sign in (("9.1", 1.0), ("9.2", -1.0)):
        if nos not in p:
            f = face_frame(p)
            p[nos] = p["9.15"] + f.ex * sign * 0.2 * f.es + f.ey * 0.06 * f.eh
    for ck, eye, sign in (("5.3", "3.7", 1.0), ("5.4", "3.8", -1.0)):
        if ck not in p:
            f = face_frame(p)
            p[ck] = p[eye] + f.ey * (-0.25 * f.eh) + f.ex * sign * 0.05 * f.es
    if "2.10" not in p:
        p["2.10"] = 0.5 * (p["2.1"] + p["8.2"])
    return p
