"""A face: a rest mesh, its part labels and feature points, and the rig that deforms it.

The face object only holds arrays (and caches the rig's linear basis); :mod:`facecore.deform` does the
work. Saved as ``schema: mien/face@1`` YAML with the mesh, labels, landmarks and rig inline, so one file is
everything ``--face`` needs. A face rigged from an artist's mesh also carries its :class:`Surface` (UVs,
per-corner normals, materials, group names and the way back to the file's coordinates); such a face is
saved as ``mien/face@2``, because a face@1 reader would silently drop all of that. face@1 files still read.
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
I64 = NDArray[np.int64]
FACE_SCHEMA = "mien/face@1"
#: Written when the face has a :class:`Surface`; both versions are read.
FACE_SCHEMA_SURFACE = "mien/face@2"
FACE_VERSIONS = (1, 2)

# Part labels the renderer shades apart (issue: the built-in head). A mesh without a part simply has no
# vertex with its label.
PARTS: tuple[str, ...] = ("skin", "eye_l", "eye_r", "upper_teeth", "lower_teeth", "gums", "mouth", "tongue",
                          "lids", "lips", "sclera", "iris", "pupil", "brows", "eyelashes", "cornea", "shell",
                          "hair")
# "eyelashes", "cornea" and "shell" (a production head's helper shells: eye occlusion, tear line, lacrimal
# fluid, eye blend) come from a mesh's material / group names (facecore.partnames); "hair" is the built-in
# head's scalp under its short hair (skin for the rig, shaded as hair). Appended, so the indices of the
# older parts (and every cached head) keep their meaning.


@dataclass
class Material:
    """One material of the source mesh (an OBJ ``newmtl``, a glTF material).

    ``color``: base colour, linear RGB in [0, 1] (MTL ``Kd``); ``alpha``: 1 opaque, 0 invisible (MTL ``d``,
    or 1 - ``Tr``); ``texture``: the base-colour image (MTL ``map_Kd``) as an absolute path, or None.
    """

    name: str
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    alpha: float = 1.0
    texture: str | None = None


@dataclass(eq=False)
class Surface:
    """What an artist's mesh carries beside its positions, per triangle corner: never a reason to split a
    vertex (a UV seam splits vertices only in the renderer's draw buffers and in glTF export).

    Attributes
    ----------
    uv : (U, 2) float64 texture coordinates (OBJ ``vt``), or (0, 2)
    corner_uv : (F, 3) int64 index into ``uv`` per triangle corner, -1 where the file gives none
    normals : (N, 3) float64 normals (OBJ ``vn``), or (0, 3)
    corner_normal : (F, 3) int64 index into ``normals`` per corner, -1 where none
    materials : the file's materials
    triangle_material : (F,) int64 index into ``materials``, -1 for none
    groups : names of the ``o`` / ``g`` groups (``"object/group"``)
    triangle_group : (F,) int64 index into ``groups``, -1 for none
    to_file : (4, 4) float64 affine taking the face's positions (metres, SPEC axes) back to the source
        file's coordinates (its units and axes): what an export lays back onto the original mesh
    source : the mesh file the face was rigged from (informational)
    """

    uv: F64
    corner_uv: I64
    normals: F64
    corner_normal: I64
    materials: list[Material] = field(default_factory=list)
    triangle_material: I64 | None = None
    groups: list[str] = field(default_factory=list)
    triangle_group: I64 | None = None
    to_file: F64 = field(default_factory=lambda: np.eye(4))
    source: str = ""

    def check(self, n_triangles: int) -> None:
        """Shapes and index ranges; raises ``ValueError`` naming the field."""
        self.uv = np.asarray(self.uv, dtype=np.float64).reshape(-1, 2)
        self.normals = np.asarray(self.normals, dtype=np.float64).reshape(-1, 3)
        self.corner_uv = np.asarray(self.corner_uv, dtype=np.int64).reshape(-1, 3)
        self.corner_normal = np.asarray(self.corner_normal, dtype=np.int64).reshape(-1, 3)
        tm = self.triangle_material
        self.triangle_material = np.full(n_triangles, -1, dtype=np.int64) if tm is None else np.asarray(
            tm, dtype=np.int64).reshape(-1)
        tg = self.triangle_group
        self.triangle_group = np.full(n_triangles, -1, dtype=np.int64) if tg is None else np.asarray(
            tg, dtype=np.int64).reshape(-1)
        self.to_file = np.asarray(self.to_file, dtype=np.float64).reshape(4, 4)
        for name, idx, size in (("corner_uv", self.corner_uv, len(self.uv)),
                                ("corner_normal", self.corner_normal, len(self.normals)),
                                ("triangle_material", self.triangle_material, len(self.materials)),
                                ("triangle_group", self.triangle_group, len(self.groups))):
            if len(idx) != n_triangles:
                raise ValueError(f"surface.{name}: {len(idx)} rows for {n_triangles} triangles")
            if idx.size and (idx.min() < -1 or idx.max() >= size):
                raise ValueError(f"surface.{name}: index outside -1..{size - 1}")
        if not (np.isfinite(self.uv).all() and np.isfinite(self.normals).all() and np.isfinite(self.to_file).all()):
            raise ValueError("surface: uv, normals and to_file must be finite")
        if abs(np.linalg.det(self.to_file[:3, :3])) < 1e-300:
            raise ValueError("surface.to_file: not invertible")
        for m in self.materials:
            if not (len(m.color) == 3 and all(np.isfinite(m.color)) and 0.0 <= m.alpha <= 1.0):
                raise ValueError(f"surface.materials.{m.name}: colour must be 3 numbers and alpha in [0, 1]")

    @property
    def has_uv(self) -> bool:
        return bool(len(self.uv)) and bool((self.corner_uv >= 0).any())

    def file_positions(self, positions: F64) -> F64:
        """(V, 3) face positions (metres, SPEC axes) in the source file's coordinates."""
        p = np.asarray(positions, dtype=np.float64)
        out: F64 = p @ self.to_file[:3, :3].T + self.to_file[:3, 3]
        return out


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
    surface : the source mesh's UVs, normals, materials and groups (:class:`Surface`), or None
    """

    rest: F64
    faces: NDArray[np.int64]
    rig: Rig
    landmarks: dict[str, int] = field(default_factory=dict)
    labels: NDArray[np.int16] | None = None
    name: str = "face"
    surface: Surface | None = None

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
        if self.surface is not None:
            self.surface.check(len(self.faces))
        self.rest.setflags(write=False)

    @property
    def n_vertices(self) -> int:
        return len(self.rest)

    @cached_property
    def basis(self) -> csr_matrix:
        """The rig's sparse linear displacement basis (3V, 26), built on first use: its muscles and
        sphincters plus the skin's secondary motion (:mod:`facecore.bulges`) the rig asks for."""
        from .bulges import secondary_fields
        from .deform import linear_basis

        return linear_basis(self.rest, self.rig, secondary_fields(self))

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
    doc: dict[str, Any] = {
        "schema": FACE_SCHEMA if face.surface is None else FACE_SCHEMA_SURFACE,
        "name": face.name,
        "mesh": {"vertices": [float(x) for x in face.rest.ravel()],
                 "faces": [int(x) for x in face.faces.ravel()]},
        "labels": {"parts": list(PARTS), "per_vertex": [int(x) for x in face.labels]},
        "landmarks": {k: int(v) for k, v in sorted(face.landmarks.items(), key=lambda kv: fdp_sort_key(kv[0]))},
        "rig": rig_to_doc(face.rig),
    }
    if face.surface is not None:
        doc["surface"] = surface_to_doc(face.surface)
    return doc


def surface_to_doc(s: Surface) -> dict[str, Any]:
    """The ``surface:`` mapping of a face@2 file (flat number lists, as the mesh is stored)."""
    assert s.triangle_material is not None and s.triangle_group is not None
    return {
        "source": s.source,
        "to_file": [float(x) for x in s.to_file.ravel()],
        "uv": [float(x) for x in s.uv.ravel()],
        "corner_uv": [int(x) for x in s.corner_uv.ravel()],
        "normals": [float(x) for x in s.normals.ravel()],
        "corner_normal": [int(x) for x in s.corner_normal.ravel()],
        "materials": [{"name": m.name, "color": [float(c) for c in m.color], "alpha": float(m.alpha),
                       **({"texture": m.texture} if m.texture else {})} for m in s.materials],
        "triangle_material": [int(x) for x in s.triangle_material],
        "groups": list(s.groups),
        "triangle_group": [int(x) for x in s.triangle_group],
    }


def surface_from_doc(doc: object, path: object, n_triangles: int) -> Surface:
    """A :class:`Surface` from a face@2 ``surface:`` mapping; every problem one :class:`FileFormatError`."""
    if not isinstance(doc, dict):
        raise FileFormatError(path, "surface", "expected a mapping")

    def floats(key: str, width: int) -> F64:
        v = doc.get(key, [])
        try:
            a = np.array(v if v is not None else [], dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise FileFormatError(path, f"surface.{key}", "expected a list of numbers") from None
        if a.ndim != 1 or a.size % width or not np.isfinite(a).all():
            raise FileFormatError(path, f"surface.{key}", f"expected a list of finite numbers, {width} per row")
        return a.reshape(-1, width)

    def ints(key: str, width: int, count: int) -> I64:
        v = doc.get(key)
        if v is None or v == []:
            return np.full((count, width), -1, dtype=np.int64)
        a = _index_array(v, path, f"surface.{key}")
        if a.size != count * width:
            raise FileFormatError(path, f"surface.{key}", f"{a.size} entries, expected {count * width}")
        return a.reshape(count, width)

    mats = []
    raw = doc.get("materials") or []
    if not isinstance(raw, list):
        raise FileFormatError(path, "surface.materials", "expected a list")
    for i, m in enumerate(raw):
        where = f"surface.materials[{i}]"
        if not isinstance(m, dict) or not isinstance(m.get("name"), str):
            raise FileFormatError(path, where, "expected a mapping with a name")
        col = m.get("color", [0.8, 0.8, 0.8])
        alpha = m.get("alpha", 1.0)
        tex = m.get("texture")
        if (not isinstance(col, list) or len(col) != 3
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in col)):
            raise FileFormatError(path, f"{where}.color", "expected [r, g, b]")
        if not isinstance(alpha, (int, float)) or isinstance(alpha, bool) or not 0 <= alpha <= 1:
            raise FileFormatError(path, f"{where}.alpha", "expected a number in [0, 1]")
        if tex is not None and not isinstance(tex, str):
            raise FileFormatError(path, f"{where}.texture", "expected a file path")
        mats.append(Material(m["name"], (float(col[0]), float(col[1]), float(col[2])), float(alpha), tex))
    groups = doc.get("groups") or []
    if not isinstance(groups, list) or not all(isinstance(g, str) for g in groups):
        raise FileFormatError(path, "surface.groups", "expected a list of names")
    to_file = floats("to_file", 4)
    if to_file.shape != (4, 4):
        raise FileFormatError(path, "surface.to_file", "expected 16 numbers (a 4x4 matrix, row by row)")
    surf = Surface(floats("uv", 2), ints("corner_uv", 3, n_triangles), floats("normals", 3),
                   ints("corner_normal", 3, n_triangles), mats, ints("triangle_material", 1, n_triangles)[:, 0],
                   [str(g) for g in groups], ints("triangle_group", 1, n_triangles)[:, 0], to_file,
                   str(doc.get("source", "")))
    try:
        surf.check(n_triangles)
    except ValueError as e:
        field_, _, reason = str(e).partition(": ")
        raise FileFormatError(path, field_, reason) from None
    return surf


def save_face(face: Face, path: str | os.PathLike[str]) -> None:
    """Write ``mien/face@1`` YAML (``mien/face@2`` for a face with a :class:`Surface`) atomically. A face
    the reader would refuse (:func:`check_face`) is refused here instead, before anything is written."""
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
    """Read a ``mien/face@1`` or ``mien/face@2`` file; every problem is one :class:`FileFormatError` line."""
    doc, version = load_document(path, "face", FACE_VERSIONS)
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
    surface = None
    if version >= 2 and doc.get("surface") is not None:
        surface = surface_from_doc(doc["surface"], path, len(tris))
    elif "surface" in doc:
        raise FileFormatError(path, "surface", "needs schema mien/face@2 (a face@1 reader would ignore it)")
    try:
        face = Face(verts, tris, rig, {str(k): int(v) for k, v in lm.items()}, labels,
                    str(doc.get("name", "face")), surface)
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
