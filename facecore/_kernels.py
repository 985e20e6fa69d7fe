"""The whole-mesh forward model compiled with numba: the muscle sum and the rigid chain, one pass each per
state. Imported only through :mod:`facecore.compiled`, which builds the flat plan these loops read and
falls back to the numpy evaluation when numba is missing.

Why compiled code: the built-in head's neck band turns 37k vertices each by its own three angles. In
numpy every sine and every rotation is several passes over the whole band, and the frame spent 16 ms in
them. Here a band is gathered once into three contiguous coordinate arrays in the stage's own frame (where
a rotation about a frame axis mixes two coordinates), each motion is one vectorisable pass over them, and
the result is scattered back once.

The per-point loops are compiled with fastmath (reassociation and fused multiply-adds: twice as fast here);
the inputs are finite (clamped states, checked meshes) and the results stay within 1e-15 m of the numpy
path's.

Sines: the band's angles are w * a with |a| <= 90 degrees. They are taken from the half angle's Taylor
series (to x^17 and x^18, below float64 rounding for |x| <= pi/4) and the double-angle formulas, which
vectorise where a libm call does not; the one map at weight 1 per stage uses libm.

Shapes: positions vertex-major, (n, 3) flattened to (3n,); one clamped state (39,). Per stage s: its
motions ``m0[s]:m1[s]``, its fully weighted vertices ``full[f0[s]:f1[s]]``, its band ``part[p0[s]:p1[s]]``
with weights ``pw``. Per motion: control, unit, rotation or translation, pivot, axis, and in the stage's
frame (when ``has_frame[s]``) the frame column it turns about with its sign (``col`` -1 for a translation)
and a translation's direction ``local``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

# Unsigned indices: numba checks every signed index for a negative value to wrap around, which keeps LLVM
# from vectorising a loop (a plain copy loop ran 5x slower than with unsigned indices here).
_U = uint64


@njit(cache=True, inline="always")
def _sincos1(a):  # (sin a, 1 - cos a) by libm, the second as 2 sin²(a/2): no cancellation at small angles
    h = math.sin(0.5 * a)
    return math.sin(a), 2.0 * h * h


# Taylor coefficients of sin x = x (1 + S1 x² + S2 x⁴ + ...) and cos x = 1 + C1 x² + ..., to x^17 and x^18.
_S1, _S2, _S3, _S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S5, _S6, _S7, _S8 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0, 1.0 / 355687428096000.0
_C1, _C2, _C3, _C4, _C5 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0
_C6, _C7, _C8, _C9 = 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0, -1.0 / 6402373705728000.0


@njit(cache=True, inline="always")
def _sincos_series(a):
    """(sin a, 1 - cos a) for |a| <= pi/2 from the half angle's Taylor series: vectorisable, within an ulp
    or two of libm."""
    h = 0.5 * a
    x2 = h * h
    s = _S8
    for cf in (_S7, _S6, _S5, _S4, _S3, _S2, _S1, 1.0):
        s = s * x2 + cf
    s *= h
    c = _C9
    for cf in (_C8, _C7, _C6, _C5, _C4, _C3, _C2, _C1, 1.0):
        c = c * x2 + cf
    return 2.0 * s * c, 2.0 * s * s


@njit(cache=True, fastmath=True, nogil=True)
def linear(r, out, rest, cptr, cvert, cdisp, lin_index, lo, hi):
    """out = rest + the muscle and sphincter displacement for the 26 linear contractions r[lin_index]:
    linear column j moves the vertices ``cvert[cptr[j]:cptr[j+1]]`` by ``cdisp`` (3,) per unit. Column by
    column, so the loops run long and predictable (per vertex, the varying count of muscles mispredicts a
    branch at almost every vertex). Only the vertices lo <= i < hi (each column's list is sorted)."""
    for k in range(_U(3 * lo), _U(3 * hi)):
        out[k] = rest[k]
    for j in range(lin_index.shape[0]):
        c = r[lin_index[j]]
        if c == 0.0:
            continue
        e0, e1 = _within(cvert, cptr[j], cptr[j + 1], lo, hi)
        for e in range(_U(e0), _U(e1)):
            b = 3 * cvert[e]
            i0, i1, i2 = _U(b), _U(b + 1), _U(b + 2)
            out[i0] += c * cdisp[e, 0]
            out[i1] += c * cdisp[e, 1]
            out[i2] += c * cdisp[e, 2]


@njit(cache=True, inline="always")
def _within(idx, a, b, lo, hi):
    """The positions in the sorted ``idx[a:b]`` whose values lie in [lo, hi), as a range."""
    return a + np.searchsorted(idx[a:b], lo), a + np.searchsorted(idx[a:b], hi)


@njit(cache=True)
def _matmul3(a, b):
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(cache=True, nogil=True)
def chain(r, x, m0, m1, f0, f1, p0, p1, rides_jaw, is_jaw, has_frame, frames, ctl, unit, rot, pivot, axis,
          col, sign, local, full, part, pw, u0, u1, u2, lo, hi):
    """The rigid parts (SPEC section 2 steps 3-7) on positions ``x`` (3n,), in place, for one state ``r``:
    per stage, its map at weight 1 on the fully weighted vertices, then its motions one after the other on
    the band, each amount scaled by the vertex's weight. ``u0, u1, u2`` are work arrays as long as the
    largest band. Only the vertices lo <= i < hi: a vertex's motion depends on no other vertex's, so
    threads share a frame by vertex ranges."""
    nm = ctl.shape[0]
    vals = np.empty(nm)
    piv = np.empty((nm, 3))
    ax = np.empty((nm, 3))
    jaw_m = np.eye(3)
    jaw_t = np.zeros(3)
    for s in range(m0.shape[0]):
        active = False
        for o in range(m0[s], m1[s]):
            vals[o] = r[ctl[o]] * unit[o]
            if vals[o] != 0.0:
                active = True
        if not active:
            continue
        # Pivots, axes and frame, carried by the jaw's map when the stage rides it (the tongue's root).
        fr = frames[s].copy()
        for o in range(m0[s], m1[s]):
            for a in range(3):
                if rides_jaw[s]:
                    piv[o, a] = (jaw_t[a] + jaw_m[a, 0] * pivot[o, 0] + jaw_m[a, 1] * pivot[o, 1]
                                 + jaw_m[a, 2] * pivot[o, 2])
                    ax[o, a] = jaw_m[a, 0] * axis[o, 0] + jaw_m[a, 1] * axis[o, 1] + jaw_m[a, 2] * axis[o, 2]
                else:
                    piv[o, a] = pivot[o, a]
                    ax[o, a] = axis[o, a]
        if rides_jaw[s]:
            fr = _matmul3(jaw_m, fr)
        # The stage's map at weight 1: x -> M x + t, composed motion by motion.
        mm = np.eye(3)
        t = np.zeros(3)
        rm = np.empty((3, 3))
        for o in range(m0[s], m1[s]):
            v = vals[o]
            if not rot[o]:
                for a in range(3):
                    t[a] += v * ax[o, a]
                continue
            sn, c1 = _sincos1(v)
            kx, ky, kz = ax[o, 0], ax[o, 1], ax[o, 2]
            # R = I + sin K + (1 - cos) K², K = skew(axis)
            rm[0, 0] = 1.0 - c1 * (ky * ky + kz * kz)
            rm[0, 1] = -sn * kz + c1 * kx * ky
            rm[0, 2] = sn * ky + c1 * kx * kz
            rm[1, 0] = sn * kz + c1 * kx * ky
            rm[1, 1] = 1.0 - c1 * (kx * kx + kz * kz)
            rm[1, 2] = -sn * kx + c1 * ky * kz
            rm[2, 0] = -sn * ky + c1 * kx * kz
            rm[2, 1] = sn * kx + c1 * ky * kz
            rm[2, 2] = 1.0 - c1 * (kx * kx + ky * ky)
            mm = _matmul3(rm, mm)  # after (M, t): R M x + R (t - c) + c
            d0, d1, d2 = t[0] - piv[o, 0], t[1] - piv[o, 1], t[2] - piv[o, 2]
            for a in range(3):
                t[a] = rm[a, 0] * d0 + rm[a, 1] * d1 + rm[a, 2] * d2 + piv[o, a]
        if is_jaw[s]:
            jaw_m[:, :] = mm
            jaw_t[:] = t
        # 1. the fully weighted vertices (disjoint from the band, so the order of 1 and 2 is free)
        j0, j1 = _within(full, f0[s], f1[s], lo, hi)
        for j in range(_U(j0), _U(j1)):
            b = 3 * full[j]
            i0, i1, i2 = _U(b), _U(b + 1), _U(b + 2)
            x0, x1, x2 = x[i0], x[i1], x[i2]
            x[i0] = mm[0, 0] * x0 + mm[0, 1] * x1 + mm[0, 2] * x2 + t[0]
            x[i1] = mm[1, 0] * x0 + mm[1, 1] * x1 + mm[1, 2] * x2 + t[1]
            x[i2] = mm[2, 0] * x0 + mm[2, 1] * x1 + mm[2, 2] * x2 + t[2]
        # 2. the band
        b0, b1 = _within(part, p0[s], p1[s], lo, hi)
        k = b1 - b0
        if k == 0:
            continue
        idx = part[b0:b1]
        w = pw[b0:b1]
        a0, a1, a2 = u0[:k], u1[:k], u2[:k]
        if has_frame[s]:
            c = piv[m0[s]].copy()  # every rotation of a framed stage turns about this one pivot
            for o in range(m0[s], m1[s]):
                if rot[o]:
                    c[:] = piv[o]
                    break
            _gather_frame(x, idx, fr, c, a0, a1, a2)
            for o in range(m0[s], m1[s]):
                if vals[o] == 0.0:
                    continue
                if not rot[o]:
                    _shift(a0, a1, a2, w, vals[o] * local[o, 0], vals[o] * local[o, 1], vals[o] * local[o, 2])
                elif col[o] == 0:
                    _turn(a1, a2, w, sign[o] * vals[o])
                elif col[o] == 1:
                    _turn(a2, a0, w, sign[o] * vals[o])
                else:
                    _turn(a0, a1, w, sign[o] * vals[o])
            _scatter_frame(x, idx, fr, c, a0, a1, a2)
        else:
            _gather(x, idx, a0, a1, a2)
            for o in range(m0[s], m1[s]):
                if vals[o] == 0.0:
                    continue
                if not rot[o]:
                    _shift(a0, a1, a2, w, vals[o] * ax[o, 0], vals[o] * ax[o, 1], vals[o] * ax[o, 2])
                else:
                    _rodrigues(a0, a1, a2, w, vals[o], ax[o, 0], ax[o, 1], ax[o, 2], piv[o, 0], piv[o, 1], piv[o, 2])
            _scatter(x, idx, a0, a1, a2)


@njit(cache=True, fastmath=True)
def _gather_frame(x, idx, fr, c, a0, a1, a2):  # u = F^T (x - c)
    for j in range(_U(idx.shape[0])):
        b = 3 * idx[j]
        i0, i1, i2 = _U(b), _U(b + 1), _U(b + 2)
        d0, d1, d2 = x[i0] - c[0], x[i1] - c[1], x[i2] - c[2]
        a0[j] = fr[0, 0] * d0 + fr[1, 0] * d1 + fr[2, 0] * d2
        a1[j] = fr[0, 1] * d0 + fr[1, 1] * d1 + fr[2, 1] * d2
        a2[j] = fr[0, 2] * d0 + fr[1, 2] * d1 + fr[2, 2] * d2


@njit(cache=True, fastmath=True)
def _scatter_frame(x, idx, fr, c, a0, a1, a2):  # x = F u + c
    for j in range(_U(idx.shape[0])):
        b = 3 * idx[j]
        i0, i1, i2 = _U(b), _U(b + 1), _U(b + 2)
        x[i0] = fr[0, 0] * a0[j] + fr[0, 1] * a1[j] + fr[0, 2] * a2[j] + c[0]
        x[i1] = fr[1, 0] * a0[j] + fr[1, 1] * a1[j] + fr[1, 2] * a2[j] + c[1]
        x[i2] = fr[2, 0] * a0[j] + fr[2, 1] * a1[j] + fr[2, 2] * a2[j] + c[2]


@njit(cache=True)
def _gather(x, idx, a0, a1, a2):
    for j in range(_U(idx.shape[0])):
        b = 3 * idx[j]
        a0[j], a1[j], a2[j] = x[_U(b)], x[_U(b + 1)], x[_U(b + 2)]


@njit(cache=True)
def _scatter(x, idx, a0, a1, a2):
    for j in range(_U(idx.shape[0])):
        b = 3 * idx[j]
        x[_U(b)], x[_U(b + 1)], x[_U(b + 2)] = a0[j], a1[j], a2[j]


@njit(cache=True, fastmath=True)
def _turn(p, q, w, v):
    """Turn the plane (p, q) by the angle w * v per point: p' = p cos - q sin, q' = p sin + q cos."""
    for j in range(_U(p.shape[0])):
        sn, c1 = _sincos_series(w[j] * v)
        pj, qj = p[j], q[j]
        p[j] = pj - (pj * c1 + qj * sn)
        q[j] = qj + (pj * sn - qj * c1)


@njit(cache=True, fastmath=True)
def _shift(a0, a1, a2, w, d0, d1, d2):
    for j in range(_U(a0.shape[0])):
        a0[j] += w[j] * d0
        a1[j] += w[j] * d1
        a2[j] += w[j] * d2


@njit(cache=True, fastmath=True)
def _rodrigues(a0, a1, a2, w, v, kx, ky, kz, cx, cy, cz):
    """x += sin K (x - c) + (1 - cos) K² (x - c), the angle w * v per point about unit axis k through c."""
    for j in range(_U(a0.shape[0])):
        sn, c1 = _sincos_series(w[j] * v)
        v0, v1, v2 = a0[j] - cx, a1[j] - cy, a2[j] - cz
        k0 = ky * v2 - kz * v1
        k1 = kz * v0 - kx * v2
        k2 = kx * v1 - ky * v0
        a0[j] += sn * k0 + c1 * (ky * k2 - kz * k1)
        a1[j] += sn * k1 + c1 * (kz * k0 - kx * k2)
        a2[j] += sn * k2 + c1 * (kx * k1 - ky * k0)
