"""A face: a rest mesh, its part labels and feature points, and the rig that deforms it.

The face object only holds arrays (and caches the rig's linear basis); :mod:`facecore.deform` does the
work. Saved as ``schema: mien/face@1`` YAML with the mesh, labels, landmarks and rig inline, so one file is
everything ``--face`` needs.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import FileFormatError
from .rig import Rig, rig_from_doc, rig_to_doc
from .yamlio import atomic_write_text, dump_yaml, load_document

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

    from .deform import ForwardModel
    from .kinematics import Chain

F64 = NDArray[np.float64]
FACE_SCHEMA = "mien/face@1"

# Part labels the renderer shades apart (issue: the built-in head). A mesh without a part simply has no
# vertex with its label.
PARTS: tuple[str, ...] = ("skin", "eye_l", "eye_r", "upper_teeth", "lower_teeth", "gums", "mouth", "tongue",
                          "lids", "lips", "sclera", "iris", "pupil", "brows")


@dataclass(eq=False)
class Face:
    """A rigged head.

    Attributes
    ----------
    rest : (V, 3) float64, metres, SPEC.md section 1 axes; never modified
    faces : (F, 3) int64 triangle vertex indices, counter-clockwise seen from outside
    rig : the :class:`Rig` fitted to this mesh
    landmarks : MPEG-4 FDP id (``"8.3"``) -> vertex index
    labels : (V,) int16 index into ``PARTS`` (all 0, skin, when unknown)
    name : shown in the studio and in renders
    """

    rest: F64
    faces: NDArray[np.int64]
    rig: Rig
    landmarks: dict[str, int] = field(default_factory=dict)
    labels: NDArray[np.int16] | None = None
    name: str = "face"

    def __post_init__(self) -> None:
        self.rest = np.ascontiguousarray(self.rest, dtype=np.float64)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        if self.rest.ndim != 2 or self.rest.shape[1] != 3:
            raise ValueError(f"rest must be (V, 3), got {self.rest.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise ValueError(f"faces must be (F, 3), got {self.faces.shape}")
        n = len(self.rest)
        if self.faces.size and (self.faces.min() < 0 or self.faces.max() >= n):
            raise ValueError(f"faces index vertices outside 0..{n - 1}")
        if self.rig.n_vertices != n:
            raise ValueError(f"rig is for {self.rig.n_vertices} vertices, mesh has {n}")
        if self.labels is None:
            self.labels = np.zeros(n, dtype=np.int16)
        self.labels = np.asarray(self.labels, dtype=np.int16)
        for fdp, vi in self.landmarks.items():
            if not 0 <= vi < n:
                raise ValueError(f"landmark {fdp}: vertex {vi} outside 0..{n - 1}")
        self.rest.setflags(write=False)

    @property
    def n_vertices(self) -> int:
        return len(self.rest)

    @cached_property
    def basis(self) -> csr_matrix:
        """The rig's sparse linear displacement basis (3V, 26), built on first use."""
        from .deform import linear_basis

        return linear_basis(self.rest, self.rig)

    @cached_property
    def model(self) -> ForwardModel:
        """Everything :func:`facecore.deform.deform` precomputes for this face (the basis in the layout the
        rigid parts use, each rigid part's vertex sets), built on first use."""
        from .deform import forward_model

        return forward_model(self.rest, self.rig, self.basis)

    @property
    def chain(self) -> Chain:
        """The rig's rigid parts (:func:`facecore.kinematics.rigid_chain`) with their vertex index sets."""
        return self.model.chain

    @property
    def height(self) -> float:
        """Extent of the rest mesh along y: the length tolerances are quoted against."""
        return float(np.ptp(self.rest[:, 1]))

    def part_mask(self, part: str) -> NDArray[np.bool_]:
        assert self.labels is not None
        return np.asarray(self.labels == PARTS.index(part))

    def landmark_positions(self, positions: F64 | None = None, ids: list[str] | None = None) -> F64:
        """(k, 3) positions of the feature points ``ids`` (default all, in sorted order) on ``positions``."""
        pos = self.rest if positions is None else positions
        keys = sorted(self.landmarks, key=fdp_sort_key) if ids is None else ids
        out: F64 = pos[[self.landmarks[k] for k in keys]]
        return out


def fdp_sort_key(fdp: str) -> tuple[int, ...]:
    """Sort "2.10" after "2.9"."""
    try:
        return tuple(int(x) for x in fdp.split("."))
    except ValueError:
        return (1 << 30,)


def mirror_map(rest: F64, tol: float = 1e-6) -> NDArray[np.int64] | None:
    """For a left/right symmetric mesh, the index of each vertex's mirror image (x -> -x); None if some
    vertex has no mirror within ``tol`` metres."""
    from scipy.spatial import cKDTree

    tree = cKDTree(rest)
    refl = rest * np.array([-1.0, 1.0, 1.0])
    dist, idx = tree.query(refl)
    if float(np.max(dist)) > tol:
        return None
    return np.asarray(idx, dtype=np.int64)


# ----------------------------------------------------------------------------------------------- files


def face_to_doc(face: Face) -> dict[str, Any]:
    assert face.labels is not None
    return {
        "schema": FACE_SCHEMA,
        "name": face.name,
        "mesh": {"vertices": [float(x) for x in face.rest.ravel()],
                 "faces": [int(x) for x in face.faces.ravel()]},
        "labels": {"parts": list(PARTS), "per_vertex": [int(x) for x in face.labels]},
        "landmarks": {k: int(v) for k, v in sorted(face.landmarks.items(), key=lambda kv: fdp_sort_key(kv[0]))},
        "rig": rig_to_doc(face.rig),
    }


def save_face(face: Face, path: str | os.PathLike[str]) -> None:
    """Write ``mien/face@1`` YAML atomically. A face the reader would refuse (:func:`check_face`) is refused
    here instead, before anything is written."""
    check_face(face, path)
    atomic_write_text(path, dump_yaml(face_to_doc(face)))


def check_face(face: Face, path: object) -> None:
    """What :func:`load_face` requires of a face beyond well-formed arrays, so that a face that reads can be
    rendered, exported and solved on: triangles, a mesh that is neither flat nor a point, coordinates
    within :data:`MAX_COORDINATE` metres, and a rig whose axes and frames are not degenerate. Raises
    :class:`FileFormatError` naming ``path`` and the field."""
    if len(face.faces) == 0:
        raise FileFormatError(path, "mesh.faces", "no triangles (a face needs a surface to draw and deform)")
    big = float(np.abs(face.rest).max())
    if not big <= MAX_COORDINATE:
        raise FileFormatError(path, "mesh.vertices", f"a coordinate beyond {MAX_COORDINATE:g} m: faces are in metres")
    extent = np.ptp(face.rest[np.unique(face.faces)], axis=0)
    if not (extent > MIN_EXTENT).all():
        size = " x ".join(f"{x:.3g}" for x in extent)
        raise FileFormatError(path, "mesh.vertices", f"the triangles span {size} m: flat or a point, not a head "
                              f"(at least {MIN_EXTENT * 1000:g} mm along each axis)")
    try:
        face.rig.validate()
    except ValueError as e:
        field_, _, reason = str(e).partition(": ")
        raise FileFormatError(path, field_, reason) from None


def load_face(path: str | os.PathLike[str]) -> Face:
    """Read a ``mien/face@1`` file; every problem is one :class:`FileFormatError` line."""
    doc, _ = load_document(path, "face")
    mesh = doc.get("mesh")
    if not isinstance(mesh, dict):
        raise FileFormatError(path, "mesh", "missing or not a mapping")
    try:
        verts = np.array(mesh.get("vertices"), dtype=np.float64).reshape(-1, 3)
    except (TypeError, ValueError, OverflowError):
        raise FileFormatError(path, "mesh.vertices", "expected 3n numbers") from None
    tris = _index_array(mesh.get("faces"), path, "mesh.faces").reshape(-1, 3) if mesh.get("faces") else (
        np.zeros((0, 3), dtype=np.int64))
    if not np.isfinite(verts).all() or len(verts) == 0:
        raise FileFormatError(path, "mesh.vertices", "empty or not all finite")
    if float(np.abs(verts).max()) > MAX_COORDINATE:
        raise FileFormatError(path, "mesh.vertices", f"a coordinate beyond {MAX_COORDINATE:g} m: faces are in metres")
    if tris.size and (tris.min() < 0 or tris.max() >= len(verts)):
        raise FileFormatError(path, "mesh.faces", f"index outside 0..{len(verts) - 1}")
    lm = doc.get("landmarks", {})
    if not isinstance(lm, dict) or not all(isinstance(v, int) and 0 <= v < len(verts) for v in lm.values()):
        raise FileFormatError(path, "landmarks", "expected FDP id -> vertex index within the mesh")
    labels = None
    lab = doc.get("labels")
    if isinstance(lab, dict):
        parts = lab.get("parts", list(PARTS))
        per = lab.get("per_vertex")
        if not isinstance(per, list) or len(per) != len(verts) or not isinstance(parts, list):
            raise FileFormatError(path, "labels.per_vertex", f"expected {len(verts)} part indices")
        remap = np.array([PARTS.index(p) if p in PARTS else 0 for p in parts], dtype=np.int16)
        idx = _index_array(per, path, "labels.per_vertex")
        if idx.size and (idx.min() < 0 or idx.max() >= len(remap)):
            raise FileFormatError(path, "labels.per_vertex", "index outside labels.parts")
        labels = remap[idx]
    rig = rig_from_doc(doc.get("rig"), path)
    if rig.n_vertices != len(verts):
        raise FileFormatError(path, "rig.n_vertices", f"{rig.n_vertices} does not match the mesh ({len(verts)})")
    try:
        face = Face(verts, tris, rig, {str(k): int(v) for k, v in lm.items()}, labels,
                    str(doc.get("name", "face")))
    except ValueError as e:
        raise FileFormatError(path, "", str(e)) from None
    check_face(face, path)
    return face


# A face is in metres; anything beyond a kilometre is a unit mistake (and would overflow when deformed).
MAX_COORDINATE = 1e3
# The triangles span at least this along each axis (metres): a flat or collapsed mesh frames no camera.
MIN_EXTENT = 1e-4


def _index_array(values: object, path: object, field: str) -> NDArray[np.int64]:
    """``values`` as an int64 array of whole numbers, or one :class:`FileFormatError` naming ``field``."""
    if not isinstance(values, list):
        raise FileFormatError(path, field, "expected a list of integers")
    try:
        a = np.array(values, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise FileFormatError(path, field, "expected a list of integers") from None
    if a.ndim != 1 or not np.isfinite(a).all() or (a != np.round(a)).any() or (np.abs(a) > 2**31).any():
        raise FileFormatError(path, field, "expected a list of integers (vertex or part indices)")
    return a.astype(np.int64)
