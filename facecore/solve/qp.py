"""A box-bounded convex quadratic program: the step of the least-squares solver (and of FAP import)."""

from __future__ import annotations

import numpy as np

from .. import compiled
from .common import F64

__all__ = ["box_qp"]


def box_qp(h: F64, g: F64, lo: F64, hi: F64, x0: F64, max_iter: int | None = None, *,
           jit: bool | None = None) -> tuple[F64, int]:
    """Minimise ``1/2 x'Hx - g'x`` subject to ``lo <= x <= hi``; H (n, n) symmetric positive definite.

    A primal active-set method started from ``x0`` (clipped): solve the free variables exactly, step back
    to the first bound crossed, and release a bound whose multiplier has the wrong sign. A variable with
    ``lo == hi`` is held. Finite (no cycling in practice for SPD H) and fast for the n = 39 of a face
    state: each step is one small dense solve. Returns (x, steps).

    Runs compiled (:mod:`facecore.solve._qp_kernel`, the same steps) where numba is available and ``jit``
    is not False; this numpy version is its reference and fallback.
    """
    n = len(g)
    limit = 4 * n + 10 if max_iter is None else max_iter
    if np.shape(h) != (n, n) or np.shape(lo) != (n,) or np.shape(hi) != (n,) or np.shape(x0) != (n,):
        raise ValueError(f"box_qp takes H ({n}, {n}) and lo, hi, x0 ({n},), got {np.shape(h)}, "
                         f"{np.shape(lo)}, {np.shape(hi)}, {np.shape(x0)}")
    if jit is not False and compiled.available():
        from ._qp_kernel import box_qp as _compiled

        def arr(a: F64) -> F64:
            return np.ascontiguousarray(a, dtype=np.float64)

        xk, steps_k = _compiled(arr(h), arr(g), arr(lo), arr(hi), arr(x0), int(limit))
        if steps_k < 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return xk, int(steps_k)
    x = np.clip(x0, lo, hi).astype(np.float64)
    held = lo >= hi
    grad = h @ x - g
    at_lo = (x <= lo) & ((grad > 0) | held)
    at_hi = (x >= hi) & (grad < 0) & ~held
    bound = at_lo | at_hi | held
    steps = 0
    for steps in range(1, limit + 1):  # noqa: B007 - the count is returned
        free = ~bound
        if free.any():
            hfr = h[free]
            hf = hfr[:, free]
            rhs = g[free] - hfr[:, bound] @ x[bound]
            xf = np.linalg.solve(hf, rhs)
            d = xf - x[free]
            lo_f, hi_f, x_f = lo[free], hi[free], x[free]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(d > 0, (hi_f - x_f) / d, np.where(d < 0, (lo_f - x_f) / d, np.inf))
            k = int(np.argmin(ratio))
            alpha = float(ratio[k])
            if alpha < 1.0:
                # Step to the first bound crossed and hold that variable there.
                x[free] = x_f + max(alpha, 0.0) * d
                j = int(np.flatnonzero(free)[k])
                x[j] = hi[j] if d[k] > 0 else lo[j]
                bound[j] = True
                continue
            x[free] = xf
        # KKT: at a lower bound the gradient must point inward (>= 0), at an upper bound (<= 0).
        grad = h @ x - g
        wrong = bound & ~held & (((x <= lo) & (grad < 0)) | ((x >= hi) & (grad > 0)))
        if not wrong.any():
            break
        j = int(np.argmax(np.where(wrong, np.abs(grad), -1.0)))
        bound[j] = False
    return np.clip(x, lo, hi), steps
