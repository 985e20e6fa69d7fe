"""The ARKit pack and Live Link Face (issue 15 items 2-3): the time and size of ``mien export --arkit`` on
the built-in head, with and without normals, and the bounded solve per Live Link frame."""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from . import BenchContext, Row, median_ms


def rows(ctx: BenchContext) -> list[Row]:
    from app.export.arkit import write_arkit
    from app.export.livelink import take_from_controls
    from facecore.head import default_face
    from facecore.units import load_unit

    face = default_face()
    out: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        # --quick: the file without normals only (2 s; with normals 5-10 s on 2 cores).
        for normals, tag in ((False, ", no normals"),) if ctx.quick else ((True, ""), (False, ", no normals")):
            path = os.path.join(tmp, f"arkit{int(normals)}.glb")
            t0 = time.perf_counter()
            write_arkit(path, face, normals=normals)
            dt = time.perf_counter() - t0
            out.append(Row(f"arkit: export --arkit, built-in head{tag}", dt, "s", f"{face.n_vertices} vertices"))
            out.append(Row(f"arkit: pack size, built-in head{tag}", os.path.getsize(path) / 1e6, "MB",
                           "52 morph targets, sparse where smaller"))
    from app.resources import presets_dir

    yawn = load_unit(presets_dir() / "yawn.yaml")
    t = np.arange(0.0, yawn.end, 1 / 60)
    states = yawn.sample(t)
    ms = median_ms(lambda: take_from_controls(t, states), ctx.repeat(5, 1), warmup=1) / len(t)
    out.append(Row("arkit: Live Link export solve per frame (yawn at 60 fps)", ms, "ms",
                   "52 weights in [0, 1], box QP warm-started from the previous frame"))
    return out
