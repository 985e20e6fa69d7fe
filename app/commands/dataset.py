"""``mien dataset``: labelled synthetic face images, on local worker processes or a Ray cluster.

    mien dataset DATASET.yaml -o OUT/ [--workers N] [--ray ADDRESS] [--resume]

DATASET.yaml is a ``mien/dataset@1`` spec (facecore/dataset.py, docs/dataset.md): which faces, how face states are
drawn, head pose, camera and lighting ranges, image size, count, seed. OUT/ gets the PNGs by shard, one
``labels.parquet`` (a row per image: its file, face, 39 controls, AU intensities, FAPs, 2D and 3D feature
points, head pose, camera and light) and ``dataset.yaml`` (the spec, Mien's version, the table's sha256).
The same spec gives the same images and labels whatever the number of workers or machines.

``--workers N``: local worker processes (default: the CPU count), each with its own headless GL context.
``--ray ADDRESS``: send the shards to a Ray cluster instead (``local`` starts one here; ``auto``; or
``ray://HOST:PORT``; needs ``pip install 'mien[dataset]'``). ``--resume``: finish a dataset in OUT/ (shards
already written and verified are kept, nothing is written twice). A worker that dies loses only its shard,
which is redone.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from app.commands._options import count
from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("dataset", help="render a labelled synthetic dataset (PNGs + a Parquet table), locally "
                       "or on Ray")
    p.add_argument("spec", metavar="DATASET.yaml", help="a mien/dataset@1 spec")
    p.add_argument("-o", "--output", required=True, metavar="OUT/", help="the dataset's folder (new or empty)")
    p.add_argument("--workers", type=count(1, 1024), default=None,
                   help="local worker processes (default: the number of CPUs)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="render on Ray: 'local', 'auto' or ray://HOST:PORT (needs the 'dataset' extra)")
    p.add_argument("--resume", action="store_true", help="finish the dataset already in OUT/")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.dataset.shard import bundle
    from app.dataset.store import merge, prepare, verify_shard
    from app.render.output import Progress
    from facecore.dataset import read_spec, shard_items

    if args.ray is not None and args.workers is not None:
        raise MienError("--workers is for local rendering; with --ray the cluster decides")
    try:
        import pyarrow  # type: ignore[import-untyped]  # noqa: F401
    except ImportError:
        raise MienError("mien dataset writes Parquet through pyarrow: pip install 'mien[dataset]'") from None
    spec = read_spec(args.spec)
    files = bundle(spec)
    out = Path(args.output)
    prepare(out, spec, args.resume)
    rows = {k: len(shard_items(spec, k)) for k in range(spec.n_shards)}
    done = [k for k in rows if verify_shard(out, k, rows[k])]
    todo = [k for k in rows if k not in set(done)]
    n_done = sum(rows[k] for k in done)
    bar = Progress(spec.count, "dataset", unit="images", rate=True, start=n_done)
    if done:
        print(f"{out}: {len(done)} of {spec.n_shards} shards already there ({n_done} images), kept", file=sys.stderr)
    state = {"images": n_done}

    def on_done(shard: int, n: int) -> None:
        state["images"] += n
        bar.step(state["images"])

    where = ""
    stats = {"deaths": 0}
    if todo:
        if args.ray is not None:
            from app.dataset.cluster import render_ray

            stats = render_ray(args.ray, spec.doc, spec.path, files, out, todo, on_done)
            where = f"on Ray ({args.ray})"
        else:
            workers = args.workers or os.cpu_count() or 1
            if workers == 1:
                from app.dataset.local import render_in_process

                render_in_process(spec.doc, spec.path, files, out, todo, on_done)
            else:
                from app.dataset.local import render_local

                stats = render_local(spec.doc, spec.path, files, out, todo, workers, on_done)
            where = f"on {min(workers, len(todo))} local worker{'s' if min(workers, len(todo)) > 1 else ''}"
    n_rows, digest = merge(out, spec)
    again = f", {stats['deaths']} shard(s) redone after a worker died" if stats.get("deaths") else ""
    print(f"wrote {out}: {n_rows} images in {spec.n_shards} shards ({len(todo)} rendered {where}{again}), "
          f"labels.parquet sha256 {digest[:16]}...")
    return 0
