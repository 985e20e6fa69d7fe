"""The whole-mesh forward model compiled with numba: the muscle sum and the rigid chain, one pass each per
state. Imported only through :mod:`facecore.compiled`, which builds the flat plan these loops read and
falls back to the numpy evaluation when numba is missing.

Why compiled code: the built-in head's neck band turns 32k vertices each by its own three angles. In
numpy every sine and every rotation is several passes over the whole band, and the frame spent 16 ms in
them. Here each vertex of a band goes through all its stage's motions in registers: one read and one write
of it per stage, with the sines computed in the same loop.

A stage's sorted vertex lists fall into runs of consecutive vertices (the head's neck band is 292 runs):
over a run the positions are contiguous and the loop vectorises. A band is always walked by runs: even at
one vertex a run the vectorised band loop is as fast as a walk through an index list, and at the jaw's
3.4 vertices a run it is 3x faster. The map at weight 1 is cheap per vertex, and where its runs are short
entering a vectorised loop costs more than it saves: there the vertices are visited through their index
list instead. :mod:`facecore.compiled` decides which, per stage.

The per-point loops are compiled with fastmath (reassociation and fused multiply-adds: twice as fast here);
the inputs are finite (clamped states, checked meshes) and the results stay within 1e-15 m of the numpy
path's.

Sines: the band's angles are w * a with |a| <= 90 degrees. They are taken from the half angle's Taylor
series (to x^15 and x^16, at float64 rounding for |x| <= pi/4) and the double-angle formulas, which
vectorise where a libm call does not; the one map at weight 1 per stage uses libm.

Shapes: positions vertex-major, (n, 3) flattened to (3n,); one clamped state (39,). Per stage s: its
motions ``m0[s]:m1[s]``; its fully weighted vertices as runs ``f0[s]:f1[s]`` (first vertex ``fv``, length
``fn``) and as the list ``full[i0[s]:i1[s]]``; its band as runs ``b0[s]:b1[s]`` (``bv``, ``bn``, and ``bq``
the run's place in the weights ``pw``). Per motion: control, unit, rotation or translation, pivot and
axis.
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


# Taylor coefficients of sin x = x (1 + S1 x² + S2 x⁴ + ...) to x^15 and of cos x = 1 + C1 x² + ... to x^16:
# for |x| <= pi/4 the next terms are below 5e-17 (the series' error against libm is 4e-16 at most).
_S1, _S2, _S3, _S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S5, _S6, _S7 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0
_C1, _C2, _C3, _C4, _C5 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0
_C6, _C7, _C8 = 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0
#: The series' numbers as one array, which the loops take in the positions' own precision (float64, or
#: float32 for :func:`facecore.deform.evaluate`'s ``dtype=np.float32``): a Python float in a float32 loop
#: would make all of it float64. Order: 1/2, S7 .. S1, 1, C8 .. C1, 1, 2 (see :func:`_sincos_series`).
SERIES = np.array([0.5, _S7, _S6, _S5, _S4, _S3, _S2, _S1, 1.0, _C8, _C7, _C6, _C5, _C4, _C3, _C2, _C1, 1.0, 2.0])


@njit(cache=True, inline="always")
def _series(cfa):
    """:data:`SERIES` as a tuple of scalars, read once before a loop (an array read inside it could alias
    the positions being written, and LLVM would read it again at every vertex)."""
    return (cfa[0], cfa[1], cfa[2], cfa[3], cfa[4], cfa[5], cfa[6], cfa[7], cfa[8], cfa[9], cfa[10], cfa[11],
            cfa[12], cfa[13], cfa[14], cfa[15], cfa[16], cfa[17], cfa[18])


@njit(cache=True, inline="always")
def _sincos_series(a, cf):
    """(sin a, 1 - cos a) for |a| <= pi/2 from the half angle's Taylor series: vectorisable, within an ulp
    or two of libm. ``cf``: :func:`_series` of :data:`SERIES` in a's precision."""
    h = cf[0] * a
    x2 = h * h
    s = ((((((cf[1] * x2 + cf[2]) * x2 + cf[3]) * x2 + cf[4]) * x2 + cf[5]) * x2 + cf[6]) * x2 + cf[7]) * x2 + cf[8]
    s *= h
    c = (((((((cf[9] * x2 + cf[10]) * x2 + cf[11]) * x2 + cf[12]) * x2 + cf[13]) * x2 + cf[14]) * x2 + cf[15]) * x2
         + cf[16]) * x2 + cf[17]
    return cf[18] * s * c, cf[18] * s * s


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
def _stage_map(vals, piv, ax, rot, o0, o1):
    """The map at weight 1 of the motions o0..o1-1 with amounts ``vals``: x -> M x + t, (M (3, 3), t (3,)),
    composed motion by motion (each rotation by libm's sine)."""
    mm = np.eye(3)
    t = np.zeros(3)
    rm = np.empty((3, 3))
    for o in range(o0, o1):
        v = vals[o]
        if not rot[o]:
            for a in range(3):
                t[a] += v * ax[o, a]
            continue
        sn, c1 = _sincos1(v)
        _rotation(rm, sn, c1, ax[o, 0], ax[o, 1], ax[o, 2])
        mm = _matmul3(rm, mm)  # after (M, t): R M x + R (t - c) + c
        d0, d1, d2 = t[0] - piv[o, 0], t[1] - piv[o, 1], t[2] - piv[o, 2]
        for a in range(3):
            t[a] = rm[a, 0] * d0 + rm[a, 1] * d1 + rm[a, 2] * d2 + piv[o, a]
    return mm, t


@njit(cache=True, inline="always")
def _rotation(rm, sn, c1, kx, ky, kz):
    """R = I + sin K + (1 - cos) K², K = skew(k), into ``rm`` (3, 3)."""
    rm[0, 0] = 1.0 - c1 * (ky * ky + kz * kz)
    rm[0, 1] = -sn * kz + c1 * kx * ky
    rm[0, 2] = sn * ky + c1 * kx * kz
    rm[1, 0] = sn * kz + c1 * kx * ky
    rm[1, 1] = 1.0 - c1 * (kx * kx + kz * kz)
    rm[1, 2] = -sn * kx + c1 * ky * kz
    rm[2, 0] = -sn * ky + c1 * kx * kz
    rm[2, 1] = sn * kx + c1 * ky * kz
    rm[2, 2] = 1.0 - c1 * (kx * kx + ky * ky)


@njit(cache=True, nogil=True)
def chain(r, x, m0, m1, f0, f1, fv, fn, b0, b1, bv, bn, bq, by_runs, i0, i1, full, rides_jaw,
          is_jaw, ctl, unit, rot, pivot, axis, pw, cfa, lo, hi):
    """The rigid parts (SPEC section 2 steps 3-7) on positions ``x`` (3n,), in place, for one state ``r``:
    per stage, its map at weight 1 on the fully weighted vertices, then its motions one after the other on
    the band, each amount scaled by the vertex's weight. The band is walked by runs (``b0[s]:b1[s]``), the
    fully weighted vertices by runs (``f0[s]:f1[s]``) where ``by_runs[s]``, else by index
    (``full[i0[s]:i1[s]]``). Only the vertices lo <= i < hi: a vertex's motion depends on no other
    vertex's, so threads share a frame by vertex ranges."""
    nm = ctl.shape[0]
    vals = np.empty(nm)
    piv = np.empty((nm, 3))
    ax = np.empty((nm, 3))
    jaw_m = np.eye(3)
    jaw_t = np.zeros(3)
    sl = np.zeros((3, 10))
    # The maps and slots in the positions' own precision (float32 for dtype=np.float32), made once a call.
    mx = np.empty((3, 3), x.dtype)
    tx = np.empty(3, x.dtype)
    slx = np.empty((3, 10), x.dtype)
    for s in range(m0.shape[0]):
        active = False
        for o in range(m0[s], m1[s]):
            vals[o] = r[ctl[o]] * unit[o]
            if vals[o] != 0.0:
                active = True
        if not active:
            continue
        # Pivots and axes, carried by the jaw's map when the stage rides it (the tongue's root).
        for o in range(m0[s], m1[s]):
            for a in range(3):
                if rides_jaw[s]:
                    piv[o, a] = (jaw_t[a] + jaw_m[a, 0] * pivot[o, 0] + jaw_m[a, 1] * pivot[o, 1]
                                 + jaw_m[a, 2] * pivot[o, 2])
                    ax[o, a] = jaw_m[a, 0] * axis[o, 0] + jaw_m[a, 1] * axis[o, 1] + jaw_m[a, 2] * axis[o, 2]
                else:
                    piv[o, a] = pivot[o, a]
                    ax[o, a] = axis[o, a]
        mm, t = _stage_map(vals, piv, ax, rot, m0[s], m1[s])
        if is_jaw[s]:
            jaw_m[:, :] = mm
            jaw_t[:] = t
        # 1. the fully weighted vertices (disjoint from the band, so the order of 1 and 2 is free), the map
        # in the positions' precision
        mx[:, :] = mm
        tx[:] = t
        if by_runs[s]:
            _map_runs(x, fv, fn, f0[s], f1[s], mx, tx, lo, hi)
        else:
            j0, j1 = _within(full, i0[s], i1[s], lo, hi)
            _map_idx(x, full, j0, j1, mx, tx)
        # 2. the band: every stage has at most three motions (kinematics.rigid_chain), one slot each
        if b1[s] == b0[s]:
            continue
        # A slot is a rotation and the translations after it; motions at zero are left out.
        sl[:, :] = 0.0
        ns = 0
        for o in range(m0[s], m1[s]):
            if vals[o] == 0.0:
                continue
            if rot[o] or ns == 0:
                ns += 1
            if rot[o]:
                sl[ns - 1, 0] = vals[o]
                sl[ns - 1, 1:4] = ax[o]
                sl[ns - 1, 4:7] = piv[o]
            else:
                sl[ns - 1, 7:10] += vals[o] * ax[o]
        slx[:, :] = sl
        _band_runs(x, bv, bn, bq, b0[s], b1[s], pw, slx, cfa, lo, hi)


# Long runs: the positions are contiguous, read and written in place with stride-3 accesses LLVM vectorises.
# (The last version gathered a band into work arrays and scattered it back: those two passes were most of
# the head stage.)


@njit(cache=True, fastmath=True, nogil=True)
def _map_runs(x, rv, rn, r0, r1, mm, t, lo, hi):
    """x -> M x + t on the vertices of runs r0..r1-1 that lie in [lo, hi)."""
    m00, m01, m02 = mm[0, 0], mm[0, 1], mm[0, 2]
    m10, m11, m12 = mm[1, 0], mm[1, 1], mm[1, 2]
    m20, m21, m22 = mm[2, 0], mm[2, 1], mm[2, 2]
    t0, t1, t2 = t[0], t[1], t[2]
    for r in range(r0, r1):
        s = max(rv[r], lo)
        e = min(rv[r] + rn[r], hi)
        for i in range(_U(3 * s), _U(3 * e), _U(3)):
            x0, x1, x2 = x[i], x[i + _U(1)], x[i + _U(2)]
            x[i] = m00 * x0 + m01 * x1 + m02 * x2 + t0
            x[i + _U(1)] = m10 * x0 + m11 * x1 + m12 * x2 + t1
            x[i + _U(2)] = m20 * x0 + m21 * x1 + m22 * x2 + t2


@njit(cache=True, inline="always")
def _slot(x0, x1, x2, wj, a, kx, ky, kz, cx, cy, cz, dx, dy, dz, cf):
    """One motion at weight wj: the rotation by wj * a about unit axis k through c (Rodrigues, as
    :func:`_rodrigues`), then the shift wj * d; a rotation has d = 0 and a shift a = 0 and k = 0, so the
    two share one branch-free body."""
    sn, c1 = _sincos_series(wj * a, cf)
    v0, v1, v2 = x0 - cx, x1 - cy, x2 - cz
    k0 = ky * v2 - kz * v1
    k1 = kz * v0 - kx * v2
    k2 = kx * v1 - ky * v0
    return (x0 + sn * k0 + c1 * (ky * k2 - kz * k1) + wj * dx,
            x1 + sn * k1 + c1 * (kz * k0 - kx * k2) + wj * dy,
            x2 + sn * k2 + c1 * (kx * k1 - ky * k0) + wj * dz)


@njit(cache=True, fastmath=True, nogil=True)
def _band_runs(x, rv, rn, rq, r0, r1, pw, sl, cfa, lo, hi):
    """A band's motions in order, each scaled by the vertex's weight ``pw``, on the vertices of runs
    r0..r1-1 in [lo, hi), in place: every motion of a vertex in registers, one read and one write of it.
    ``sl`` (3, 10): the stage's motions as up to 3 slots (a, kx, ky, kz, cx, cy, cz, dx, dy, dz), each a
    rotation and the translations that follow it; unused slots are zeros.

    The loop over a run's vertices has no branch: with one, LLVM left it scalar (the head's neck band took
    1.4 ms here, 0.37 ms vectorised). Stages with fewer slots run the same loop with zero slots, which
    leave every coordinate as it is (x + 0): the lids' and the tongue's bands are a few hundred vertices
    each, where two idle slots cost microseconds."""
    a0, k00, k01, k02 = sl[0, 0], sl[0, 1], sl[0, 2], sl[0, 3]
    c00, c01, c02, d00, d01, d02 = sl[0, 4], sl[0, 5], sl[0, 6], sl[0, 7], sl[0, 8], sl[0, 9]
    a1, k10, k11, k12 = sl[1, 0], sl[1, 1], sl[1, 2], sl[1, 3]
    c10, c11, c12, d10, d11, d12 = sl[1, 4], sl[1, 5], sl[1, 6], sl[1, 7], sl[1, 8], sl[1, 9]
    a2, k20, k21, k22 = sl[2, 0], sl[2, 1], sl[2, 2], sl[2, 3]
    c20, c21, c22, d20, d21, d22 = sl[2, 4], sl[2, 5], sl[2, 6], sl[2, 7], sl[2, 8], sl[2, 9]
    cf = _series(cfa)
    for r in range(r0, r1):
        s = max(rv[r], lo)
        e = min(rv[r] + rn[r], hi)
        q = rq[r] + (s - rv[r])
        for j in range(_U(max(e - s, 0))):
            i = _U(3) * (_U(s) + j)
            wj = pw[_U(q) + j]
            x0, x1, x2 = x[i], x[i + _U(1)], x[i + _U(2)]
            x0, x1, x2 = _slot(x0, x1, x2, wj, a0, k00, k01, k02, c00, c01, c02, d00, d01, d02, cf)
            x0, x1, x2 = _slot(x0, x1, x2, wj, a1, k10, k11, k12, c10, c11, c12, d10, d11, d12, cf)
            x0, x1, x2 = _slot(x0, x1, x2, wj, a2, k20, k21, k22, c20, c21, c22, d20, d21, d22, cf)
            x[i], x[i + _U(1)], x[i + _U(2)] = x0, x1, x2


# Short runs of fully weighted vertices (the jaw's 12k, on the built-in head) cost more to enter than to
# walk: there the vertices are visited through their index list, one at a time.


@njit(cache=True, fastmath=True, nogil=True)
def _map_idx(x, idx, j0, j1, mm, t):
    """x -> M x + t on the vertices ``idx[j0:j1]``."""
    m00, m01, m02 = mm[0, 0], mm[0, 1], mm[0, 2]
    m10, m11, m12 = mm[1, 0], mm[1, 1], mm[1, 2]
    m20, m21, m22 = mm[2, 0], mm[2, 1], mm[2, 2]
    t0, t1, t2 = t[0], t[1], t[2]
    for j in range(_U(j0), _U(j1)):
        i = _U(3) * _U(idx[j])
        x0, x1, x2 = x[i], x[i + _U(1)], x[i + _U(2)]
        x[i] = m00 * x0 + m01 * x1 + m02 * x2 + t0
        x[i + _U(1)] = m10 * x0 + m11 * x1 + m12 * x2 + t1
        x[i + _U(2)] = m20 * x0 + m21 * x1 + m22 * x2 + t2


# --- Feature points: the rigid parts with their derivatives ------------------------------------------------


@njit(cache=True, nogil=True)
def point_jacobian(r, q, m0, m1, rides_jaw, is_jaw, ctl, unit, rot, pivot, axis, w, x, amap, jac):
    """The rigid parts on a few points with their derivatives (:func:`facecore.kinematics.jacobian`, whose
    numpy version is the reference): from pre-rigid positions ``q`` (n, 3) and one state ``r`` (39,), the
    positions ``x`` (n, 3), dp/dq ``amap`` (n, 3, 3) and dp/dr ``jac`` (n, 3, 39) (added to: pass zeros).
    Motions as in :func:`chain`, flattened over the stages ``m0[s]:m1[s]``; ``w`` (M, n) each motion's
    weight per point. The tongue's carry by the jaw moves its pivots and axes; the jaw columns of that carry
    are not here (the numpy caller adds them by finite differences)."""
    nm = ctl.shape[0]
    n = q.shape[0]
    vals = np.empty(nm)
    for o in range(nm):
        vals[o] = r[ctl[o]] * unit[o]
    piv = pivot.copy()
    ax = axis.copy()
    for s in range(m0.shape[0]):  # pivots and axes of the stages riding the jaw, carried by its map
        if not rides_jaw[s]:
            continue
        for sj in range(m0.shape[0]):
            if is_jaw[sj]:
                jm, jt = _stage_map(vals, pivot, axis, rot, m0[sj], m1[sj])
                for o in range(m0[s], m1[s]):
                    for a in range(3):
                        piv[o, a] = jt[a] + jm[a, 0] * pivot[o, 0] + jm[a, 1] * pivot[o, 1] + jm[a, 2] * pivot[o, 2]
                        ax[o, a] = jm[a, 0] * axis[o, 0] + jm[a, 1] * axis[o, 1] + jm[a, 2] * axis[o, 2]
    vec = np.empty((nm, 3))
    rots = np.empty((nm, 3, 3))
    after = np.empty((3, 3))
    tmp = np.empty((3, 3))
    for i in range(n):
        x0, x1, x2 = q[i, 0], q[i, 1], q[i, 2]
        # forward: each motion at this point's weight, its derivative taken at its output
        for o in range(nm):
            wo = w[o, i]
            kx, ky, kz = ax[o, 0], ax[o, 1], ax[o, 2]
            if rot[o]:
                cx, cy, cz = piv[o, 0], piv[o, 1], piv[o, 2]
                if vals[o] != 0.0 and wo != 0.0:
                    sn, c1 = _sincos1(wo * vals[o])
                    _rotation(rots[o], sn, c1, kx, ky, kz)
                    v0, v1, v2 = x0 - cx, x1 - cy, x2 - cz
                    x0 = rots[o, 0, 0] * v0 + rots[o, 0, 1] * v1 + rots[o, 0, 2] * v2 + cx
                    x1 = rots[o, 1, 0] * v0 + rots[o, 1, 1] * v1 + rots[o, 1, 2] * v2 + cy
                    x2 = rots[o, 2, 0] * v0 + rots[o, 2, 1] * v1 + rots[o, 2, 2] * v2 + cz
                else:
                    rots[o, 0, 0] = -2.0  # marks "the identity": no rotation to carry
                s_ = wo * unit[o]
                v0, v1, v2 = x0 - cx, x1 - cy, x2 - cz
                vec[o, 0] = s_ * (ky * v2 - kz * v1)
                vec[o, 1] = s_ * (kz * v0 - kx * v2)
                vec[o, 2] = s_ * (kx * v1 - ky * v0)
            else:
                if vals[o] != 0.0:
                    x0 += wo * vals[o] * kx
                    x1 += wo * vals[o] * ky
                    x2 += wo * vals[o] * kz
                s_ = wo * unit[o]
                vec[o, 0], vec[o, 1], vec[o, 2] = s_ * kx, s_ * ky, s_ * kz
                rots[o, 0, 0] = -2.0
        x[i, 0], x[i, 1], x[i, 2] = x0, x1, x2
        # backward: carry each derivative through the rotations after it; their product is dp/dq
        after[:, :] = 0.0
        after[0, 0] = after[1, 1] = after[2, 2] = 1.0
        for o in range(nm - 1, -1, -1):
            c = ctl[o]
            for a in range(3):
                jac[i, a, c] += after[a, 0] * vec[o, 0] + after[a, 1] * vec[o, 1] + after[a, 2] * vec[o, 2]
            if rots[o, 0, 0] != -2.0:
                for a in range(3):
                    for b in range(3):
                        tmp[a, b] = (after[a, 0] * rots[o, 0, b] + after[a, 1] * rots[o, 1, b]
                                     + after[a, 2] * rots[o, 2, b])
                after[:, :] = tmp
        amap[i] = after
