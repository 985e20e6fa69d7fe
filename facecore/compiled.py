"""The whole-mesh forward model on compiled loops (numba), with the numpy evaluation as its reference.

:func:`facecore.deform.evaluate` and :func:`facecore.kinematics.apply_axis_major` call :func:`evaluate` and
:func:`apply_chain` here when :func:`available`; the loops themselves are in :mod:`facecore._kernels`. The
chain's stages (:class:`facecore.kinematics.Chain`) are flattened once per chain into :class:`Plan`, plain
arrays the loops read; nothing about the model is decided here, so the numpy path and this one evaluate
the same motions on the same index sets, and the tests hold them together (tests/test_compiled.py).

Why numba and not more numpy: see :mod:`facecore._kernels`. numba is a dependency; where it cannot be
imported (a platform without its wheels) or ``MIEN_NO_JIT=1`` is set, the numpy path runs, slower and
otherwise the same.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .controls import HI, LO, N_CONTROLS

if TYPE_CHECKING:
    from .deform import ForwardModel
    from .kinematics import Chain

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

__all__ = ["DTYPES", "Plan", "apply_chain", "available", "evaluate", "fits", "plan_of", "point_jacobian", "warm"]

_PER_THREAD = 16384  # a frame spreads over the cores only with at least this many vertices per core
_MAX_THREADS = 8
_CORES = min(os.cpu_count() or 1, _MAX_THREADS)  # asked once: the call costs microseconds
_PIECES = 4  # pieces of a frame per core (see _spread)
_RUN = 32  # the shortest mean run a stage's fully weighted vertices are walked by (see plan_of)

@cache
def _module() -> ModuleType | None:
    if os.environ.get("MIEN_NO_JIT", "") not in ("", "0"):
        return None
    try:
        from . import _kernels
    except ImportError:  # numba missing or unusable here: the numpy path is the same model
        return None
    return _kernels


def available() -> bool:
    """Whether the compiled loops can run here (numba importable and ``MIEN_NO_JIT`` unset)."""
    return _module() is not None


def fits(chain: Chain) -> bool:
    """Whether the whole-mesh loops take this chain: every stage has at most three motions (the three
    slots of :func:`facecore._kernels.chain`) and no rotation can turn by more than 90 degrees (the
    band's series sines hold to float64 rounding up to there). :func:`facecore.kinematics.rigid_chain`
    always builds such a chain for a rig within its own validation's usual values; a rig whose hinge
    turns further runs on numpy, the same model."""
    cached: bool | None = chain.__dict__.get("_fits")
    if cached is not None:
        return cached
    ok = True
    for st in chain.stages:
        if len(st.motions) > 3:
            ok = False
        for m, ci in zip(st.motions, st.control_index, strict=True):
            if m.kind == "rotate" and max(abs(LO[ci]), abs(HI[ci])) * abs(m.unit) > 0.5 * np.pi + 1e-12:
                ok = False
    chain.__dict__["_fits"] = ok
    return ok


@dataclass(frozen=True)
class Plan:
    """A :class:`~facecore.kinematics.Chain` as the flat arrays of :func:`facecore._kernels.chain` (see
    its module docstring for the layout): per stage the ranges of its motions and of the runs of its fully
    weighted vertices and of its band; per run its first vertex, length and (for a band) place in the
    weights; per motion its control, unit, kind, pivot and axis; per band vertex its weight."""

    n: int
    args: tuple[Any, ...]


def _runs(idx: I64) -> tuple[I64, I64, I64]:
    """The sorted vertex list ``idx`` as runs of consecutive vertices: (first vertex, length, position in
    ``idx``) per run."""
    if idx.size == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    at = np.concatenate([[0], np.flatnonzero(np.diff(idx) != 1) + 1]).astype(np.int64)
    lengths = np.diff(np.append(at, idx.size)).astype(np.int64)
    return idx[at].astype(np.int64), lengths, at


def plan_of(chain: Chain) -> Plan:
    """The chain's :class:`Plan`, built once and kept with the chain."""
    cached: Plan | None = chain.__dict__.get("_plan")
    if cached is not None:
        return cached
    sts = chain.stages

    def ranges(sizes: list[int]) -> tuple[I64, I64]:
        ends = np.cumsum(sizes, dtype=np.int64)
        return ends - np.asarray(sizes, dtype=np.int64), ends

    def cat(arrays: list[NDArray[Any]], dtype: type, shape: tuple[int, ...] = (-1,)) -> NDArray[Any]:
        flat = np.concatenate(arrays) if arrays else np.zeros(0)
        return np.ascontiguousarray(flat, dtype=dtype).reshape(shape)

    assert fits(chain), "plan_of on a chain the loops do not take (see fits)"
    for st in sts:
        assert np.all(np.diff(st.full) > 0) and np.all(np.diff(st.part) > 0), "stage vertex lists are sorted"
    full_runs = [_runs(st.full) for st in sts]
    band_runs = [_runs(st.part) for st in sts]
    offsets = np.cumsum([0] + [st.part.size for st in sts])  # where each stage's weights start in pw
    m0, m1 = ranges([len(st.motions) for st in sts])
    # Fully weighted runs of fewer than _RUN vertices on average cost more to enter than to walk (see
    # _kernels); a band is always walked by runs.
    by_runs = np.array([len(fr[0]) * _RUN <= st.full.size for st, fr in zip(sts, full_runs, strict=True)],
                       dtype=np.bool_)
    i0, i1 = ranges([st.full.size for st in sts])
    f0, f1 = ranges([len(fr[0]) for fr in full_runs])
    b0, b1 = ranges([len(br[0]) for br in band_runs])
    plan = Plan(chain.n, (
        m0, m1, f0, f1, cat([fr[0] for fr in full_runs], np.int64), cat([fr[1] for fr in full_runs], np.int64),
        b0, b1, cat([br[0] for br in band_runs], np.int64), cat([br[1] for br in band_runs], np.int64),
        cat([br[2] + off for br, off in zip(band_runs, offsets, strict=False)], np.int64),
        by_runs, i0, i1, cat([st.full for st in sts], np.int64),
        np.array([st.rides_jaw for st in sts], dtype=np.bool_),
        np.array([st.name == "jaw" for st in sts], dtype=np.bool_),
        cat([st.control_index for st in sts], np.int64),
        cat([st.units for st in sts], np.float64),
        np.array([m.kind == "rotate" for st in sts for m in st.motions], dtype=np.bool_),
        cat([st.pivots for st in sts], np.float64, (-1, 3)),
        cat([st.axes for st in sts], np.float64, (-1, 3)),
        cat([st.part_w for st in sts], np.float64)))
    chain.__dict__["_plan"] = plan  # a frozen dataclass still has a __dict__ for caches
    return plan


@dataclass(frozen=True)
class _Linear:
    """The model's linear basis by column: column j moves vertices ``vert[ptr[j]:ptr[j+1]]`` by ``disp``
    (3,) per unit (a muscle moves a vertex in all three coordinates, so one entry carries three numbers);
    the rest positions flattened (3V,)."""

    rest: F64
    ptr: I64
    vert: I64
    disp: F64


#: The precisions the whole-mesh loops run in (:func:`evaluate`'s ``dtype``).
DTYPES = (np.dtype(np.float64), np.dtype(np.float32))


def _linear_of(model: ForwardModel, dtype: np.dtype[Any] = DTYPES[0]) -> _Linear:
    """The model's linear basis by column, its numbers (rest positions, displacements) in ``dtype``."""
    by_dtype: dict[np.dtype[Any], _Linear] | None = model.__dict__.get("_by_column")
    if by_dtype is None:
        by_dtype = model.__dict__["_by_column"] = {}
    cached = by_dtype.get(dtype)
    if cached is not None:
        return cached
    if dtype != np.float64:
        d = _linear_of(model)
        lin = _Linear(d.rest.astype(dtype), d.ptr, d.vert, d.disp.astype(dtype))
        by_dtype[dtype] = lin
        return lin
    v = len(model.rest)
    coo = model.basis_t.tocoo()
    axis, vertex = np.divmod(coo.row.astype(np.int64), v)  # axis-major row a * V + i
    key = coo.col.astype(np.int64) * v + vertex
    uniq, inv = np.unique(key, return_inverse=True)  # sorted by column, then vertex
    disp = np.zeros((len(uniq), 3))
    np.add.at(disp, (inv, axis), coo.data)
    ptr = np.searchsorted(uniq // v, np.arange(model.basis_t.shape[1] + 1)).astype(np.int64)
    lin = _Linear(np.ascontiguousarray(model.rest.reshape(-1), dtype=np.float64), ptr, (uniq % v).astype(np.int64),
                  disp)
    by_dtype[dtype] = lin
    return lin


def _chain_args(chain: Chain, dtype: np.dtype[Any]) -> tuple[Any, ...]:
    """:func:`facecore._kernels.chain`'s plan arguments for positions in ``dtype``, and the series'
    numbers: the band weights and :data:`facecore._kernels.SERIES` in that precision (the rest stays
    float64: per-stage amounts and maps, cast once a stage)."""
    by_dtype: dict[np.dtype[Any], tuple[Any, ...]] | None = chain.__dict__.get("_args")
    if by_dtype is None:
        by_dtype = chain.__dict__["_args"] = {}
    cached = by_dtype.get(dtype)
    if cached is not None:
        return cached
    k = _module()
    assert k is not None
    args = plan_of(chain).args
    out = (*args[:-1], args[-1].astype(dtype), k.SERIES.astype(dtype))
    by_dtype[dtype] = out
    return out


def evaluate(model: ForwardModel, rs: F64, lin_index: I64, dtype: Any = np.float64) -> NDArray[Any]:
    """Positions (B, V, 3), C-contiguous, in ``dtype`` (float64, or float32: half the memory and a little
    faster, within 1e-6 m of float64 on a human head), for clamped states ``rs`` (B, 39): rest + the
    linear basis times the states' ``lin_index`` columns, then the rigid chain; a fresh array. A large
    mesh is shared out over the cores by vertex ranges (:func:`_spread`)."""
    k = _module()
    assert k is not None, "compiled.evaluate called where available() is False"
    dt = dtype if isinstance(dtype, np.dtype) else np.dtype(dtype)
    assert dt in DTYPES, f"compiled.evaluate: dtype {dt} (float64 or float32)"
    lin, plan, args = _linear_of(model, dt), plan_of(model.chain), _chain_args(model.chain, dt)
    rs = np.ascontiguousarray(rs, dtype=np.float64).reshape(-1, N_CONTROLS)
    rl = rs if dt == DTYPES[0] else rs.astype(dt)  # the contractions in the sum's precision
    out = np.empty((len(rs), 3 * plan.n), dtype=dt)

    def run(lo: int, hi: int) -> None:
        for b in range(len(rs)):
            k.linear(rl[b], out[b], lin.rest, lin.ptr, lin.vert, lin.disp, lin_index, lo, hi)
            k.chain(rs[b], out[b], *args, lo, hi)

    _spread(run, plan.n)
    return out.reshape(len(rs), plan.n, 3)


def apply_chain(chain: Chain, x: F64, rs: F64) -> F64:
    """The rigid chain on positions ``x`` (B, n, 3) C-contiguous, in place, for clamped states ``rs``
    (B, 39); returns ``x``."""
    k = _module()
    assert k is not None, "compiled.apply_chain called where available() is False"
    plan = plan_of(chain)
    args = _chain_args(chain, DTYPES[0])
    rs = np.ascontiguousarray(rs, dtype=np.float64).reshape(-1, N_CONTROLS)
    assert x.flags.c_contiguous, "apply_chain needs C-contiguous positions to update in place"
    assert x.shape == (len(rs), plan.n, 3), f"apply_chain: positions {x.shape} for {len(rs)} states, {plan.n} points"
    flat = x.reshape(len(rs), 3 * plan.n)

    def run(lo: int, hi: int) -> None:
        for b in range(len(rs)):
            k.chain(rs[b], flat[b], *args, lo, hi)

    _spread(run, plan.n)
    return x


def _point_plan(chain: Chain) -> tuple[Any, ...]:
    """The arguments of :func:`facecore._kernels.point_jacobian` for the chain's points (kept with it):
    per stage its motions' range, whether it rides the jaw and whether it is the jaw; per motion control,
    unit, kind, pivot and axis; per motion and point the weight (M, n)."""
    cached: tuple[Any, ...] | None = chain.__dict__.get("_point_plan")
    if cached is not None:
        return cached
    sts = chain.stages
    ends = np.cumsum([len(st.motions) for st in sts], dtype=np.int64)
    sizes = np.array([len(st.motions) for st in sts], dtype=np.int64)

    def stack(arrays: list[F64], shape: tuple[int, ...]) -> F64:
        return np.ascontiguousarray(np.concatenate(arrays) if arrays else np.zeros(0), dtype=np.float64).reshape(shape)

    weights = [np.broadcast_to(chain.weights(st), (len(st.motions), chain.n)) for st in sts]
    ctl = np.concatenate([st.control_index for st in sts]) if sts else np.zeros(0)
    out = (ends - sizes, ends,
           np.array([st.rides_jaw for st in sts], dtype=np.bool_),
           np.array([st.name == "jaw" for st in sts], dtype=np.bool_),
           np.ascontiguousarray(ctl, dtype=np.int64),
           stack([st.units for st in sts], (-1,)),
           np.array([m.kind == "rotate" for st in sts for m in st.motions], dtype=np.bool_),
           stack([st.pivots for st in sts], (-1, 3)), stack([st.axes for st in sts], (-1, 3)),
           stack(weights, (-1, chain.n)))
    chain.__dict__["_point_plan"] = out
    return out


def point_jacobian(chain: Chain, q: F64, r: F64) -> tuple[F64, F64, F64]:
    """The rigid parts on the chain's points with their derivatives for one clamped state ``r`` (39,),
    from pre-rigid positions ``q`` (n, 3): (p (n, 3), dp/dq (n, 3, 3), dp/dr (n, 3, 39)); see
    :func:`facecore.kinematics.jacobian`, which adds the tongue's ride on the jaw."""
    k = _module()
    assert k is not None, "compiled.point_jacobian called where available() is False"
    n = chain.n
    if np.shape(q) != (n, 3) or np.shape(r) != (N_CONTROLS,):
        raise ValueError(f"jacobian takes positions ({n}, 3) and one state ({N_CONTROLS},), "
                         f"got {np.shape(q)} and {np.shape(r)}")
    x = np.empty((n, 3))
    a = np.empty((n, 3, 3))
    jac = np.zeros((n, 3, N_CONTROLS))
    if n == 0 or not chain.stages:
        x[:] = q
        a[:] = np.eye(3)
        return x, a, jac
    k.point_jacobian(np.ascontiguousarray(r, dtype=np.float64), np.ascontiguousarray(q, dtype=np.float64),
                     *_point_plan(chain), x, a, jac)
    return x, a, jac


_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _pool(workers: int) -> ThreadPoolExecutor:
    """One pool of worker threads for the process, made on first use."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(workers, thread_name_prefix="mien-frame")
        return _POOL


def _forget_pool() -> None:
    # A forked child has the pool object but not its threads: it makes its own on first use.
    global _POOL, _POOL_LOCK
    _POOL, _POOL_LOCK = None, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _spread(run: Callable[[int, int], None], n: int) -> None:
    """``run(lo, hi)`` over the vertices 0..n-1, shared out over the cores when the mesh is large enough (the
    loops release the GIL, and each vertex's motion depends on no other's). The range is cut into a few
    pieces per core that the calling thread and the pool's take in turn, so a core busy with other work
    delays the frame by one piece, not by half of it. A thread already inside a share (a pool worker) runs
    its work itself rather than wait on the pool it is part of."""
    cores = min(_CORES, n // _PER_THREAD)
    if cores < 2 or threading.current_thread().name.startswith("mien-frame"):
        run(0, n)
        return
    bounds = np.linspace(0, n, _PIECES * cores + 1).astype(np.int64).tolist()
    pieces = iter(zip(bounds[:-1], bounds[1:], strict=True))
    lock = threading.Lock()

    def take() -> None:
        while True:
            with lock:
                piece = next(pieces, None)
            if piece is None:
                return
            run(*piece)

    helpers = [_pool(_CORES).submit(take) for _ in range(cores - 1)]
    take()  # this thread works too, and finishes whatever the pool has not started
    for f in helpers:
        f.result()


def warm() -> bool:
    """Compile the loops now (or load them from numba's cache) on a small synthetic face, so the first real
    frame, drag or solve does not pay for it: ``make`` runs this once after installing. Returns
    :func:`available`."""
    if not available():
        return False
    from .deform import evaluate as _evaluate
    from .kinematics import jacobian
    from .solve.qp import box_qp
    from .synthetic import synthetic_face

    face = synthetic_face(n_lat=12, n_lon=16)
    r = np.zeros(N_CONTROLS) + 0.1
    _evaluate(face.model, r[None])
    _evaluate(face.model, r[None], dtype=np.float32)
    points = np.array(sorted(face.landmarks.values()), dtype=np.int64)
    jacobian(face.chain.subset(points), face.rest[points], r)  # the solvers' feature points
    box_qp(np.eye(3), np.ones(3), np.zeros(3), np.ones(3), np.zeros(3))
    return True
