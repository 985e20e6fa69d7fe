"""The box QP of :mod:`facecore.solve.qp` compiled with numba: the same primal active-set method, step for
step. Imported only through :func:`facecore.solve.qp.box_qp` where :func:`facecore.compiled.available`.

Why compiled: a face's QP has 39 variables, and the numpy version spends nearly all its time in the
overhead of a dozen small numpy calls per active-set step (a teach drag runs several QPs a step, the
tracker one or two per video frame). Here one step costs about as much as its 39x39 elimination.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, fastmath=True)
def _solve_cholesky(a, b):
    """x with a x = b for symmetric positive definite ``a`` (k, k), in ``b``; False (``a`` and ``b``
    spoiled) where a pivot is not positive, i.e. ``a`` is not numerically positive definite. Half the
    work of an LU factorisation, and the QP's free block of H is positive definite."""
    k = b.shape[0]
    for j in range(k):
        s = a[j, j]
        for m in range(j):
            s -= a[j, m] * a[j, m]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, k):
            s = a[i, j]
            for m in range(j):
                s -= a[i, m] * a[j, m]
            a[i, j] = s / d
    for i in range(k):  # L y = b
        s = b[i]
        for m in range(i):
            s -= a[i, m] * b[m]
        b[i] = s / a[i, i]
    for i in range(k - 1, -1, -1):  # L' x = y
        s = b[i]
        for m in range(i + 1, k):
            s -= a[m, i] * b[m]
        b[i] = s / a[i, i]
    return True


@njit(cache=True, nogil=True)
def _solve_lu(a, b):
    """x with a x = b, for square ``a`` (k, k) and ``b`` (k,), by Gaussian elimination with partial
    pivoting (what LAPACK's gesv does, unblocked), into ``b``; ``a`` is overwritten. False where ``a`` is
    singular (a zero pivot), as gesv reports."""
    k = b.shape[0]
    for c in range(k):
        p = c
        big = abs(a[c, c])
        for i in range(c + 1, k):
            if abs(a[i, c]) > big:
                big = abs(a[i, c])
                p = i
        if p != c:
            for j in range(k):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            b[c], b[p] = b[p], b[c]
        piv = a[c, c]
        if piv == 0.0:
            return False
        for i in range(c + 1, k):
            f = a[i, c] / piv
            if f != 0.0:
                for j in range(c + 1, k):
                    a[i, j] -= f * a[c, j]
                b[i] -= f * b[c]
    for i in range(k - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, k):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]
    return True


@njit(cache=True, nogil=True)
def _free_system(h, g, x, bound, free, nf, hf, rhs):
    """The free variables' system H_ff x_f = g_f - H_fb x_b into ``hf[:nf, :nf]`` and ``rhs[:nf]``."""
    n = g.shape[0]
    for a in range(nf):
        fa = free[a]
        s = g[fa]
        for j in range(n):
            if bound[j]:
                s -= h[fa, j] * x[j]
        rhs[a] = s
        for b in range(nf):
            hf[a, b] = h[fa, free[b]]


@njit(cache=True, nogil=True)
def box_qp(h, g, lo, hi, x0, limit):
    """See :func:`facecore.solve.qp.box_qp`; ``limit`` the most active-set steps. Returns (x, steps), steps
    -1 where the free block of H is singular."""
    n = g.shape[0]
    x = np.minimum(np.maximum(x0, lo), hi)
    held = lo >= hi
    grad = h @ x - g
    bound = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        at_lo = x[i] <= lo[i] and (grad[i] > 0 or held[i])
        at_hi = x[i] >= hi[i] and grad[i] < 0 and not held[i]
        bound[i] = at_lo or at_hi or held[i]
    free = np.empty(n, dtype=np.int64)
    hf = np.empty((n, n))
    rhs = np.empty(n)
    steps = 0
    for it in range(1, limit + 1):
        steps = it
        nf = 0
        for i in range(n):
            if not bound[i]:
                free[nf] = i
                nf += 1
        if nf > 0:
            _free_system(h, g, x, bound, free, nf, hf, rhs)
            xf = rhs[:nf]
            if not _solve_cholesky(hf[:nf, :nf], xf):  # H numerically indefinite: LU, as numpy's solve
                _free_system(h, g, x, bound, free, nf, hf, rhs)
                xf = rhs[:nf]
                if not _solve_lu(hf[:nf, :nf], xf):
                    return x, -1  # singular: the caller raises as numpy's solve does
            # the first bound crossed on the way from x to xf (ties: the first free variable)
            kmin = 0
            alpha = np.inf
            for a in range(nf):
                fa = free[a]
                d = xf[a] - x[fa]
                if d > 0:
                    ratio = (hi[fa] - x[fa]) / d
                elif d < 0:
                    ratio = (lo[fa] - x[fa]) / d
                else:
                    ratio = np.inf
                if ratio < alpha:
                    alpha = ratio
                    kmin = a
            if alpha < 1.0:
                # Step to the first bound crossed and hold that variable there.
                step = max(alpha, 0.0)
                j = free[kmin]
                dj = xf[kmin] - x[j]
                for a in range(nf):
                    fa = free[a]
                    x[fa] = x[fa] + step * (xf[a] - x[fa])
                x[j] = hi[j] if dj > 0 else lo[j]
                bound[j] = True
                continue
            for a in range(nf):
                x[free[a]] = xf[a]
        # KKT: at a lower bound the gradient must point inward (>= 0), at an upper bound (<= 0).
        grad = h @ x - g
        jbest = -1
        best = -1.0
        for i in range(n):
            wrong = bound[i] and not held[i] and ((x[i] <= lo[i] and grad[i] < 0) or (x[i] >= hi[i] and grad[i] > 0))
            if wrong and abs(grad[i]) > best:
                best = abs(grad[i])
                jbest = i
        if jbest < 0:
            break
        bound[jbest] = False
    return np.minimum(np.maximum(x, lo), hi), steps
