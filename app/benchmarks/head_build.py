"""Building what the studio needs before the first frame: the built-in head from its cache, and the
level-of-detail proxy drawn while a gesture is live. These were wall-clock assertions in the tests (a
loaded machine failed them at random); the numbers live here, beside their targets."""

from __future__ import annotations

import time

from . import BenchContext, Row

CACHE_LOAD_S = 1.0
PROXY_S = 6.0


def rows(ctx: BenchContext) -> list[Row]:
    from facecore import lod
    from facecore.head import cache, default_face

    face = default_face()  # builds the cache on a cold machine; the row below times warm loads
    loads = []
    for _ in range(ctx.repeat(5, 2)):
        cache.clear_memory()  # as a fresh process finds it: on disk, not in memory
        t0 = time.perf_counter()
        face = default_face()
        loads.append(time.perf_counter() - t0)
    t_load = sorted(loads)[len(loads) // 2]
    t0 = time.perf_counter()
    proxy = lod.build_proxy(face, 20000)
    t_proxy = time.perf_counter() - t0
    return [
        Row("built-in head: load from the cache", t_load, "s",
            f"target < {CACHE_LOAD_S:g} s: {'ok' if t_load < CACHE_LOAD_S else 'MISSED'}"),
        Row(f"built-in head: level-of-detail proxy ({proxy.n_vertices} vertices)", t_proxy, "s",
            f"target < {PROXY_S:g} s: {'ok' if t_proxy < PROXY_S else 'MISSED'}"),
    ]
