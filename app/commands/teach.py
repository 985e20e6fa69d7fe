"""``mien teach TEACH.yaml -o UNIT.yaml``: a motion unit from feature point keys (the paper's section 2.3).

Solves each key of a ``mien/teach@1`` file for the 39 controls, fits each control's curve through the key
values (eq. 5), samples it at ``--fps`` and writes the unit; prints the worst residual of each key.
"""

from __future__ import annotations

import argparse

from app.commands._options import fps


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("teach", help="teach a motion unit from feature point keys (inverse kinematics)")
    p.add_argument("teach", metavar="TEACH.yaml", help="a mien/teach@1 file")
    p.add_argument("-o", "--output", required=True, metavar="UNIT.yaml", help="the unit file to write")
    p.add_argument("--solver", choices=("lsq", "paper"), default="lsq",
                   help="lsq: bounded least squares over all controls (default); paper: the paper's rules")
    p.add_argument("--fps", type=fps(1000.0), default=30.0, help="samples per second of the unit (30)")
    p.add_argument("--face", metavar="FACE.yaml",
                   help="solve on this face instead of the one the teach file names (default: built-in head)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.render.output import resolve_face
    from facecore.teach import load_teach, teach, teach_face
    from facecore.units import save_unit
    from facecore.yamlio import check_output_path

    check_output_path(args.output)
    spec = load_teach(args.teach)
    face = resolve_face(args.face) if args.face else teach_face(spec)
    from app.commands._options import about

    with about(args.teach):
        result = teach(face, spec, args.solver, args.fps)
    for key in result.report:
        print(key.line())
    save_unit(result.unit, args.output)
    u = result.unit
    print(f"{args.output}: unit {u.name!r}, {u.n_keys} samples at {args.fps:g} fps, {u.start:g}..{u.end:g} s, "
          f"{len(result.report)} keys solved ({args.solver}); worst residual {result.worst * 1e3:.3f} mm")
    return 0
