"""The deformed mesh of a frame as OBJ (+ MTL) or PLY, laid back onto the artist's file vertex for vertex.

A face rigged from a mesh file keeps that file's vertex list (facecore.meshio), and its
:class:`~facecore.face.Surface` knows the way back to the file's units and axes (``to_file``). So an
exported frame has exactly the source's vertex count and order, in its coordinates: a tool that reads
the original can take the positions row by row (a blend shape, a cache frame). OBJ adds the UVs per corner
(``f v/vt``), the materials (``usemtl``, written to a ``.mtl`` beside it with ``Kd``, ``d`` and
``map_Kd``) and the group names; faces are the triangles Mien draws (quads were split from their first
corner). A face without a surface (the built-in head) is written in its own metres.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from facecore.face import Face
from facecore.yamlio import atomic_write_bytes, atomic_write_text

F64 = NDArray[np.float64]


def file_positions(face: Face, positions: F64) -> F64:
    """(V, 3) positions of ``face`` (metres, SPEC axes) in its source file's coordinates."""
    if face.surface is None:
        return np.asarray(positions, dtype=np.float64)
    return face.surface.file_positions(positions)


def obj_text(face: Face, positions: F64, mtl_name: str | None) -> str:
    """The OBJ text of one frame: ``v`` in the source's order and coordinates, ``vt``, ``usemtl`` / ``g``
    runs and ``f`` with 1-based indices."""
    p = file_positions(face, positions)
    out = io.StringIO()
    out.write(f"# Mien: {face.name}, {len(p)} vertices in the source's order\n")
    s = face.surface
    if mtl_name and s is not None and s.materials:
        out.write(f"mtllib {mtl_name}\n")
    np.savetxt(out, p, fmt="v %.9g %.9g %.9g")
    has_uv = s is not None and s.has_uv
    if has_uv:
        assert s is not None
        np.savetxt(out, s.uv, fmt="vt %.9g %.9g")
    tri = face.faces + 1
    mat = s.triangle_material if s is not None and s.triangle_material is not None else np.full(len(tri), -1)
    grp = s.triangle_group if s is not None and s.triangle_group is not None else np.full(len(tri), -1)
    # Runs of triangles with the same material and group, in the face's order.
    key = mat * (len(s.groups) + 2 if s is not None else 2) + grp
    cuts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[cuts[1:], len(tri)]
    for a, b in zip(cuts, ends, strict=True):
        if s is not None and grp[a] >= 0:
            out.write(f"g {s.groups[int(grp[a])].split('/')[-1]}\n")
        if s is not None and mat[a] >= 0:
            out.write(f"usemtl {s.materials[int(mat[a])].name}\n")
        if has_uv:
            assert s is not None
            uv = s.corner_uv[a:b] + 1
            if (uv > 0).all():
                rows = np.stack([tri[a:b], uv], axis=2).reshape(b - a, 6)
                np.savetxt(out, rows, fmt="f %d/%d %d/%d %d/%d")
                continue
        np.savetxt(out, tri[a:b], fmt="f %d %d %d")
    return out.getvalue()


def mtl_text(face: Face, folder: Path) -> str:
    """The ``.mtl`` of a face's materials; texture paths relative to ``folder`` where that is shorter."""
    s = face.surface
    lines = ["# Mien"]
    for m in s.materials if s is not None else []:
        lines += [f"newmtl {m.name}", "Kd " + " ".join(f"{c:.6g}" for c in m.color), f"d {m.alpha:.6g}"]
        if m.texture:
            try:
                rel = os.path.relpath(m.texture, folder)
            except ValueError:  # another drive (Windows)
                rel = m.texture
            lines.append(f"map_Kd {rel}")
    return "\n".join(lines) + "\n"


def write_obj(path: str | os.PathLike[str], face: Face, positions: F64, *, mtl: str | None = None) -> None:
    """One frame as OBJ, atomically; ``mtl``: the name of the ``.mtl`` it refers to (written by the caller,
    :func:`write_mtl`), or None for no materials."""
    atomic_write_text(path, obj_text(face, positions, mtl))


def write_mtl(path: str | os.PathLike[str], face: Face, folder: str | os.PathLike[str] | None = None) -> None:
    """The ``.mtl``; texture paths relative to ``folder`` (where the file ends up; default its folder)."""
    atomic_write_text(path, mtl_text(face, Path(folder if folder is not None else Path(path).parent).resolve()))


def write_ply(path: str | os.PathLike[str], face: Face, positions: F64) -> None:
    """One frame as binary little-endian PLY: the vertices in the source's order and coordinates, with a
    per-vertex ``s, t`` where every corner of the vertex agrees on its UV, and the triangles."""
    p = file_positions(face, positions).astype(np.float32)
    n = len(p)
    head = ["ply", "format binary_little_endian 1.0", f"comment Mien: {face.name}", f"element vertex {n}",
            "property float x", "property float y", "property float z"]
    s = face.surface
    uv_v = None
    if s is not None and s.has_uv:
        # PLY has one UV per vertex; where a seam gives a vertex two, the first corner's is written.
        uv_v = np.zeros((n, 2), dtype=np.float32)
        ok = s.corner_uv >= 0
        uv_v[face.faces[ok][::-1]] = s.uv[s.corner_uv[ok][::-1]]
        head += ["property float s", "property float t"]
    head += [f"element face {len(face.faces)}", "property list uchar int vertex_indices", "end_header"]
    vert = p if uv_v is None else np.hstack([p, uv_v])
    faces = np.zeros(len(face.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = face.faces
    data = ("\n".join(head) + "\n").encode("ascii") + vert.astype("<f4").tobytes() + faces.tobytes()
    atomic_write_bytes(path, data)


__all__ = ["file_positions", "mtl_text", "obj_text", "write_mtl", "write_obj", "write_ply"]
