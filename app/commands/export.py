"""``mien export``: a motion unit to glTF (morph targets + animation), an MPEG-4 FAP file or CSV.

    mien export UNIT.yaml -o OUT.glb|.gltf|.fap|.csv [--face FACE.yaml] [--fps N] [--tol T] [--no-normals]

* ``.glb`` / ``.gltf``: the face with one morph target per muscle and sphincter plus baked rotation
  targets, and the unit sampled at ``--fps`` (default 30; the unit's own keys are always among the
  samples). ``--tol`` is the baking tolerance as a fraction of the head height (default 1e-5, 0 keeps a
  rotation target for every sample). ``--no-normals`` halves the file. See docs/interop.md.
* ``.fap``: MPEG-4 FAPs at ``--fps`` (default 25) in the face's FAP units.
* ``.csv``: one row per frame at ``--fps`` (default 30), one column per control.
* ``.obj`` / ``.ply``: the deformed mesh, with exactly the source mesh's vertex count and order, in its
  units and axes (a face rigged from a file), the UVs and (OBJ) the materials in a ``.mtl`` beside it.
  ``--time T`` writes the one frame at T seconds to OUT; without it every frame at ``--fps`` (default 30)
  is written as ``OUT_0000.obj``, ``OUT_0001.obj``, ... (one file per frame, the way OBJ sequences are
  read back: Blender's mesh sequence cache, Houdini's ``$F`` file SOP), all in one transaction.

UNIT may be a preset name (``happy``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from app.commands._options import about, fps, number
from facecore.errors import MienError

FORMATS = (".glb", ".gltf", ".fap", ".csv", ".obj", ".ply")
DEFAULT_FPS = {".glb": 30.0, ".gltf": 30.0, ".fap": 25.0, ".csv": 30.0, ".obj": 30.0, ".ply": 30.0}


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("export", help="export a unit as glTF (.glb/.gltf), MPEG-4 FAPs (.fap), CSV or the "
                       "deformed mesh (.obj/.ply)")
    p.add_argument("unit", metavar="UNIT.yaml", help="a mien/unit@1 file or a preset name")
    p.add_argument("-o", "--output", required=True, metavar="OUT.glb|.gltf|.fap|.csv|.obj|.ply")
    p.add_argument("--time", type=number(-1e9, 1e9, what="seconds"), default=None,
                   help="OBJ/PLY: the one frame at this time (default: every frame at --fps, OUT_0000.obj ...)")
    p.add_argument("--face", metavar="FACE.yaml", help="a face file from mien rig (default: the built-in head)")
    p.add_argument("--fps", type=fps(1000.0), help="samples per second (default 30; 25 for .fap)")
    p.add_argument("--tol", type=number(0.0, 1.0, what="a fraction of the head height"), default=None,
                   help="glTF: rotation baking tolerance, fraction of head height (default 1e-5)")
    p.add_argument("--no-normals", action="store_true",
                   help="glTF: leave out the normals and their morph deltas (about half the file)")
    p.set_defaults(func=run)


def sample_times(start: float, end: float, fps: float, keys: np.ndarray) -> np.ndarray:
    """Uniform samples from ``start`` to ``end`` at ``fps`` merged with the unit's own key times."""
    from facecore.motion import uniform_times

    t = np.union1d(uniform_times(start, end, fps), keys)
    keep = np.concatenate([[True], np.diff(t) > 1e-9])  # a key within a nanosecond of a sample is that sample
    out: np.ndarray = t[keep]
    return out


def fap_mapping(face, face_arg: str | None):  # type: ignore[no-untyped-def]
    """``FapMapping(face)``; a face without the feature points the FAP units need is an error that names
    the ``--face`` file it came from (the mapping only knows the face's name)."""
    from facecore.fap import FapMapping

    try:
        return FapMapping(face)
    except MienError as e:
        if face_arg:
            raise MienError(f"{face_arg}: {e}") from None
        raise


def run(args: argparse.Namespace) -> int:
    from app.commands.compose import read_unit_arg
    from app.render.output import resolve_face

    out = Path(args.output)
    fmt = out.suffix.lower()
    if fmt not in FORMATS:
        raise MienError(f"{out}: unknown export type {fmt or '(none)'!r}; use {', '.join(FORMATS)}")
    fps = DEFAULT_FPS[fmt] if args.fps is None else float(args.fps)
    if not (math.isfinite(fps) and 0 < fps <= 1000):
        raise MienError(f"--fps {args.fps!r}: expected frames per second in (0, 1000]")
    if args.tol is not None and not (math.isfinite(args.tol) and args.tol >= 0):
        raise MienError(f"--tol {args.tol!r}: expected a fraction of the head height >= 0")
    if (args.tol is not None or args.no_normals) and fmt not in (".glb", ".gltf"):
        raise MienError("--tol and --no-normals apply to glTF export only")
    if args.time is not None and fmt not in (".obj", ".ply"):
        raise MienError("--time applies to .obj and .ply export only (one frame)")
    from facecore.yamlio import check_output_path

    check_output_path(out)
    unit = read_unit_arg(args.unit)
    name = getattr(unit, "name", "unit")

    if fmt == ".csv":
        from app.export.csv import write_csv
        from facecore.motion import uniform_times

        with about(args.unit):
            t = uniform_times(unit.start, unit.end, fps)
        write_csv(out, t, unit.sample(t).reshape(len(t), -1))
        print(f"wrote {out} ({len(t)} frames at {fps:g} fps, 39 controls)")
        return 0

    face = resolve_face(args.face)
    if fmt in (".obj", ".ply"):
        return _export_mesh(out, fmt, face, unit, args.time, fps, args.unit)
    if fmt == ".fap":
        from app.commands.compose import print_warnings
        from facecore.fap import unit_to_fap, write_fap

        mapping = fap_mapping(face, args.face)
        with about(args.unit):
            stream = unit_to_fap(face, unit, fps, mapping=mapping)
        write_fap(stream, out)
        # From the keys: between keys a control stays within its key values, so a muscle at 0 at every key
        # never moves.
        poor = mapping.poorly_carried(unit.values)
        if poor:
            from facecore.fap import POOR_VISIBILITY

            names = ", ".join(f"{n} ({v:.2f})" for n, v in poor)
            print_warnings([f"{out}: FAPs carry {names} poorly on face {face.name!r} (under "
                            f"{POOR_VISIBILITY:g} of the muscle's skin movement lies along a FAP axis): that "
                            f"part of the motion is mostly not in the file"])
        n_faps = int(stream.mask[0].sum()) if stream.n_frames else 0
        print(f"wrote {out} ({stream.n_frames} frames at {fps:g} fps, {n_faps} FAPs, face {face.name!r})")
        return 0

    from app.export.gltf import DEFAULT_TOL, write_gltf

    with about(args.unit):
        t = sample_times(unit.start, unit.end, fps, unit.times)
    values = unit.sample(t).reshape(len(t), -1)
    t = t - min(float(t[0]), 0.0)  # glTF animation times start at 0 or later
    tol = DEFAULT_TOL if args.tol is None else float(args.tol)
    baked = write_gltf(out, face, t, values, name=name, tol=tol, normals=not args.no_normals)
    n_rigid = len(baked.names) - 26
    mb = out.stat().st_size / 1e6
    print(f"wrote {out} ({mb:.1f} MB: {len(t)} keys, 26 muscle + {n_rigid} rotation targets, {face.n_vertices} "
          f"vertices, baking error {baked.max_error / face.height:.1e} of head height)")
    return 0


def _export_mesh(out: Path, fmt: str, face, unit, time: float | None, fps: float,  # type: ignore[no-untyped-def]
                 unit_arg: str) -> int:
    """OBJ / PLY of one frame (``--time``) or of every frame, with the OBJ's ``.mtl``: one transaction."""
    from app.export.mesh import write_mtl, write_obj, write_ply
    from facecore.deform import deform
    from facecore.motion import uniform_times
    from facecore.yamlio import OutputSet

    with about(unit_arg):
        times = np.array([float(time)]) if time is not None else uniform_times(unit.start, unit.end, fps)
    stem = out.stem
    names = [out.name] if time is not None else [f"{stem}_{k:04d}{fmt}" for k in range(len(times))]
    mtl = f"{stem}.mtl" if fmt == ".obj" and face.surface is not None and face.surface.materials else None
    with OutputSet(out.parent if str(out.parent) else ".", names + ([mtl] if mtl else [])) as files:
        if mtl:
            write_mtl(files.path(mtl), face, folder=files.folder)
        for name, t in zip(names, times, strict=True):
            pos = deform(face, unit.sample(float(t)))
            if fmt == ".obj":
                write_obj(files.path(name), face, pos, mtl=mtl)
            else:
                write_ply(files.path(name), face, pos)
    what = (f"t = {times[0]:g} s" if time is not None
            else f"{len(times)} frames at {fps:g} fps, {names[0]} .. {names[-1]}")
    first = out if time is not None else out.parent / names[0]
    print(f"wrote {first} ({what}, {face.n_vertices} vertices in the source's order{', ' + mtl if mtl else ''})")
    return 0
