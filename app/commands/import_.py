"""``mien import``: an MPEG-4 FAP file, a motion CSV or a Live Link Face take back into a motion unit.

    mien import FILE.fap|FILE.csv -o UNIT.yaml [--face FACE.yaml] [--name NAME] [--fps N] [--angles UNIT]

A ``.fap`` file is decoded on the face (default: the built-in head): the direct FAPs (jaw, lids, eyes,
tongue, head) by inverting their part's equation, the lip, brow, cheek and nose FAPs by solving the
muscle contractions through the feature points (docs/interop.md). A ``.csv`` file is either Mien's own
(one row per frame, one column per control, as ``mien export`` writes it) or a Live Link Face take (its
header starts ``Timecode,BlendShapeCount``): the 52 ARKit values go through the ARKit table
(facecore/arkit.py, docs/arkit.md), the head and eye angles to the head and eye controls; ``--fps`` is the
take's frame rate when its timecodes cannot tell, ``--angles`` the unit of its angles (radians unless one
is beyond pi). The unit has one linear key per frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from app.commands._options import fps
from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("import", help="import an MPEG-4 FAP file (.fap) or a motion CSV as a unit")
    p.add_argument("file", metavar="FILE.fap|FILE.csv")
    p.add_argument("-o", "--output", required=True, metavar="UNIT.yaml", help="the unit file to write")
    p.add_argument("--face", metavar="FACE.yaml", help=".fap: decode on this face (default: the built-in head)")
    p.add_argument("--name", help="the unit's name (default: the FAP file's name, or the CSV file's stem)")
    p.add_argument("--fps", type=fps(1000.0),
                   help="Live Link Face CSV: the take's frame rate (default: read from its timecodes; 60 when "
                        "a take shorter than a second cannot tell)")
    p.add_argument("--angles", choices=["auto", "radians", "degrees"], default=None,
                   help="Live Link Face CSV: the unit of its head and eye angles (default auto: degrees when one "
                        "is beyond pi, else radians)")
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
    if (args.fps is not None or args.angles is not None) and fmt != ".csv":
        raise MienError("--fps and --angles apply to Live Link Face CSV import only")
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
        from app.export.csv import parse_csv
        from app.export.livelink import looks_like_livelink
        from facecore.yamlio import read_file_bytes

        data = read_file_bytes(src)
        if looks_like_livelink(data):
            return _import_livelink(src, data, args)
        if args.fps is not None or args.angles is not None:
            raise MienError(f"{src}: --fps and --angles apply to Live Link Face CSV import only (this is a control "
                            "CSV: its rows carry their own times and values)")
        times, values = parse_csv(data, src)
        out = (values < LO) | (values > HI)
        if out.any():
            print_warnings([f"{src}: {int(out.sum())} value(s) outside their control's range clamped"])
        unit = Unit(times, np.clip(values, LO, HI), "linear", name=args.name or src.stem,
                    description=f"imported from {src.name}")
        save_unit(unit, args.output)
        print(f"wrote {args.output} ({len(times)} keys)")
        return 0
    raise MienError(f"{src}: unknown import type {fmt or '(none)'!r}; use .fap or .csv")


def _import_livelink(src: Path, data: bytes, args: argparse.Namespace) -> int:
    """A Live Link Face take: the 52 ARKit values through the table, the angles to the head and eyes."""
    from app.commands.compose import print_warnings
    from app.export.livelink import parse_livelink
    from facecore.units import Unit, save_unit

    take = parse_livelink(data, src, args.fps, args.angles or "auto")
    unit = Unit(take.times, take.controls(), "linear", name=args.name or src.stem,
                description=f"imported from {src.name} (Live Link Face, {take.fps:g} fps)")
    warns = []
    if take.clamped:
        warns.append(f"{src}: {take.clamped} blendshape value(s) outside [0, 1] clamped")
    if take.fps_guessed:
        warns.append(f"{src}: the take stays within one second, so its timecodes do not tell its frame rate; "
                     f"read at {take.fps:g} fps (give --fps if it was recorded at another)")
    missing = 52 - take.n_shapes
    if missing:
        warns.append(f"{src}: {missing} of the 52 ARKit shapes have no column and are read as 0")
    print_warnings(warns)
    save_unit(unit, args.output)
    how = "from its timecodes" if take.fps_inferred and not take.fps_guessed else "as given" if not \
        take.fps_inferred else "guessed"
    eyes = "eye angles from their columns" if take.has_eye_angles else "eyes from the eyeLook shapes"
    unit_how = " (all within pi; --angles degrees if the take has degrees)" if take.angle_unit_inferred and \
        take.angle_unit == "radians" else " (one is beyond pi)" if take.angle_unit_inferred else ""
    print(f"wrote {args.output} ({len(take.times)} keys, Live Link Face take at {take.fps:g} fps ({how}), "
          f"angles read as {take.angle_unit}{unit_how}, {eyes})")
    return 0
