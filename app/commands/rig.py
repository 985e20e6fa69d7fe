"""``mien rig MESH [--landmarks LANDMARKS.yaml] -o FACE.yaml``: rig any head mesh from its feature points.

The mesh is OBJ (read by Mien's own reader, which keeps the file's vertices) or anything trimesh reads (PLY, GLB,
OFF, STL); the landmarks file (optional: without it the points are detected) maps MPEG-4 FDP ids to
vertex indices or [x, y, z] points (see :mod:`facecore.meshio`). The rig comes from the same template as the
built-in head's (:mod:`facecore.template`); the result is one face file for ``--face`` (``mien/face@1``,
or ``@2`` with the mesh's UVs and materials).
"""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("rig", help="rig a head mesh from its MPEG-4 feature points (writes a mien/face file)",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("mesh", metavar="MESH", help="the head mesh (OBJ, PLY, GLB, OFF or STL)")
    p.add_argument("--landmarks", "-l", metavar="LANDMARKS.yaml",
                   help="FDP id -> vertex index or [x, y, z] (mien/landmarks@1); without it, or for the points "
                        "it lacks, the points are detected (MediaPipe Face Mesh, see docs/head.md)")
    p.add_argument("--save-landmarks", metavar="L.yaml",
                   help="write the feature points used (detected and given) as a landmarks file to correct")
    p.add_argument("-o", "--output", metavar="FACE.yaml", required=True, help="where to write the rigged face")
    p.add_argument("--name", help="the face's name (default: the mesh file's name)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from facecore.meshio import rig_mesh
    from facecore.yamlio import check_output_path

    check_output_path(args.output)  # before the fit, which takes seconds on a big mesh
    warns: list[str] = []  # what the mesh reader read past (a missing .mtl)
    face = (_rig_with_landmarks(args) if _detects(args)
            else rig_mesh(args.mesh, args.landmarks, name=args.name, warnings=warns))
    for w in warns:
        print(f"mien rig: warning: {w}", file=sys.stderr)
    _save_checked(face, args.output, args.mesh)
    rig = face.rig
    parts = [p for p, present in (("eyes", bool(rig.eyes)), ("jaw", rig.jaw is not None),
                                  ("tongue", rig.tongue is not None)) if present]
    print(f"mien rig: {face.n_vertices} vertices, {len(face.landmarks)} feature points, "
          f"{len(rig.muscles)} muscles, {len(rig.sphincters)} sphincters, {', '.join(parts)} -> {args.output}",
          file=sys.stderr)
    return 0


def _detects(args: argparse.Namespace) -> bool:
    """Feature points come (partly) from the detector: no landmarks file, one that lacks a required point,
    or --save-landmarks (which writes the points used)."""
    if args.landmarks is None or getattr(args, "save_landmarks", None):
        return True
    from app.landmarks.rigging import needs_detection
    from facecore.meshio import read_landmarks

    return needs_detection(read_landmarks(args.landmarks)[0])


def _rig_with_landmarks(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """The face from detected feature points, the landmarks file's overriding them (app.landmarks)."""
    from app.landmarks.rigging import rig_detected
    from facecore.yamlio import check_output_path

    if args.save_landmarks:
        check_output_path(args.save_landmarks)
    report: list[str] = []
    face = rig_detected(args.mesh, args.landmarks, name=args.name, save=args.save_landmarks, report=report)
    for line in report:
        print(f"mien rig: {line}" + (f" -> {args.save_landmarks}" if args.save_landmarks else ""), file=sys.stderr)
    return face


def _save_checked(face, output: str, mesh: str) -> None:  # type: ignore[no-untyped-def]
    """Write the face and read it back with the face reader before it replaces ``output``: ``mien rig``
    never writes a face that ``mien validate`` or ``--face`` would refuse."""
    import contextlib
    import os
    import tempfile
    from pathlib import Path

    from facecore.errors import FileFormatError, MienError, OutputError
    from facecore.face import check_face, load_face, save_face
    from facecore.yamlio import check_regular_output, file_mode_for

    out = Path(output)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".check.yaml", dir=out.parent)
    os.close(fd)
    try:
        check_face(face, mesh)  # the mesh is what is wrong, not the file about to be written
        save_face(face, tmp)
        try:
            load_face(tmp)
        except FileFormatError as e:
            raise MienError(f"{mesh}: the rigged face would not read back ({e.field or 'file'}: {e.reason}); "
                            f"nothing written") from None
        check_regular_output(out)
        with contextlib.suppress(OSError):
            os.chmod(tmp, file_mode_for(out))
        try:
            os.replace(tmp, out)
        except OSError as e:
            raise OutputError(out, f"cannot write ({e.strerror or e})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
