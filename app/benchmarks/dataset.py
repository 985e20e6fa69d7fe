"""``mien dataset`` throughput on this machine: images per second at 256x256 and 512x512, one process
against the local pool (one worker per CPU), end to end (worker start-up, head load, render, PNG, labels,
atomic shard writes). ``--quick``: 16 images at 256x256 only."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from . import BenchContext, Row


def _spec(size: int, count: int) -> dict[str, object]:
    return {"schema": "mien/dataset@1", "seed": 1, "count": count, "shard_size": 8,
            "image": {"size": [size, size], "supersample": 2},
            "states": [{"kind": "facs", "mix": [1, 2], "intensity": [0.3, 1.0], "extra_aus": [0, 1]}],
            "mirror": 0.5, "head_pose": {"yaw": [-20, 20], "pitch": [-10, 10]},
            "camera": {"yaw": [-20, 20], "fov": [22, 28]}, "lighting": {"yaw": [-30, 30]}}


def rows(ctx: BenchContext) -> list[Row]:
    try:
        import pyarrow  # type: ignore[import-untyped]  # noqa: F401
    except ImportError:
        return [Row("dataset: pyarrow is not installed", 0.0, "-", "pip install 'mien[dataset]'")]
    from app.dataset.local import render_in_process, render_local
    from app.dataset.store import prepare
    from facecore.dataset import parse_spec

    workers = os.cpu_count() or 1
    out: list[Row] = []
    sizes = (256,) if ctx.quick else (256, 512)
    count = 16 if ctx.quick else 32
    for size in sizes:
        doc = _spec(size, count)
        spec = parse_spec(doc)
        shards = list(range(spec.n_shards))
        rates = {}
        for mode in ("one process", f"{workers} workers"):
            with tempfile.TemporaryDirectory() as d:
                folder = Path(d) / "out"
                prepare(folder, spec, resume=False)
                t0 = time.perf_counter()
                if mode == "one process":
                    render_in_process(doc, "<bench>", {}, folder, shards, lambda k, n: None)
                else:
                    render_local(doc, "<bench>", {}, folder, shards, workers, lambda k, n: None)
                rates[mode] = count / (time.perf_counter() - t0)
            out.append(Row(f"dataset: {size}x{size}, {count} images, {mode}", rates[mode], "img/s",
                           "end to end, start-up included"))
        one, pool = rates["one process"], rates[f"{workers} workers"]
        out.append(Row(f"dataset: {size}x{size}, local pool vs one process", pool / one, "x",
                       f"{workers} CPUs on this machine"))
    return out
