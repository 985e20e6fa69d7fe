"""``mien export``: a motion unit to glTF (morph targets + animation), an MPEG-4 FAP file or CSV.

    mien export UNIT.yaml -o OUT.glb|.gltf|.fap|.csv [--face FACE.yaml] [--fps N] [--tol T] [--no-normals]

* ``.glb`` / ``.gltf``: a skinned character: the jaw, lids, eyes, tongue and head as joints of a skin,
  one morph target per muscle and sphincter, and the unit sampled at ``--fps`` (default 30; the unit's own
  keys are always among the samples) as joint rotations plus morph weights; the skinning error against
  Mien's own deformation is measured at every frame and printed. Without UNIT, the face alone (rest pose).
  ``--baked``: the exact bake instead (rotations baked into morph targets; the file grows with the clip);
  ``--tol`` is its tolerance as a fraction of the head height (default 1e-5, 0 keeps a rotation target for
  every sample). ``--no-normals`` halves the file. See docs/interop.md.
* ``.fap``: MPEG-4 FAPs at ``--fps`` (default 25) in the face's FAP units.
* ``.csv``: one row per frame at ``--fps`` (default 30), one column per control.
* ``.obj`` / ``.ply``: the deformed mesh, with exactly the source mesh's vertex count and order, in its
  units and axes (a face rigged from a file), the UVs and (OBJ) the materials in a ``.mtl`` beside it.
  ``--time T`` writes the one frame at T seconds to OUT; without it every frame at ``--fps`` (default 30)
  is written as ``OUT_0000.obj``, ``OUT_0001.obj``, ... (one file per frame, the way OBJ sequences are
  read back: Blender's mesh sequence cache, Houdini's ``$F`` file SOP), all in one transaction.

UNIT may be a preset name (``happy``).

    mien export --arkit [--face FACE.yaml] -o CHARACTER.glb|.gltf [--no-normals]
    mien export UNIT.yaml -o TAKE.csv --format livelink [--fps N]

* ``--arkit``: no unit; the face (default: the built-in head) with Apple's 52 ARKit blendshapes as morph
  targets named as ARKit names them, made through the table of facecore/arkit.py (docs/arkit.md).
* ``--format livelink``: the unit as a Live Link Face take (timecode, the 52 ARKit weights that best
  reproduce its controls, head and eye angles) at ``--fps`` (default 60, a whole number).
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
    p.add_argument("unit", metavar="UNIT.yaml", nargs="?",
                   help="a mien/unit@1 file or a preset name (none with --arkit)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.glb|.gltf|.fap|.csv|.obj|.ply")
    p.add_argument("--time", type=number(-1e9, 1e9, what="seconds"), default=None,
                   help="OBJ/PLY: the one frame at this time (default: every frame at --fps, OUT_0000.obj ...)")
    p.add_argument("--face", metavar="FACE.yaml", help="a face file from mien rig (default: the built-in head)")
    p.add_argument("--fps", type=fps(1000.0), help="samples per second (default 30; 25 for .fap)")
    p.add_argument("--tol", type=number(0.0, 1.0, what="a fraction of the head height"), default=None,
                   help="glTF: rotation baking tolerance, fraction of head height (default 1e-5)")
    p.add_argument("--no-normals", action="store_true",
                   help="glTF: leave out the normals and their morph deltas (about half the file)")
    p.add_argument("--baked", action="store_true",
                   help="glTF: bake the rotations into morph targets (exact at every key, no skeleton; the "
                        "file grows with the clip) instead of the skinned character")
    p.add_argument("--arkit", action="store_true",
                   help="write the face's 52 ARKit blendshapes as named morph targets (.glb/.gltf; no UNIT)")
    p.add_argument("--format", choices=["controls", "livelink"], default=None,
                   help=".csv: Mien's control columns (default) or a Live Link Face take (52 ARKit values, "
                        "head and eye angles; --fps default 60)")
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
    if args.arkit:
        return _export_arkit(args, out, fmt)
    if args.unit is None and fmt not in (".glb", ".gltf"):
        raise MienError("mien export: a UNIT is needed (a unit file or a preset name), or --arkit for the ARKit "
                        "blendshape pack")
    if args.format == "livelink" and fmt != ".csv":
        raise MienError(f"{out}: --format livelink writes a Live Link Face CSV: name the output .csv")
    if args.format is not None and fmt != ".csv":
        raise MienError("--format applies to .csv export only")
    if fmt not in FORMATS:
        raise MienError(f"{out}: unknown export type {fmt or '(none)'!r}; use {', '.join(FORMATS)}")
    fps = DEFAULT_FPS[fmt] if args.fps is None else float(args.fps)
    if not (math.isfinite(fps) and 0 < fps <= 1000):
        raise MienError(f"--fps {args.fps!r}: expected frames per second in (0, 1000]")
    if args.tol is not None and not (math.isfinite(args.tol) and args.tol >= 0):
        raise MienError(f"--tol {args.tol!r}: expected a fraction of the head height >= 0")
    if (args.tol is not None or args.no_normals or args.baked) and fmt not in (".glb", ".gltf"):
        raise MienError("--tol, --no-normals and --baked apply to glTF export only")
    if args.tol is not None and not args.baked:
        raise MienError("--tol is the tolerance of the baked export: give --baked with it")
    if args.time is not None and fmt not in (".obj", ".ply"):
        raise MienError("--time applies to .obj and .ply export only (one frame)")
    from facecore.yamlio import check_output_path

    check_output_path(out)
    if args.unit is None:  # .glb / .gltf: the character alone
        return _export_face(args, out)
    unit = read_unit_arg(args.unit)
    name = getattr(unit, "name", "unit")
    if args.format == "livelink":
        return _export_livelink(args, out, unit)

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

    with about(args.unit):
        t = sample_times(unit.start, unit.end, fps, unit.times)
    values = unit.sample(t).reshape(len(t), -1)
    t = t - min(float(t[0]), 0.0)  # glTF animation times start at 0 or later
    if not args.baked:
        return _write_skinned(out, face, t, values, name, normals=not args.no_normals)
    from app.export.gltf import DEFAULT_TOL, write_gltf

    tol = DEFAULT_TOL if args.tol is None else float(args.tol)
    baked = write_gltf(out, face, t, values, name=name, tol=tol, normals=not args.no_normals)
    n_rigid = len(baked.names) - 26
    mb = out.stat().st_size / 1e6
    print(f"wrote {out} ({mb:.1f} MB: {len(t)} keys, 26 muscle + {n_rigid} rotation targets, {face.n_vertices} "
          f"vertices, baking error {baked.max_error / face.height:.1e} of head height)")
    return 0


def _export_face(args: argparse.Namespace, out: Path) -> int:
    """No UNIT, .glb / .gltf: the skinned character at rest (what a clip's file adds to is this)."""
    from app.render.output import resolve_face

    if args.baked or args.fps is not None:
        raise MienError("--baked and --fps need a UNIT to export (without one the character is written at rest)")
    face = resolve_face(args.face)
    return _write_skinned(out, face, np.zeros(1), np.zeros((1, 39)), face.name, normals=not args.no_normals)


def _write_skinned(out: Path, face, t: np.ndarray, values: np.ndarray, name: str,  # type: ignore[no-untyped-def]
                   normals: bool) -> int:
    from app.commands.compose import print_warnings
    from app.export.skinned import MAX_ERROR, write_skinned

    res = write_skinned(out, face, t, values, name=name, normals=normals)
    mb = out.stat().st_size / 1e6
    limit = MAX_ERROR * face.height
    frames = f"{len(t)} frame" + ("s" if len(t) != 1 else "")
    print(f"wrote {out} ({mb:.1f} MB: {frames}, 26 muscle targets, {res.skeleton.n_joints} joints "
          f"({res.n_channels} animated channels), {face.n_vertices} vertices, skinning error "
          f"{res.max_error * 1e3:.2f} mm at {t[res.error_frame]:.2f} s; limit {limit * 1e3:.2f} mm)")
    if res.max_error > limit:
        print_warnings([f"{out}: the skin misses Mien's deformation by {res.max_error * 1e3:.2f} mm at "
                        f"{t[res.error_frame]:.2f} s (over the {limit * 1e3:.2f} mm limit): use --baked for an "
                        f"exact file"])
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


def _export_arkit(args: argparse.Namespace, out: Path, fmt: str) -> int:
    """``--arkit``: the face's 52 ARKit blendshapes as morph targets (app/export/arkit.py)."""
    from app.render.output import resolve_face
    from facecore.yamlio import check_output_path

    if args.unit is not None:
        raise MienError(f"--arkit writes a character's 52 blendshapes, not a unit: leave out {args.unit!r} "
                        "(the face is --face, default the built-in head)")
    if fmt not in (".glb", ".gltf"):
        raise MienError(f"{out}: --arkit writes glTF: name the output .glb or .gltf")
    given = [o for o, v in (("--time", args.time), ("--fps", args.fps), ("--tol", args.tol),
                            ("--format", args.format), ("--baked", getattr(args, "baked", None) or None))
             if v is not None]
    if given:
        raise MienError(f"{', '.join(given)} do(es) not apply to --arkit (52 still shapes, no unit to sample)")
    check_output_path(out)
    face = resolve_face(args.face)
    from app.export.arkit import write_arkit

    baked = write_arkit(out, face, normals=not args.no_normals)
    moved = sum(1 for f in baked.positions if f.rows.size)
    mb = out.stat().st_size / 1e6
    print(f"wrote {out} ({mb:.1f} MB: the 52 ARKit blendshapes of face {face.name!r} as morph targets "
          f"({moved} move the mesh), {face.n_vertices} vertices, a {baked.times[-1]:g} s preview of each in turn)")
    return 0


def _export_livelink(args: argparse.Namespace, out: Path, unit) -> int:  # type: ignore[no-untyped-def]
    """``--format livelink``: the unit as a Live Link Face take (app/export/livelink.py)."""
    from app.commands.compose import print_warnings
    from app.export.livelink import DEFAULT_LIVELINK_FPS, write_livelink
    from facecore.controls import NAMES, SPAN
    from facecore.motion import uniform_times

    rate = DEFAULT_LIVELINK_FPS if args.fps is None else float(args.fps)
    if rate != int(rate):
        raise MienError(f"--fps {args.fps!r}: a Live Link timecode counts whole frames per second; give a whole "
                        "number (30, 60)")
    with about(args.unit):
        t = uniform_times(unit.start, unit.end, rate)
    res = write_livelink(out, t, unit.sample(t).reshape(len(t), -1), int(rate))
    # What the 52 shapes could not carry, as a fraction of each control's range, worst control first.
    worst = np.abs(res).max(axis=0) / SPAN
    lost = [f"{NAMES[i]} ({worst[i]:.2f})" for i in np.argsort(-worst)[:4] if worst[i] > 0.02]
    if lost:
        print_warnings([f"{out}: the ARKit shapes carry {', '.join(lost)} only in part (largest miss, fraction "
                        "of the control's range)"])
    print(f"wrote {out} ({len(t)} frames at {rate:g} fps, Live Link Face: 52 ARKit values, head and eye angles)")
    return 0
