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
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import FileFormatError, MienError
from .face import MAX_COORDINATE, PARTS, Face, fdp_sort_key
from .rig import MAX_VERTICES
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
    import stat

    from .yamlio import check_file_name

    p = os.fspath(path)
    check_file_name(p)
    if os.path.isdir(p):
        raise FileFormatError(p, "", "is a folder, not a mesh file")
    try:
        st = os.stat(p)
    except OSError:
        raise FileFormatError(p, "", "no such file") from None
    if not stat.S_ISREG(st.st_mode):
        raise FileFormatError(p, "", "is not a regular file (a device or a pipe?)")
    ext = os.path.splitext(p)[1].lower()
    if ext not in MESH_FORMATS:
        hint = " (a Mien YAML file? meshes are rigged with mien rig MESH --landmarks ...)" if ext in (
            ".yaml", ".yml") else ""
        raise FileFormatError(p, "", f"{ext or 'no extension'}: not a mesh format Mien reads "
                              f"(use {', '.join(MESH_FORMATS)}){hint}")
    if st.st_size == 0:
        raise FileFormatError(p, "", "the file is empty")
    if st.st_size > MAX_MESH_BYTES:
        raise FileFormatError(p, "", f"is {st.st_size / 2**20:,.0f} MiB; a mesh Mien reads is at most "
                              f"{MAX_MESH_BYTES / 2**20:,.0f} MiB (reading takes several times that in memory)")
    try:
        import trimesh

        mesh = trimesh.load(p, force="mesh", process=False, maintain_order=True)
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
    return verts, faces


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
            parts: Mapping[str, int] | None = None, where: str = "<landmarks>", mesh: str = "<mesh>"
            ) -> tuple[F64, dict[str, int], NDArray[np.int16], F64 | None]:
    """Resolve feature points to vertices and move the mesh into metres and SPEC axes.

    Returns (rest (V, 3) in metres/SPEC axes, FDP -> vertex, labels (V,), head pivot or None).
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
    for name, v in (parts or {}).items():
        if not 0 <= v < n:
            raise MienError(f"{where}: parts.{name}: vertex {v} is outside the mesh (0..{n - 1})")
        if comp[v] == skin_comp:
            raise MienError(f"{where}: parts.{name}: vertex {v} is on the skin, not on a separate part")
        labels[comp == comp[v]] = PARTS.index(name)
    return rest, dict(sorted(lm.items(), key=lambda kv: fdp_sort_key(kv[0]))), labels, pivot


def rig_mesh(mesh_path: str | os.PathLike[str], landmarks_path: str | os.PathLike[str],
             name: str | None = None) -> Face:
    """Load a mesh and its landmarks file and rig it with the template: the face ``mien rig`` writes."""
    verts, faces = load_mesh(mesh_path)
    points, units, parts = read_landmarks(landmarks_path)
    return rig_arrays(verts, faces, points, units=units, parts=parts, where=os.fspath(landmarks_path),
                      name=name or os.path.splitext(os.path.basename(os.fspath(mesh_path)))[0],
                      mesh=os.fspath(mesh_path))


def rig_arrays(verts: F64, faces: I64, points: Mapping[str, Any], *, units: str | None = None,
               parts: Mapping[str, int] | None = None, where: str = "<landmarks>", name: str = "face",
               mesh: str = "<mesh>") -> Face:
    """:func:`rig_mesh` on arrays already in memory."""
    rest, lm, labels, pivot = prepare(verts, faces, points, units=units, parts=parts, where=where, mesh=mesh)
    try:
        rig = fit_rig(rest, faces, lm, labels, head_pivot=pivot)
    except (ValueError, MienError) as e:  # a rig that fails validation: the points do not describe this mesh
        raise MienError(f"{where}: the template does not fit this mesh ({e})") from None
    return Face(rest, faces, rig, lm, labels, name)
