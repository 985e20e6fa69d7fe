"""``mien bench``: print the benchmark table; ``--json FILE`` writes the rows; ``--quick`` for smoke runs."""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
import time

from facecore.errors import MienError
from facecore.yamlio import atomic_write_text, check_output_path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bench", help="run the benchmarks and print a table of numbers")
    p.add_argument("--quick", action="store_true", help="fewer repeats and sizes (under a minute)")
    p.add_argument("--json", metavar="FILE", help="also write {'results': [{name, value, unit}, ...]}")
    p.add_argument("--only", metavar="TEXT", help="run only the row groups whose module name contains TEXT")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import app.benchmarks as pkg
    from app.benchmarks import BenchContext, Row

    groups = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__))
    chosen = [g for g in groups if not args.only or args.only in g]
    if not chosen:
        raise MienError(f"--only {args.only!r} matches no benchmark group ({', '.join(groups)})")
    if args.json:
        check_output_path(args.json)  # before minutes of benchmarks, not after
    ctx = BenchContext(quick=args.quick)
    rows: list[Row] = []
    t0 = time.perf_counter()
    for name in chosen:
        mod = importlib.import_module(f"app.benchmarks.{name}")
        try:
            got = mod.rows(ctx)
        except Exception as e:  # a failing group is reported, the others still run
            print(f"mien bench: {name}: {e.__class__.__name__}: {e}", file=sys.stderr)
            continue
        for row in got:
            rows.append(row)
            print(f"{row.name:<62} {row.value:>12.3f} {row.unit:<6} {row.note}", flush=True)
    print(f"({len(rows)} rows in {time.perf_counter() - t0:.1f} s)")
    if args.json:
        doc = {"results": [{"name": r.name, "value": r.value, "unit": r.unit, "note": r.note} for r in rows]}
        atomic_write_text(args.json, json.dumps(doc, indent=2) + "\n")
    return 0
