"""Benchmark rows for ``mien bench``. Each module here defines ``rows(ctx: BenchContext) -> list[Row]``;
:mod:`app.commands.bench` discovers them, so each issue adds its rows in its own module.

Targets are reported as ratios against a baseline measured in the same run: these machines are noisy.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Row:
    name: str
    value: float
    unit: str
    note: str = ""


@dataclass
class BenchContext:
    quick: bool

    def repeat(self, full: int, quick: int) -> int:
        return quick if self.quick else full


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 2) -> float:
    """Median wall time of ``fn()`` in milliseconds over ``repeats`` calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)
