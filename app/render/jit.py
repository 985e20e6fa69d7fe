"""The renderer's numba loops, imported on first use: one place that says when they are there."""

from __future__ import annotations

import importlib
import os
from functools import cache
from types import ModuleType


@cache
def kernels(name: str) -> ModuleType | None:
    """The compiled module ``app.render.<name>`` (``_normals_kernel``, ``_partial_kernel``), or None where
    numba cannot be imported or ``MIEN_NO_JIT`` is set, as for :mod:`facecore.compiled`: the numpy code
    beside each, its tested reference, runs instead."""
    if os.environ.get("MIEN_NO_JIT", "") not in ("", "0"):
        return None
    try:
        return importlib.import_module(f"{__package__}.{name}")
    except ImportError:
        return None


__all__ = ["kernels"]
