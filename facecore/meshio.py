"""Bring a user's head mesh in: load it, read its feature points, put it in metres and SPEC.md axes, rig it.

Mesh: anything trimesh loads as triangles (OBJ, PLY, GLB/GLTF, OFF, STL), vertex order kept, so vertex
indices in the landmarks file mean what they meant in the modelling program.

Landmarks (``mien/landmarks@1`` YAML)::

    schema: mien/landmarks@1
    units: mm                 # optional: m, cm, mm or in; without it the eye separation decides
    points:                   # FDP id -> vertex index, or a point [x, y, z] snapped to the nearest vertex
      "2.1": 1234
      "3.5": [31.8, 0.2, 78.5]
      ...
    parts:                    # optional: the connected component holding vertex N is this part
      tongue: 5821
      upper_teeth: 6120

A bare mapping of FDP ids (without ``schema``/``points``) is accepted too. Every point of
``facecore.template.REQUIRED`` must be there; all missing ones are named in one error.

Units and axes come from the feature points: the face frame (x from the right pupil 3.6 to the left 3.5,
y from the chin 2.1 up, z out of the face) is rotated onto the SPEC axes, and the mesh is scaled to metres
by ``units`` or, without it, by whichever of m / cm / mm / in gives an adult eye separation (ES0, about
64 mm). A file whose points cannot be a face (eye separation implausible in the stated units, the nose tip
behind the eyes, i.e. a mirrored mesh or swapped left/right points) is rejected with a message saying so.
7.1 (the top of the spine, inside the neck) may be given as an interior point: it becomes the head pivot,
and the landmark is the nearest vertex.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import FileFormatError, MienError
from .face import MAX_COORDINATE, PARTS, Face, Material, Surface, fdp_sort_key
from .rig import MAX_VERTICES, Rig
from .template import REQUIRED, face_frame, fit_rig

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

LANDMARKS_SCHEMA = "mien/landmarks@1"
_LANDMARK_FIELDS = ("schema", "units", "points", "parts")
# Mesh files are read whole by trimesh, which needs several times the file's size in memory: a 1.2M-vertex
# head is about 100 MB of OBJ. Refused before reading: bigger files, and (after reading) coordinates that no
# unit brings within MAX_COORDINATE metres (1e9 mm is 1000 km), which would also overflow on the way.
MAX_MESH_BYTES = 512 << 20
MAX_RAW_COORDINATE = 1e9
# What trimesh reads as triangles (the extensions ``load_mesh`` accepts).
MESH_FORMATS = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
# A point given as [x, y, z] is snapped to the nearest vertex; farther than this fraction of the mesh's
# bounding-box diagonal, it was not picked on this mesh (wrong units, another mesh, a typo). 7.1 is inside
# the neck by definition and may be as deep as the neck's radius.
SNAP_LIMIT = 0.05
SNAP_LIMIT_PIVOT = 0.35
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
# Adult eye (interpupillary) separation, m: 5th-95th percentile about 55-72 mm (Dodgson 2004); anything
# outside 40-100 mm after scaling is not a human head in those units.
ES_RANGE = (0.040, 0.100)
ES_TYPICAL = 0.064
# Where the pupils' midpoint lands in the SPEC frame: as on the built-in head, so cameras framing one frame
# the other.
PUPIL_MIDPOINT = np.array([0.0, 0.0, 0.0785])


def load_mesh(path: str | os.PathLike[str]) -> tuple[F64, I64]:
    """Vertices (V, 3) float64 and triangles (F, 3) int64 of a mesh file, in file order.

    Raises :class:`FileFormatError` (one line) for a missing, unreadable or empty mesh.
    """
    m = load_mesh_data(path)
    return m.positions, m.triangles


def load_mesh_data(path: str | os.PathLike[str]) -> MeshData:
    """A mesh file's positions (file order, file units), triangles and, for OBJ, its :class:`Surface`.

    OBJ is read by :func:`read_obj` (the ``v`` list exactly as written). PLY, OFF, GLB and glTF go through
    trimesh with ``process=False``, which keeps their stored vertex order (tested); STL, a triangle soup,
    has its coincident corners merged. Raises :class:`FileFormatError` (one line).
    """
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext not in MESH_FORMATS and not os.path.isdir(p):
        hint = " (a Mien YAML file? meshes are rigged with mien rig MESH --landmarks ...)" if ext in (
            ".yaml", ".yml") else ""
        from .yamlio import check_file_name

        check_file_name(p)
        raise FileFormatError(p, "", f"{ext or 'no extension'}: not a mesh format Mien reads "
                              f"(use {', '.join(MESH_FORMATS)}){hint}")
    if ext == ".obj":
        return read_obj(p)
    _read_mesh_checks(p)
    try:
        import trimesh

        mesh = trimesh.load(p, force="mesh", process=False)
        if ext == ".stl":
            # STL is a triangle soup: its vertex numbers mean nothing, and the rig needs shared vertices.
            mesh.merge_vertices()  # type: ignore[attr-defined]
    except ModuleNotFoundError as e:
        # trimesh guesses the encoding of text that is not UTF-8 with an optional package: the file is
        # binary garbage where text was expected (a corrupt or mislabelled file).
        what = "neither a binary STL nor text" if ext == ".stl" else "not UTF-8 text"
        raise FileFormatError(p, "", f"corrupt, or not a valid {ext[1:].upper()} file ({what}; trimesh needs "
                              f"{e.name!r} to guess other encodings)") from None
    except Exception as e:  # trimesh raises many kinds for bad files; the user needs one line
        text = " ".join(str(e).split())
        raise FileFormatError(p, "", f"cannot be read as {ext[1:].upper()}, truncated or corrupt? "
                              f"({e.__class__.__name__}: {text})"[:300]) from None
    verts = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    _check_mesh_arrays(p, verts, faces)
    surface = _trimesh_surface(mesh, len(faces), p) if ext in (".glb", ".gltf", ".ply") else None
    return MeshData(verts, faces, surface)


def _trimesh_surface(mesh: Any, n_faces: int, p: str) -> Surface | None:
    """UVs (per vertex, so per corner by the triangle's own indices) and the one material of a mesh trimesh
    read; None when it has neither."""
    vis = getattr(mesh, "visual", None)
    uv = getattr(vis, "uv", None)
    mat = getattr(vis, "material", None)
    if uv is None and mat is None:
        return None
    faces = np.asarray(mesh.faces, dtype=np.int64)
    uvs = np.zeros((0, 2)) if uv is None else np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    corner_uv = faces.copy() if len(uvs) == len(mesh.vertices) else np.full((n_faces, 3), -1, dtype=np.int64)
    mats: list[Material] = []
    if mat is not None:
        col = getattr(mat, "baseColorFactor", None)
        if col is None:
            col = getattr(mat, "diffuse", None)
        c = np.asarray(col if col is not None else [204, 204, 204, 255], dtype=np.float64).reshape(-1)
        c = c / 255.0 if c.max() > 1.0 else c
        alpha = float(c[3]) if len(c) > 3 else 1.0
        mats.append(Material(str(getattr(mat, "name", None) or "material"), (float(c[0]), float(c[1]), float(c[2])),
                             min(max(alpha, 0.0), 1.0)))
    tri_mat = np.zeros(n_faces, dtype=np.int64) if mats else np.full(n_faces, -1, dtype=np.int64)
    return Surface(uvs if len(uvs) == len(mesh.vertices) else np.zeros((0, 2)), corner_uv, np.zeros((0, 3)),
                   np.full((n_faces, 3), -1, dtype=np.int64), mats, tri_mat, [], None, np.eye(4), p)


def _read_mesh_checks(p: str) -> None:
    """The checks every mesh reader makes before reading (a regular file, not empty, not too big)."""
    import stat

    from .yamlio import check_file_name

    check_file_name(p)
    if os.path.isdir(p):
        raise FileFormatError(p, "", "is a folder, not a mesh file")
    try:
        st = os.stat(p)
    except OSError:
        raise FileFormatError(p, "", "no such file") from None
    if not stat.S_ISREG(st.st_mode):
        raise FileFormatError(p, "", "is not a regular file (a device or a pipe?)")
    if st.st_size == 0:
        raise FileFormatError(p, "", "the file is empty")
    if st.st_size > MAX_MESH_BYTES:
        raise FileFormatError(p, "", f"is {st.st_size / 2**20:,.0f} MiB; a mesh Mien reads is at most "
                              f"{MAX_MESH_BYTES / 2**20:,.0f} MiB (reading takes several times that in memory)")


def read_landmarks(path: str | os.PathLike[str]) -> tuple[dict[str, int | F64], str | None, dict[str, int]]:
    """Parse a landmarks file: (FDP id -> vertex index or (3,) point, units or None, part -> vertex)."""
    from .teach import FDP_IDS
    from .yamlio import load_yaml_text, not_a_mapping, read_file_bytes

    doc = load_yaml_text(read_file_bytes(path), path)
    if not isinstance(doc, dict):
        raise not_a_mapping(doc, path, "schema: mien/landmarks@1")
    units: str | None = None
    parts: dict[str, int] = {}
    if "schema" in doc:
        from .yamlio import check_schema

        check_schema(doc, path, "landmarks")
        for key in doc:
            if key not in _LANDMARK_FIELDS:
                raise FileFormatError(path, str(key), f"unknown field (expected {', '.join(_LANDMARK_FIELDS)})")
        pts = doc.get("points")
        if not isinstance(pts, dict):
            raise FileFormatError(path, "points", "missing or not a mapping of FDP id -> vertex or [x, y, z]")
        u = doc.get("units")
        if u is not None:
            if u not in UNITS:
                raise FileFormatError(path, "units", f"{u!r} is not one of {', '.join(UNITS)}")
            units = str(u)
        raw_parts = doc.get("parts", {}) or {}
        if not isinstance(raw_parts, dict):
            raise FileFormatError(path, "parts", "expected a mapping of part name -> vertex index")
        for name, v in raw_parts.items():
            if name not in PARTS:
                raise FileFormatError(path, f"parts.{name}", f"not a part name ({', '.join(PARTS)})")
            if not isinstance(v, int) or isinstance(v, bool):
                raise FileFormatError(path, f"parts.{name}", f"{v!r} is not a vertex index")
            parts[str(name)] = v
    else:
        pts = doc
    out: dict[str, int | F64] = {}
    for k, v in pts.items():
        key = str(k)
        try:
            tuple(int(x) for x in key.split("."))
            ok = key.count(".") == 1
        except ValueError:
            ok = False
        if not ok:
            raise FileFormatError(path, f"points.{key}", "not an FDP id like '8.3'")
        if key not in FDP_IDS:
            raise FileFormatError(path, f"points.{key}", "not an MPEG-4 feature point id (ISO/IEC 14496-2 "
                                  "Annex C: 2.1 .. 11.6)")
        if isinstance(v, bool):
            raise FileFormatError(path, f"points.{key}", f"{v!r} is not a vertex index or [x, y, z]")
        if isinstance(v, int):
            out[key] = v
        elif (isinstance(v, list) and len(v) == 3
              and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            try:
                a = np.array(v, dtype=np.float64)
            except OverflowError:  # a YAML integer beyond float range
                raise FileFormatError(path, f"points.{key}", "a coordinate is too large") from None
            if not np.isfinite(a).all():
                raise FileFormatError(path, f"points.{key}", "not all finite")
            out[key] = a
        else:
            raise FileFormatError(path, f"points.{key}", f"{v!r} is not a vertex index or [x, y, z]"[:200])
    return out, units, parts


def check_landmarks(path: str | os.PathLike[str]) -> tuple[dict[str, int | F64], str | None, dict[str, int]]:
    """:func:`read_landmarks`, and every point ``mien rig`` requires is there (all missing ones named in one
    line); what ``mien validate`` runs on a ``mien/landmarks@1`` file."""
    out, units, parts = read_landmarks(path)
    missing = [k for k in REQUIRED if k not in out]
    if missing:
        raise FileFormatError(path, "points", f"missing required feature points: {', '.join(missing)}")
    return out, units, parts


def _components(n: int, faces: I64) -> I64:
    from .head.meshing import components

    return components(n, faces)


def prepare(verts: F64, faces: I64, points: Mapping[str, int | F64], *, units: str | None = None,
            parts: Mapping[str, int] | None = None, where: str = "<landmarks>", mesh: str = "<mesh>",
            named: NDArray[np.int16] | None = None, to_file: F64 | None = None
            ) -> tuple[F64, dict[str, int], NDArray[np.int16], F64 | None]:
    """Resolve feature points to vertices and move the mesh into metres and SPEC axes.

    Returns (rest (V, 3) in metres/SPEC axes, FDP -> vertex, labels (V,), head pivot or None).
    ``named``: (V,) part labels from the mesh's material / group names (:func:`name_labels`, -1 where the
    names say nothing); applied after the eyeballs found around 3.5/3.6 and before ``parts``, which wins.
    ``to_file``: a (4, 4) array filled with the affine that takes ``rest`` back to the file's coordinates.
    Raises :class:`MienError` naming every missing required point at once, or what else is wrong.
    """
    n = len(verts)
    missing = [k for k in REQUIRED if k not in points]
    if missing:
        raise MienError(f"{where}: missing required feature points: {', '.join(missing)}")
    # 1. indices as given; points snapped to the nearest vertex
    from scipy.spatial import cKDTree

    tree = cKDTree(verts)
    lm: dict[str, int] = {}
    pivot_raw: F64 | None = None
    diag = float(np.linalg.norm(np.ptp(verts, axis=0)))
    for k, v in points.items():
        if isinstance(v, (int, np.integer)):
            if not 0 <= int(v) < n:
                raise MienError(f"{where}: points.{k}: vertex {v} is outside the mesh (0..{n - 1})")
            lm[k] = int(v)
        else:
            d, i = tree.query(np.asarray(v, dtype=np.float64))
            limit = (SNAP_LIMIT_PIVOT if k == "7.1" else SNAP_LIMIT) * diag
            if d > limit:
                xyz = ", ".join(f"{x:g}" for x in np.asarray(v, dtype=np.float64))
                raise MienError(f"{where}: points.{k}: [{xyz}] is {d:.3g} mesh units from the nearest vertex "
                                f"({d / diag:.0%} of the mesh's size): not a point on this mesh (other units or "
                                f"another mesh?)")
            lm[k] = int(i)
            if k == "7.1":
                pivot_raw = np.asarray(v, dtype=np.float64)
                pivot_dist = float(d)
    # 2. the face frame and the scale
    pos = {k: verts[v] for k, v in lm.items()}
    try:
        fr = face_frame(pos)
    except MienError as e:
        raise MienError(f"{where}: {e}") from None
    if units is not None:
        scale = UNITS[units]
        es_m = fr.es * scale
        if not ES_RANGE[0] <= es_m <= ES_RANGE[1]:
            raise MienError(f"{where}: units: {units}: the pupils (3.5 to 3.6) are {es_m * 1000:.1f} mm apart; "
                            f"an adult's are about {ES_TYPICAL * 1000:.0f} mm (wrong units?)")
    else:
        fits = [(abs(np.log(fr.es * s / ES_TYPICAL)), name, s) for name, s in UNITS.items()
                if ES_RANGE[0] <= fr.es * s <= ES_RANGE[1]]
        if not fits:
            raise MienError(f"{where}: the pupils (3.5 to 3.6) are {fr.es:g} mesh units apart, which is no "
                            f"adult's eye separation in m, cm, mm or in; set 'units'")
        scale = min(fits)[2]
    # 3. sanity of the frame: the nose in front of the eyes, the chin below them (a mirrored mesh or
    #    swapped left/right points put the nose behind)
    nose = fr.rot @ (pos["9.3"] - fr.origin)
    if nose[2] <= 0:
        raise MienError(f"{where}: the nose tip 9.3 is behind the eyes in the frame from 3.5/3.6 (left/right "
                        f"pupils) and 2.1 (chin): are 3.5 (the subject's left) and 3.6 swapped, or the mesh "
                        f"mirrored?")
    if (fr.rot @ (pos["8.3"] - pos["8.4"]))[0] <= 0:
        raise MienError(f"{where}: the mouth corners 8.3 (subject's left) and 8.4 are the wrong way round "
                        f"relative to the pupils 3.5 / 3.6")
    # 4. into metres and SPEC axes: rotate the face frame onto x, y, z; pupils' midpoint to PUPIL_MIDPOINT
    rest = (verts - fr.origin) @ fr.rot.T * scale + PUPIL_MIDPOINT
    if to_file is not None:  # file = rest' rot / scale + origin - ... : the inverse of the line above
        to_file[:] = np.eye(4)
        to_file[:3, :3] = fr.rot.T / scale
        to_file[:3, 3] = fr.origin - fr.rot.T @ PUPIL_MIDPOINT / scale
    # The face reader's limit, checked before the fit: mien rig never writes a face mien validate refuses.
    far = np.abs(rest).max(axis=1)
    if float(far.max()) > MAX_COORDINATE:
        i = int(np.argmax(far))
        raise FileFormatError(mesh, f"vertex {i}", f"lies {float(np.linalg.norm(rest[i])):.3g} m from the face "
                              f"once the mesh is in metres ({units or 'units from the eye separation'}), beyond "
                              f"the {MAX_COORDINATE:g} m a face may span (a stray vertex?)")
    pivot = None
    if pivot_raw is not None and pivot_dist * scale > 0.01:
        pivot = (pivot_raw - fr.origin) @ fr.rot.T * scale + PUPIL_MIDPOINT
    # 5. labels: parts named by a vertex of their component; eyeballs found as separate components
    labels = np.zeros(n, dtype=np.int16)
    comp = _components(n, faces)
    skin_comp = comp[lm["2.1"]]
    for side, pupil in (("eye_l", "3.5"), ("eye_r", "3.6")):
        c = comp[lm[pupil]]
        if c != skin_comp:
            labels[comp == c] = PARTS.index(side)
    if named is not None:
        labels = _apply_named(labels, np.asarray(named, dtype=np.int16), comp, rest, lm)
    for name, v in (parts or {}).items():
        if not 0 <= v < n:
            raise MienError(f"{where}: parts.{name}: vertex {v} is outside the mesh (0..{n - 1})")
        if comp[v] == skin_comp:
            raise MienError(f"{where}: parts.{name}: vertex {v} is on the skin, not on a separate part")
        labels[comp == comp[v]] = PARTS.index(name)
    return rest, dict(sorted(lm.items(), key=lambda kv: fdp_sort_key(kv[0]))), labels, pivot


def rig_mesh(mesh_path: str | os.PathLike[str], landmarks_path: str | os.PathLike[str],
             name: str | None = None, warnings: list[str] | None = None) -> Face:
    """Load a mesh and its landmarks file and rig it with the template: the face ``mien rig`` writes.

    The face keeps the file's vertex list; its :class:`Surface` (UVs, normals, materials, groups and the
    way back to the file's coordinates) rides along, and parts come from the names (:func:`name_labels`).
    Things read past (a missing MTL file) are appended to ``warnings``."""
    data = load_mesh_data(mesh_path)
    if warnings is not None:
        warnings.extend(data.warnings)
    points, units, parts = read_landmarks(landmarks_path)
    return rig_arrays(data.positions, data.triangles, points, units=units, parts=parts,
                      where=os.fspath(landmarks_path),
                      name=name or os.path.splitext(os.path.basename(os.fspath(mesh_path)))[0],
                      mesh=os.fspath(mesh_path), surface=data.surface)


def rig_arrays(verts: F64, faces: I64, points: Mapping[str, Any], *, units: str | None = None,
               parts: Mapping[str, int] | None = None, where: str = "<landmarks>", name: str = "face",
               mesh: str = "<mesh>", surface: Surface | None = None) -> Face:
    """:func:`rig_mesh` on arrays already in memory (``surface``: the mesh's, if it has one)."""
    named = name_labels(len(verts), faces, surface) if surface is not None else None
    to_file = np.eye(4)
    rest, lm, labels, pivot = prepare(verts, faces, points, units=units, parts=parts, where=where, mesh=mesh,
                                      named=named, to_file=to_file)
    try:
        rig = fit_rig(rest, faces, lm, labels, head_pivot=pivot)
    except (ValueError, MienError) as e:  # a rig that fails validation: the points do not describe this mesh
        raise MienError(f"{where}: the template does not fit this mesh ({e})") from None
    attach_to_skin(rig, rest, labels)
    cornea = labels == PARTS.index("cornea")
    for side, eye in rig.eyes.items():  # the template turns the eyeball parts; the cornea turns with them
        eye.weights[cornea & ((rest[:, 0] > 0) == (side == "l"))] = 1.0
    if surface is not None:
        surface.to_file = to_file
    return Face(rest, faces, rig, lm, labels, name, surface)


#: Parts the template does not rig that ride on the skin instead: each vertex takes the rig weights of its
#: nearest skin vertex (lashes turn with the lid, the eye occlusion and tear line follow the lids and cheek).
ATTACHED_PARTS = ("eyelashes", "shell")


def attach_to_skin(rig: Rig, rest: F64, labels: NDArray[np.int16]) -> None:
    """Give every vertex of :data:`ATTACHED_PARTS` the mask values and hinge weights of its nearest skin
    vertex, in place. The muscle fields are still evaluated at the vertex's own rest position, so a lash
    a millimetre off the lid moves as the lid does."""
    from scipy.spatial import cKDTree

    from .template import SKIN_PARTS

    att = np.flatnonzero(np.isin(labels, [PARTS.index(p) for p in ATTACHED_PARTS]))
    skin = np.flatnonzero(np.isin(labels, [PARTS.index(p) for p in SKIN_PARTS]))
    if att.size == 0 or skin.size == 0:
        return
    src = skin[cKDTree(rest[skin]).query(rest[att])[1]]
    for m in rig.masks.values():
        m[att] = m[src]
    hinges = [*rig.eyelids.values(), *([rig.jaw.hinge] if rig.jaw is not None else [])]
    for h in hinges:
        h.weights[att] = h.weights[src]
    if rig.head is not None:
        rig.head.weights[att] = rig.head.weights[src]


def name_labels(n: int, faces: I64, surface: Surface) -> NDArray[np.int16]:
    """(V,) part labels from the material, group and object names of each vertex's triangles
    (:func:`facecore.partnames.part_for_name`, material first); -1 where no name says anything, and
    ``TEETH`` (-2) for teeth that do not say upper or lower (:func:`prepare` splits them)."""
    from .partnames import part_for_name

    out = np.full(n, -1, dtype=np.int16)

    def code(name: str) -> int:
        part = part_for_name(name)
        if part is None:
            return -1
        return TEETH if part == "teeth" else PARTS.index(part)

    assert surface.triangle_material is not None and surface.triangle_group is not None
    for names, per_tri in ((surface.groups, surface.triangle_group),
                           ([m.name for m in surface.materials], surface.triangle_material)):
        if not names:
            continue
        # Groups first, then materials over them: the material wins where both say something.
        table = np.array([code(x) for x in names] + [-1], dtype=np.int16)
        tri_code = table[per_tri]  # -1 (no name) indexes the trailing -1
        said = tri_code != -1
        out[faces[said].ravel()] = np.repeat(tri_code[said], 3)
    return out


TEETH = -2


def _apply_named(labels: NDArray[np.int16], named: NDArray[np.int16], comp: I64, rest: F64,
                 lm: Mapping[str, int]) -> NDArray[np.int16]:
    """Labels with the name-derived parts laid over them; teeth that do not say upper or lower split per
    connected piece by the side of the mouth's parting line (between 2.2 and 2.3) its centre lies on."""
    out = labels.copy()
    said = named >= 0
    out[said] = named[said]
    teeth = np.flatnonzero(named == TEETH)
    if teeth.size:
        mouth_y = 0.5 * (rest[lm["2.2"], 1] + rest[lm["2.3"], 1])
        pieces = comp[teeth]
        ids, inv = np.unique(pieces, return_inverse=True)
        centre_y = np.bincount(inv, weights=rest[teeth, 1]) / np.bincount(inv)
        upper = centre_y[inv] >= mouth_y
        out[teeth] = np.where(upper, PARTS.index("upper_teeth"), PARTS.index("lower_teeth"))
    _find_cornea(out, rest)
    return out


def _find_cornea(labels: NDArray[np.int16], rest: F64) -> None:
    """Relabel, in place, the front of each sclera as ``cornea`` when the mesh has an iris but no cornea:
    a production eyeball is often one sclera sphere whose front (clear in its texture) covers a recessed
    iris, and drawn as a plain surface it hides the iris. The front is the sclera within
    :data:`CORNEA_DEG` of the gaze (+z, the face's forward) seen from the sphere fitted to the sclera."""
    sclera, iris = PARTS.index("sclera"), PARTS.index("iris")
    if (labels == PARTS.index("cornea")).any():
        return
    for side in (1.0, -1.0):
        s_ = np.flatnonzero((labels == sclera) & (rest[:, 0] * side > 0))
        if len(s_) < 10 or not ((labels == iris) & (rest[:, 0] * side > 0)).any():
            continue
        pts = rest[s_]
        a = np.hstack([2 * pts, np.ones((len(pts), 1))])
        centre = np.linalg.lstsq(a, (pts ** 2).sum(axis=1), rcond=None)[0][:3]
        d = pts - centre
        cos = d[:, 2] / np.maximum(np.linalg.norm(d, axis=1), 1e-12)
        front = s_[cos >= np.cos(np.radians(CORNEA_DEG))]
        if len(front) < len(s_) // 2:
            labels[front] = PARTS.index("cornea")


#: The cornea's angular radius on an eyeball, degrees: a 12 mm iris on a 24 mm eye is about 30 (asin 0.5).
CORNEA_DEG = 32.0


# ------------------------------------------------------------------------------------------------ OBJ


@dataclass(eq=False)
class MeshData:
    """A mesh file's own data: positions in the file's order and units, triangles, and the :class:`Surface`
    (UVs, per-corner normals, materials, groups) of the formats that carry one (OBJ; else None).

    ``warnings``: one line each, for things read past (a missing ``.mtl``, an unknown MTL statement)."""

    positions: F64
    triangles: I64
    surface: Surface | None = None
    warnings: list[str] = field(default_factory=list)


# OBJ statements that say nothing about a polygon mesh's triangles (free-form geometry, display hints):
# read past without a word.
_OBJ_IGNORED = frozenset(("s", "l", "p", "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm",
                          "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel", "c_interp", "d_interp", "lod",
                          "maplib", "usemap", "shadow_obj", "trace_obj", "ctech", "stech", "call", "csh"))
_WS = np.zeros(256, dtype=bool)
_WS[[9, 10, 11, 12, 13, 32]] = True  # what bytes.split() splits on


def _token_counts(data: bytes, n_lines: int) -> tuple[I64, I64]:
    """Whitespace-separated tokens of ``n_lines`` lines joined by b"\\n": (tokens per line (n_lines,), line of
    each token (T,)), the same tokens ``data.split()`` gives, in order. One numpy pass, no Python loop."""
    b = np.frombuffer(data, dtype=np.uint8)
    ws = _WS[b]
    start = ~ws & np.r_[True, ws[:-1]] if len(b) else np.zeros(0, dtype=bool)
    line = np.cumsum(b == 10) if len(b) else np.zeros(0, dtype=np.int64)
    tok_line = line[start].astype(np.int64)
    return np.bincount(tok_line, minlength=n_lines).astype(np.int64), tok_line


def _numbers(data: bytes, expected: int) -> F64 | None:
    """The ``expected`` whitespace-separated numbers of ``data`` as float64 (numpy's C text parser), or None
    if any token is not a number (the caller then finds the line)."""
    import warnings

    if expected == 0:
        return np.zeros(0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)  # numpy's "could not be read to its end"
            out: F64 = np.fromstring(data, dtype=np.float64, sep=" ")
    except (ValueError, DeprecationWarning):
        return None
    return out if len(out) == expected else None


def _first_bad_number(lines: list[bytes], skip: int = 1) -> tuple[int, str]:
    """(index into ``lines``, the token) of the first token after ``skip`` that is not a number; only run
    once the fast path has failed."""
    for i, ln in enumerate(lines):
        for tok in ln.split()[skip:]:
            try:
                float(tok)
            except ValueError:
                return i, tok.decode("utf-8", "replace")
    return -1, ""


def read_obj(path: str | os.PathLike[str]) -> MeshData:
    """Read a Wavefront OBJ keeping everything an artist made, with numpy doing the parsing.

    * positions: the ``v`` lines, in file order (extra numbers after x y z, a ``w`` or vertex colours,
      are read past); never re-indexed, merged or split;
    * polygons: ``f`` with ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` corners, 1-based or negative
      (relative) indices; quads and n-gons become a fan of triangles from their first corner (winding kept);
    * per-corner UVs (``vt``) and normals (``vn``), ``usemtl`` materials with their ``mtllib`` MTL files
      (``Kd``, ``map_Kd``, ``d`` / ``Tr``), ``o`` / ``g`` names per triangle;
    * ``#`` comments, blank lines and ``\\``-continued lines.

    Anything else (a statement that is not OBJ, a number that is not one, a corner naming a vertex that is
    not there) raises :class:`FileFormatError` naming the file and the line.
    """
    p = os.fspath(path)
    raw = _read_mesh_bytes(p)
    # 1. Lines. Continuations join lines (their numbers are kept for errors); CR and tabs are spaces.
    cont = [m.start() for m in re.finditer(rb"\\\r?\n", raw)]
    cont_line: I64 = np.zeros(0, dtype=np.int64)
    if cont:
        nl_before = np.cumsum(np.frombuffer(raw, dtype=np.uint8) == 10)
        cont_line = nl_before[np.array(cont)] - np.arange(len(cont))  # joined-text line of each join
        raw = re.sub(rb"\\\r?\n", b" ", raw)
    text = raw.replace(b"\r", b" ").replace(b"\t", b" ")
    lines = text.split(b"\n")

    def line_no(i: int) -> str:
        """1-based line number in the file of joined line i."""
        return f"line {i + 1 + int(np.searchsorted(cont_line, i, side='right'))}"

    # 2. What each line is, from its first bytes (numpy over the line starts).
    arr = np.frombuffer(text + b"\n   ", dtype=np.uint8)
    starts = np.r_[0, np.flatnonzero(arr[: len(text)] == 10) + 1].astype(np.int64)
    c0, c1, c2 = arr[starts], arr[starts + 1], arr[starts + 2]
    sp1 = (c1 == 32) | (c1 == 10)
    sp2 = (c2 == 32) | (c2 == 10)
    is_v = (c0 == ord("v")) & sp1
    is_vt = (c0 == ord("v")) & (c1 == ord("t")) & sp2
    is_vn = (c0 == ord("v")) & (c1 == ord("n")) & sp2
    is_f = (c0 == ord("f")) & sp1
    blank = (c0 == 10) | (c0 == ord("#"))
    other = np.flatnonzero(~(is_v | is_vt | is_vn | is_f | blank))
    v_idx = np.flatnonzero(is_v)
    f_idx = np.flatnonzero(is_f)
    # 3. The few other statements, one by one: names, materials, libraries; unknown ones are errors.
    mtl_at: list[tuple[int, str]] = []
    grp_at: list[tuple[int, str]] = []
    obj_name = ""
    libs: list[str] = []
    for i in other:
        ln = lines[i].strip()
        if not ln or ln.startswith(b"#"):
            continue
        try:
            s = ln.decode("utf-8")
        except UnicodeDecodeError:
            raise FileFormatError(p, line_no(int(i)), "not UTF-8 text (a binary or corrupt file?)") from None
        key, _, rest = s.partition(" ")
        rest = rest.strip()
        if key in ("v", "vt", "vn", "f"):  # indented
            raise FileFormatError(p, line_no(int(i)), f"{key!r} statement with leading spaces; Mien reads "
                                  f"statements at the start of a line")
        if key == "usemtl":
            mtl_at.append((int(i), rest))
        elif key == "mtllib":
            libs.extend(rest.split())
        elif key == "o":
            obj_name = rest
            grp_at.append((int(i), obj_name))
        elif key == "g":
            grp_at.append((int(i), f"{obj_name}/{rest}" if obj_name else rest))
        elif key not in _OBJ_IGNORED:
            shown = s if len(s) < 40 else s[:40] + "..."
            raise FileFormatError(p, line_no(int(i)), f"{shown!r} is not an OBJ statement")
    # 4. Positions, UVs, normals: numbers by numpy.
    def block(idx: NDArray[np.int64], what: str, need: int, keep: int) -> F64:
        cut = len(what)
        sel = [lines[i][cut:] for i in idx]
        if not sel:
            return np.zeros((0, keep))
        data = b"\n".join(sel)
        counts, _ = _token_counts(data, len(sel))
        nums = _numbers(data, int(counts.sum()))
        if nums is None:
            j, tok = _first_bad_number(sel, skip=0)
            raise FileFormatError(p, line_no(int(idx[j])), f"{what}: {tok!r} is not a number")
        short = np.flatnonzero(counts < need)
        if short.size:
            raise FileFormatError(p, line_no(int(idx[short[0]])), f"{what} needs {need} numbers")
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        out: F64 = nums[first[:, None] + np.arange(keep)]
        return out

    verts = block(v_idx, "v", 3, 3)
    uvs = _uv_block(block, np.flatnonzero(is_vt), lines)
    nrms = block(np.flatnonzero(is_vn), "vn", 3, 3)
    if len(verts) == 0:
        raise FileFormatError(p, "", "no vertices ('v' lines) in the file")
    bad = ~np.isfinite(verts).all(axis=1)
    if bad.any():
        raise FileFormatError(p, line_no(int(v_idx[np.argmax(bad)])), "v: not all finite")
    # 5. Faces: every corner token split at '/', all numbers parsed at once.
    if f_idx.size == 0:
        raise FileFormatError(p, "", "no faces ('f' lines) in the file")
    fl = [lines[i][1:] for i in f_idx]
    fdata = b"\n".join(fl)
    counts, tok_line = _token_counts(fdata, len(fl))
    few = np.flatnonzero(counts < 3)
    if few.size:
        raise FileFormatError(p, line_no(int(f_idx[few[0]])), f"f: {int(counts[few[0]])} corners; a face needs 3")
    n_tok = int(counts.sum())
    b = np.frombuffer(fdata, dtype=np.uint8)
    ws = _WS[b]
    tok_id = np.cumsum(~ws & np.r_[True, ws[:-1]]) - 1
    slash = b == ord("/")
    n_slash = np.bincount(tok_id[slash], minlength=n_tok)
    if (n_slash > 2).any():
        k = int(np.argmax(n_slash > 2))
        tok = fdata.split()[k].decode("utf-8", "replace")
        raise FileFormatError(p, line_no(int(f_idx[tok_line[k]])), f"f: corner {tok!r} is not v, v/vt, v//vn "
                              f"or v/vt/vn")
    # '//' (no vt) -> a 0.5 placeholder, which no index can be; every corner then has n_slash + 1 numbers.
    has_double = b"//" in fdata
    flat = (fdata.replace(b"//", b"/0.5/") if has_double else fdata).replace(b"/", b" ")
    nums = _numbers(flat, int((n_slash + 1).sum()))
    if nums is None:
        j, tok = _first_bad_number([x.replace(b"//", b"/0.5/").replace(b"/", b" ") for x in fl], skip=0)
        raise FileFormatError(p, line_no(int(f_idx[j])), f"f: {tok!r} is not a vertex index")
    width = n_slash + 1
    off = np.concatenate([[0], np.cumsum(width)[:-1]])
    vi = nums[off]
    ti = np.where(width >= 2, nums[np.minimum(off + 1, len(nums) - 1)], 0.5)
    ni = np.where(width >= 3, nums[np.minimum(off + 2, len(nums) - 1)], 0.5)
    # Negative indices count back from the last v / vt / vn before the face's line.
    n_before = [np.searchsorted(np.flatnonzero(m), f_idx)[tok_line] for m in (is_v, is_vt, is_vn)]

    def resolve(a: F64, n_b: I64, size: int, what: str, optional: bool) -> I64:
        absent = a == 0.5
        if not optional and absent.any():
            k = int(np.argmax(absent))
            raise FileFormatError(p, line_no(int(f_idx[tok_line[k]])), f"f: a corner without its {what} index")
        whole = (a == np.round(a)) | absent
        if not whole.all():
            k = int(np.argmax(~whole))
            raise FileFormatError(p, line_no(int(f_idx[tok_line[k]])), f"f: {a[k]:g} is not a whole {what} index")
        idx = np.where(a < 0, n_b + a, a - 1).astype(np.int64)
        out_of = ~absent & ((a == 0) | (idx < 0) | (idx >= n_b))
        if out_of.any():
            k = int(np.argmax(out_of))
            raise FileFormatError(p, line_no(int(f_idx[tok_line[k]])), f"f: {what} {int(a[k])} does not exist "
                                  f"(the file has {int(n_b[k])} {what} lines before this face; OBJ counts from 1)")
        idx[absent] = -1
        return idx

    cv = resolve(vi, n_before[0], len(verts), "v", False)
    ct = resolve(ti, n_before[1], len(uvs), "vt", True)
    cn = resolve(ni, n_before[2], len(nrms), "vn", True)
    # 6. Fans: face k with corners c0..c(n-1) -> (c0, ci, ci+1) for i in 1..n-2.
    face_first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    n_tri = counts - 2
    tri_face = np.repeat(np.arange(len(counts)), n_tri)
    step = np.arange(int(n_tri.sum())) - np.repeat(np.concatenate([[0], np.cumsum(n_tri)[:-1]]), n_tri)
    a0 = face_first[tri_face]
    corners = np.stack([a0, a0 + step + 1, a0 + step + 2], axis=1)
    tris = cv[corners]
    # 7. Material and group of each triangle: the last usemtl / g / o line before its face.
    line_of_tri = f_idx[tri_face]
    mat_names = list(dict.fromkeys(name for _, name in mtl_at))
    tri_mat = _last_before(mtl_at, mat_names, line_of_tri)
    grp_names = list(dict.fromkeys(name for _, name in grp_at))
    tri_grp = _last_before(grp_at, grp_names, line_of_tri)
    warnings: list[str] = []
    lib: dict[str, Material] = {}
    for name in libs:
        lib.update(read_mtl(os.path.join(os.path.dirname(p), name), warnings))
    if mat_names and not libs:
        warnings.append(f"{p}: materials used but no mtllib: they get a plain grey")
    missing = [n for n in mat_names if n not in lib]
    if missing and libs:
        warnings.append(f"{p}: usemtl {', '.join(missing[:5])}: not in {', '.join(libs)}; plain grey")
    mats = [lib.get(n, Material(n)) for n in mat_names]
    surf = Surface(uvs, ct[corners], nrms, cn[corners], mats, tri_mat, grp_names, tri_grp, np.eye(4), p)
    _check_mesh_arrays(p, verts, tris)
    return MeshData(verts, tris, surf, warnings)


def _uv_block(block: Any, idx: NDArray[np.int64], lines: list[bytes]) -> F64:
    """``vt u [v [w]]``: (U, 2), v = 0 where only u is given."""
    if idx.size == 0:
        return np.zeros((0, 2))
    one = block(idx, "vt", 1, 1)
    sel = [lines[i][2:] for i in idx]
    counts, _ = _token_counts(b"\n".join(sel), len(sel))
    if (counts >= 2).all():
        out: F64 = block(idx, "vt", 2, 2)
        return out
    two = np.zeros((len(one), 2))
    two[:, 0] = one[:, 0]
    has_v = counts >= 2
    if has_v.any():
        two[has_v] = block(idx[has_v], "vt", 2, 2)
    return two


def _last_before(at: list[tuple[int, str]], names: list[str], lines: I64) -> I64:
    """For each line number, the index into ``names`` of the last (line, name) statement before it; -1."""
    if not at:
        return np.full(len(lines), -1, dtype=np.int64)
    where = np.array([i for i, _ in at], dtype=np.int64)
    which = np.array([names.index(n) for _, n in at], dtype=np.int64)
    k = np.searchsorted(where, lines) - 1
    out: I64 = np.where(k >= 0, which[np.maximum(k, 0)], -1).astype(np.int64)
    return out


def read_mtl(path: str, warnings: list[str]) -> dict[str, Material]:
    """The materials of an MTL file: ``Kd`` (base colour), ``map_Kd`` (its texture, relative to the MTL
    file; options before the file name are read past), ``d`` (opacity) or ``Tr`` (1 - opacity). A missing
    file is a warning (the materials get a plain grey), not an error: OBJs travel without their MTL."""
    try:
        text = _read_mesh_bytes(path, what="material library").decode("utf-8", "replace")
    except FileFormatError as e:
        warnings.append(f"{e}; its materials get a plain grey")
        return {}
    out: dict[str, Material] = {}
    cur: Material | None = None
    for n, line in enumerate(text.replace("\\\n", " ").splitlines(), 1):
        s = line.split("#", 1)[0].strip() if not line.lstrip().startswith("map_") else line.strip()
        if not s:
            continue
        key, _, rest = s.partition(" ")
        rest = rest.strip()
        if key == "newmtl":
            cur = out[rest] = Material(rest)
            continue
        if cur is None:
            continue
        try:
            if key == "Kd":
                vals = [float(x) for x in rest.split()[:3]]
                cur.color = (vals[0], vals[1], vals[2]) if len(vals) == 3 else (vals[0],) * 3
            elif key == "d":
                cur.alpha = min(max(float(rest.split()[-1]), 0.0), 1.0)
            elif key == "Tr":
                cur.alpha = min(max(1.0 - float(rest.split()[-1]), 0.0), 1.0)
            elif key == "map_Kd" and rest:
                name = rest.split()[-1]
                cur.texture = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), name))
                if not os.path.isfile(cur.texture):
                    warnings.append(f"{path}: line {n}: map_Kd {name}: no such file; drawn without it")
                    cur.texture = None
        except (ValueError, IndexError):
            warnings.append(f"{path}: line {n}: {key}: not a number; ignored")
    return out


def _read_mesh_bytes(p: str, what: str = "mesh") -> bytes:
    """The file's bytes, with the checks every mesh reader makes first (a file, not too big, not empty)."""
    if what == "mesh":
        _read_mesh_checks(p)
    else:
        from .yamlio import check_file_name

        check_file_name(p)
        if not os.path.isfile(p):
            raise FileFormatError(p, "", "no such file")
    try:
        with open(p, "rb") as fh:
            return fh.read()
    except OSError as e:
        raise FileFormatError(p, "", f"cannot be read ({e.strerror or e})") from None


def _check_mesh_arrays(p: str, verts: F64, faces: I64) -> None:
    """The limits every mesh reader holds a mesh to (after reading)."""
    if verts.ndim != 2 or len(verts) == 0 or faces.ndim != 2 or len(faces) == 0:
        raise FileFormatError(p, "", "no triangles in the file")
    if not np.isfinite(verts).all():
        raise FileFormatError(p, "vertices", "not all finite")
    if len(verts) > MAX_VERTICES:
        raise FileFormatError(p, "vertices", f"{len(verts):,} vertices, more than the {MAX_VERTICES:,} a rig may have")
    big = float(np.abs(verts).max())
    if big > MAX_RAW_COORDINATE:
        i = int(np.argmax(np.abs(verts).max(axis=1)))
        raise FileFormatError(p, f"vertex {i}", f"a coordinate of {big:g}: beyond {MAX_RAW_COORDINATE:g} in any "
                              f"unit (a stray or corrupt vertex?)")
