"""``mien compose add|mul|seq``: MUL and ADD (the paper's section 3.2) and sequencing of unit files.

    mien compose add A.yaml B.yaml -o OUT.yaml [--resample] [--fps 30]
    mien compose mul 0.5 A.yaml -o OUT.yaml
    mien compose seq A.yaml B.yaml [C.yaml ...] -o OUT.yaml [--transition 0.3]

A unit argument is a file, or the name of a preset (``happy``, ``vowel_o``: presets/<name>.yaml). The
helpers here (``unit_arg``, ``read_unit_arg``) are shared by ``mien info`` and ``mien segment``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from facecore.errors import MienError


def unit_arg(arg: str) -> Path:
    """A unit file path: ``arg`` itself when it exists, else the preset of that name."""
    from facecore.yamlio import check_file_name

    check_file_name(arg)
    p = Path(arg)
    if p.exists() or p.suffix in (".yaml", ".yml") or "/" in arg:
        return p
    try:
        from app.resources import presets_dir

        cand = presets_dir() / f"{arg}.yaml"
    except FileNotFoundError:
        return p
    return cand if cand.is_file() else p


def check_name(name: str | None, option: str = "--name") -> None:
    """A ``--name`` that is given must not be blank: a unit file needs a name to be read back."""
    if name is not None and not name.strip():
        raise MienError(f"{option} {name!r}: expected a name that is not blank")


def print_warnings(lines: list[str]) -> None:
    for line in lines:
        print(f"mien: warning: {line}", file=sys.stderr)


def read_unit_arg(arg: str):  # type: ignore[no-untyped-def]
    """Load a unit argument, printing its warnings (one line each)."""
    from facecore.units import read_unit

    unit, warns = read_unit(unit_arg(arg))
    print_warnings(warns)
    return unit


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from app.commands._options import fps, seconds

    p = sub.add_parser("compose", help="combine motion units: add, mul, seq (writes a mien/unit@1 file)")
    ops = p.add_subparsers(dest="op", metavar="OP", parser_class=type(p))
    a = ops.add_parser("add", help="ADD: A + B key by key, clamped (same time sequence unless --resample)")
    a.add_argument("a", metavar="A")
    a.add_argument("b", metavar="B")
    a.add_argument("-o", "--output", required=True, metavar="OUT.yaml")
    a.add_argument("--resample", action="store_true", help="sample both on a common time sequence first")
    a.add_argument("--fps", type=fps(1000.0), default=30.0, help="grid rate for --resample (default 30)")
    a.add_argument("--name", help="name of the result (default A+B)")
    a.set_defaults(func=run)
    m = ops.add_parser("mul", help="MUL: every control of every key times LAMBDA > 0, clamped")
    m.add_argument("lam", metavar="LAMBDA", type=float)
    m.add_argument("a", metavar="A")
    m.add_argument("-o", "--output", required=True, metavar="OUT.yaml")
    m.add_argument("--name", help="name of the result")
    m.set_defaults(func=run)
    s = ops.add_parser("seq", help="A then B (then C ...), with a muscle-profile transition between states")
    s.add_argument("units", metavar="UNIT", nargs="+")
    s.add_argument("-o", "--output", required=True, metavar="OUT.yaml")
    s.add_argument("--transition", type=seconds(zero=True), default=0.3, help="seconds between differing states (0.3)")
    s.add_argument("--name", help="name of the result")
    s.set_defaults(func=run)
    p.set_defaults(func=_no_op)


def _no_op(args: argparse.Namespace) -> int:
    raise MienError("compose: give an operation, add, mul or seq (see 'mien compose --help')")


def run(args: argparse.Namespace) -> int:
    from app.commands._options import about
    from facecore.compose import add, concat, mul
    from facecore.units import save_unit
    from facecore.yamlio import check_output_path

    check_output_path(args.output)
    check_name(args.name)
    if args.op == "add" and not (math.isfinite(args.fps) and 0 < args.fps <= 1000):
        raise MienError(f"--fps {args.fps!r}: expected samples per second in (0, 1000]")
    if args.op == "add":
        a, b = read_unit_arg(args.a), read_unit_arg(args.b)
        with about(f"{args.a} + {args.b}"):
            out = add(a, b, resample=args.resample, fps=args.fps, name=args.name)
    elif args.op == "mul":
        a = read_unit_arg(args.a)
        with about(args.a):
            out = mul(args.lam, a, name=args.name)
    else:
        if len(args.units) < 2:
            raise MienError("compose seq: give at least two units")
        units = [read_unit_arg(u) for u in args.units]
        with about(" then ".join(args.units)):
            out = concat(units, transition=args.transition, name=args.name)
    save_unit(out, args.output)
    print(f"{args.output}: {out.name}, {out.n_keys} keys, {out.duration:g} s")
    return 0
