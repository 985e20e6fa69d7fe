"""``mien bench``: print the benchmark table; ``--json FILE`` writes the rows; ``--quick`` for smoke runs."""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
import time

from facecore.yamlio import atomic_write_text


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bench", help="run the benchmarks and print a table of numbers")
    p.add_argument("--quick", action="store_true", help="fewer repeats and sizes (under a minute)")
    p.add_argument("--json", metavar="FILE", help="also write {'results': [{name, value, unit}, ...]}")
    p.add_argument("--only", metavar="TEXT", help="run only the row groups whose module name contains TEXT")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import app.benchmarks as pkg
    from app.benchmarks import BenchContext, Row

    ctx = BenchContext(quick=args.quick)
    rows: list[Row] = []
    t0 = time.perf_counter()
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if args.only and args.only not in info.name:
            continue
        mod = importlib.import_module(f"app.benchmarks.{info.name}")
        try:
            got = mod.rows(ctx)
        except Exception as e:  # a failing group is reported, the others still run
            print(f"mien bench: {info.name}: {e.__class__.__name__}: {e}", file=sys.stderr)
            continue
        for row in got:
            rows.append(row)
            print(f"{row.name:<62} {row.value:>12.3f} {row.unit:<6} {row.note}", flush=True)
    print(f"({len(rows)} rows in {time.perf_counter() - t0:.1f} s)")
    if args.json:
        doc = {"results": [{"name": r.name, "value": r.value, "unit": r.unit, "note": r.note} for r in rows]}
        atomic_write_text(args.json, json.dumps(doc, indent=2) + "\n")
    return 0
