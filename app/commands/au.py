"""``mien au``: a motion unit from a FACS action-unit code.

    mien au "1+2+5B+26" -o surprise.yaml [--name NAME] [--ramp S] [--hold S] [--intensity A-E]

Tokens are ``[L|R]<AU>[A-E]`` joined by ``+``: ``12`` is AU12 at the default intensity (C),
``5B`` AU5 at B, ``L12E`` a left-only AU12 at maximum. The AU-to-control mapping is
``facecore.facs`` (docs/interop.md lists it). The unit ramps from rest with the muscle profile over
``--ramp`` seconds and holds the expression for ``--hold`` seconds.
"""

from __future__ import annotations

import argparse
import math

from app.commands._options import seconds
from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("au", help="build a unit from FACS action units, e.g. mien au \"1+2+5B+26\" -o surprise.yaml")
    p.add_argument("code", metavar="AUS", help="FACS code: AU numbers joined by +, each with an optional A-E")
    p.add_argument("-o", "--output", required=True, metavar="UNIT.yaml", help="the unit file to write")
    p.add_argument("--name", help="the unit's name (default: the output file's stem)")
    p.add_argument("--ramp", type=seconds(), default=None, help="seconds from rest to the expression (0.5)")
    p.add_argument("--hold", type=seconds(zero=True), default=None, help="seconds the expression is held (0.5)")
    p.add_argument("--intensity", default=None, metavar="A-E", help="intensity of AUs written without a letter (C)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from facecore.facs import DEFAULT_INTENSITY, INTENSITIES, facs_unit, parse_facs
    from facecore.motion import MAX_TIME
    from facecore.units import POSE_HOLD, POSE_RAMP, save_unit
    from facecore.yamlio import check_output_path

    ramp = POSE_RAMP if args.ramp is None else float(args.ramp)
    hold = POSE_HOLD if args.hold is None else float(args.hold)
    if not (math.isfinite(ramp) and 0 < ramp <= MAX_TIME / 2):
        raise MienError(f"--ramp {args.ramp!r}: expected seconds > 0 (at most {MAX_TIME / 2:g})")
    if not (math.isfinite(hold) and 0 <= hold <= MAX_TIME / 2):
        raise MienError(f"--hold {args.hold!r}: expected seconds >= 0 (at most {MAX_TIME / 2:g})")
    check_output_path(args.output)
    from app.commands.compose import check_name

    check_name(args.name)
    intensity = (args.intensity or DEFAULT_INTENSITY).upper()
    parsed = parse_facs(args.code, default_intensity=intensity)
    name = args.name or Path(args.output).stem
    unit = facs_unit(args.code, name, f"FACS {args.code}", ramp=ramp, hold=hold, default_intensity=intensity)
    save_unit(unit, args.output)
    letter = {v: k for k, v in INTENSITIES.items()}
    aus = ", ".join(f"{side or ''}{au}{letter.get(k, '')}" for au, k, side in parsed)
    print(f"wrote {args.output} ({name}: AU {'+'.join(aus.split(', '))})")
    return 0
