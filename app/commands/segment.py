"""``mien segment MOTION.yaml -o DIR``: split a motion into units where it comes to rest (section 3.1).

Writes ``DIR/<name>_01.yaml``, ``DIR/<name>_02.yaml``, ... and prints one line per unit.
"""

from __future__ import annotations

import argparse

from app.commands._options import fps, number, seconds


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("segment", help="split a motion into units where it comes to rest")
    p.add_argument("motion", metavar="MOTION.yaml")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the unit files")
    p.add_argument("--threshold", type=number(0.0, 1.0, low_open=True), default=0.05,
                   help="rest when the range-scaled step between samples is below this (paper: 0.05)")
    p.add_argument("--min-rest", type=seconds(zero=True), default=0.2,
                   help="ignore rests shorter than this, seconds (0.2)")
    p.add_argument("--fps", type=fps(1000.0), default=None,
                   help="sample rate (default: the motion's own step if it is sampled, else 30)")
    p.add_argument("--name", help="base name of the units (default: the motion's name)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import re

    from app.commands._options import about
    from app.commands.compose import check_name, read_unit_arg
    from facecore.segment import segment
    from facecore.units import save_unit
    from facecore.yamlio import OutputSet, check_output_folder

    out = check_output_folder(args.output)
    check_name(args.name)
    unit = read_unit_arg(args.motion)
    with about(args.motion):
        parts = segment(unit, threshold=args.threshold, min_rest=args.min_rest, fps=args.fps, name=args.name)
    names = [re.sub(r"[^A-Za-z0-9_.-]+", "_", u.name)[:200] + ".yaml" for u in parts]
    # Every target is checked before the first is written, and all are moved into place together: a
    # failure (a name taken by a folder, a full disk) leaves the folder as it was.
    with OutputSet(out, names) as files:
        for u, name in zip(parts, names, strict=True):
            save_unit(u, files.path(name))
    for u, name in zip(parts, names, strict=True):
        seg = (u.provenance or {}).get("segment", {})
        print(f"{out / name}: {seg.get('start', 0.0):.3f}..{seg.get('end', u.duration):.3f} s, {u.n_keys} keys")
    print(f"{len(parts)} unit(s) from {args.motion}")
    return 0
