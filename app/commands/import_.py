"""``mien import``: an MPEG-4 FAP file or a motion CSV back into a motion unit.

    mien import FILE.fap|FILE.csv -o UNIT.yaml [--face FACE.yaml] [--name NAME]

A ``.fap`` file is decoded on the face (default: the built-in head): the direct FAPs (jaw, lids, eyes,
tongue, head) by inverting their part's equation, the lip, brow, cheek and nose FAPs by solving the
muscle contractions through the feature points (docs/interop.md). A ``.csv`` file has one row per frame
and one column per control (as ``mien export`` writes it). The unit has one linear key per frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("import", help="import an MPEG-4 FAP file (.fap) or a motion CSV as a unit")
    p.add_argument("file", metavar="FILE.fap|FILE.csv")
    p.add_argument("-o", "--output", required=True, metavar="UNIT.yaml", help="the unit file to write")
    p.add_argument("--face", metavar="FACE.yaml", help=".fap: decode on this face (default: the built-in head)")
    p.add_argument("--name", help="the unit's name (default: the FAP file's name, or the CSV file's stem)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from app.commands.compose import print_warnings
    from facecore.controls import HI, LO
    from facecore.units import Unit, save_unit
    from facecore.yamlio import check_output_path

    src = Path(args.file)
    fmt = src.suffix.lower()
    if fmt not in (".fap", ".csv"):
        hint = " (a Mien unit already: mien validate or mien info reads it)" if fmt in (".yaml", ".yml") else ""
        raise MienError(f"{src}: unknown import type {fmt or '(none)'!r}; use .fap or .csv{hint}")
    check_output_path(args.output)
    from app.commands.compose import check_name

    check_name(args.name)
    if fmt == ".fap":
        from app.render.output import resolve_face
        from facecore.fap import FAPS, fap_to_unit, read_fap

        stream = read_fap(src)
        face = resolve_face(args.face)
        from app.commands.export import fap_mapping

        unit, report = fap_to_unit(face, stream, name=args.name, mapping=fap_mapping(face, args.face))
        save_unit(unit, args.output)
        if report.ignored:
            names = ", ".join(f"{n} {FAPS[n - 1].name}" for n in report.ignored)
            print_warnings([f"{src}: FAPs with no counterpart on this face were ignored: {names}"])
        worst = float(report.residual.max()) if report.residual.size else 0.0
        print(f"wrote {args.output} ({stream.n_frames} frames at {stream.fps:g} fps on face {face.name!r}; "
              f"largest FAP the muscles could not reproduce: {worst:.1f} units)")
        return 0
    if fmt == ".csv":
        from app.export.csv import read_csv

        times, values = read_csv(src)
        out = (values < LO) | (values > HI)
        if out.any():
            print_warnings([f"{src}: {int(out.sum())} value(s) outside their control's range clamped"])
        unit = Unit(times, np.clip(values, LO, HI), "linear", name=args.name or src.stem,
                    description=f"imported from {src.name}")
        save_unit(unit, args.output)
        print(f"wrote {args.output} ({len(times)} keys)")
        return 0
    raise MienError(f"{src}: unknown import type {fmt or '(none)'!r}; use .fap or .csv")
