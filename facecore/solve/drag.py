"""Point drags (the studio's teach mode): the dragged point goes where the hand puts it, and nothing else
changes unless it must (direct manipulation, Lewis & Anjyo 2010).

One drag step is a bounded least-squares solve (:meth:`Solver._lsq`) over a small *active set* of
controls; every other control stays exactly where it was:

1. **Candidates** (the paper's zone rule, read off the Jacobian): the controls whose column at the dragged
   point moves it by at least :data:`CANDIDATE_FRACTION` of the largest column (per full range). The head
   is never one: a drag does not turn the head (a point only the head moves does not move). One-sided
   controls (``_l`` / ``_r``) of the other side are not candidates unless the drag is mirrored.
2. **Few controls** (an active-set rule, like orthogonal matching pursuit): a gesture starts with none;
   while the dragged point misses its target by more than :data:`ADD_TOLERANCE_M`, the candidate that
   explains most of the remaining miss (the weighted residual's correlation with its column, feasible
   within its range) joins, and stays only if it helps. The set lives for the gesture (one anchor state)
   and ends with the settling step of the release.
3. **Holds**: the other feature points are held where the gesture's anchor state put them: softly near
   the dragged point (not at all within ``hold_radius``: its skin moves with it), strongly beyond
   :data:`FAR_RADIUS` (:data:`FAR_WEIGHT`), **pins** strongest (:data:`PIN_WEIGHT`).
4. **Fallback**: when the few controls stop short and every candidate at once gets much nearer, the drag
   takes that, keeping only the controls it really moved.
5. **Mirror**: the matching point on the other side (found by reflecting the rest positions in the face's
   mid-plane) is dragged by the mirrored displacement.

With no rigid control active (lips, brows, cheeks), the problem is linear in the contractions and each
step needs no pass through the rigid chain (:meth:`Solver._rigid_map`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..controls import INDEX, N_CONTROLS, NAMES, SPAN, clamp, indices
from ..errors import MienError
from .common import F64, I64, RIGID_INDEX, Solution, SolveError

if TYPE_CHECKING:
    from .lsq import Solver

__all__ = ["ADD_TOLERANCE_M", "CANDIDATE_FRACTION", "FAR_RADIUS", "FAR_WEIGHT", "PIN_WEIGHT", "Gesture",
           "control_sides", "drag",
           "mirror_pairs", "point_sides", "riding_along"]

#: A control is a candidate for a drag when its column at the dragged point is at least this fraction of
#: the largest (metres per full range): below it, a control hardly moves the point and stays put.
CANDIDATE_FRACTION = 0.1
#: A control joins the active set while the dragged point misses by more than this (metres).
ADD_TOLERANCE_M = 0.05e-3
#: A control that joined must cut the miss by this fraction (and by 0.01 mm) to stay.
ADD_MIN_GAIN = 0.1
#: Weight of a pinned point against the dragged one's 1.
PIN_WEIGHT = 1e4
#: Held points this far from the dragged one (mouth widths; 0.8 is 4 cm on the built-in head) are held
#: with this weight: a drag does not move the far side of the face (a control that would must not serve).
FAR_RADIUS = 0.8
FAR_WEIGHT = 100.0
HEAD = ("head_pitch", "head_yaw", "head_roll")
_HEAD_INDEX = np.array([INDEX[n] for n in HEAD], dtype=np.int64)


@dataclass
class Gesture:
    """What one drag keeps from step to step: its anchor state's points and Jacobian, the candidates and
    the active set (controls by index), and the candidates tried and refused (with the miss then)."""

    key: bytes
    points: F64  # (k, 3) the anchor state's feature points
    jac: F64  # (k, 3, 39) their Jacobian at the anchor
    candidates: NDArray[np.bool_]
    active: NDArray[np.bool_]
    refused: dict[int, float] = field(default_factory=dict)
    all_refused: float = 0.0  # the miss when trying every candidate at once did not help (0: never)
    # What follows from the anchor's Jacobian alone (candidates, riding points), per dragged set and options
    _memo: dict[tuple[object, ...], NDArray[np.bool_]] = field(default_factory=dict)

    def memo(self, key: tuple[object, ...], make: Callable[[], NDArray[np.bool_]]) -> NDArray[np.bool_]:
        """``make()`` once per key for this gesture (its result depends only on the anchor's points and
        Jacobian and on the key); a copy, so a caller cannot change what later steps get."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key].copy()


def point_sides(solver: Solver) -> I64:
    """(k,) +1 for feature points left of the mid-plane (+x), -1 right, 0 on it (within 2 % of the mouth
    width)."""
    x = solver.rest[:, 0] - _mid_x(solver)
    out: I64 = np.where(x > 0.02 * solver.mouth_width, 1, np.where(x < -0.02 * solver.mouth_width, -1, 0))
    return out


def control_sides() -> I64:
    """(39,) +1 for the left-side controls (``_l``), -1 for the right (``_r``), 0 for the others."""
    return _CONTROL_SIDES.copy()


_CONTROL_SIDES = np.array([1 if n.endswith("_l") else -1 if n.endswith("_r") else 0 for n in NAMES],
                          dtype=np.int64)


def _mid_x(solver: Solver) -> float:
    return float(0.5 * (solver.rest[:, 0].max() + solver.rest[:, 0].min()))


def mirror_pairs(solver: Solver) -> dict[str, str]:
    """``{fdp: its mirror image}`` for the feature points whose reflection in the mid-plane (x) lands on
    another feature point (within 5 % of the mouth width); points on the mid-plane have none."""
    sides = point_sides(solver)
    m = solver.rest.copy()
    m[:, 0] = 2.0 * _mid_x(solver) - m[:, 0]
    gap = np.linalg.norm(m[:, None, :] - solver.rest[None, :, :], axis=2)
    out: dict[str, str] = {}
    for i, fdp in enumerate(solver.ids):
        j = int(np.argmin(gap[i]))
        if sides[i] != 0 and sides[j] == -sides[i] and gap[i, j] < 0.05 * solver.mouth_width:
            out[fdp] = solver.ids[j]
    return out


_REFLECT = np.diag([-1.0, 1.0, 1.0])
_I3 = np.eye(3)


def _metric(view: ArrayLike | None, depth_weight: float) -> F64:
    """(3, 3) the screen-plane metric for a viewing direction (identity without one)."""
    if view is None:
        return np.eye(3)
    v = np.asarray(view, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.isfinite(v).all() or not np.linalg.norm(v) > 0:
        raise SolveError(f"view must be a non-zero 3-vector, got {view!r}")
    v = v / np.linalg.norm(v)
    # sqrt: the metric multiplies the residual, whose square the cost adds.
    out: F64 = np.eye(3) - (1.0 - np.sqrt(depth_weight)) * np.outer(v, v)
    return out


def drag(solver: Solver, previous: ArrayLike, moved: Mapping[str, ArrayLike], *,
         hold: bool | Iterable[str] = True, anchor: ArrayLike | None = None, lock: Iterable[str] = (),
         max_iter: int = 2, view: ArrayLike | None = None, pins: Iterable[str] = (),
         mirror: bool = False) -> Solution:
    """One step of a point drag by the active-set rule above; see :meth:`Solver.drag`."""
    s = solver
    prev = clamp(previous)
    if prev.ndim != 1:
        raise SolveError(f"previous must be one face state (39,), got {prev.shape}")
    start = prev if anchor is None else clamp(anchor)
    d_sel, d_pos = s._targets(moved, "position")
    locked = np.zeros(N_CONTROLS, dtype=bool)
    try:
        locked[indices(lock)] = True
    except MienError as err:
        raise SolveError(f"lock: {err}") from None
    pin_ids = [p for p in pins if p in s.index]
    g = _gesture(s, start, d_sel)
    if max_iter > 2:  # settling at the end of a gesture: every road may be tried again
        g.refused.clear()
        g.all_refused = 0.0
    # 1. The dragged points, their mirror images, the pins and the held points, each with a weight.
    # While dragging, depth counts a little (depth_weight) so the few controls chosen do not push the point
    # in or out of the face; on release (the settling step) the depth is left to the controls chosen, so
    # a point on an arc (the chin on the jaw's) lands on the mouse's ray instead of short of it.
    m_one = _metric(view, s.depth_weight if max_iter <= 2 else 1e-6)
    sel = list(d_sel.tolist())
    y = list(d_pos)
    metrics = [m_one] * len(sel)
    if mirror:
        pairs = mirror_pairs(s)
        for i, pos in zip(d_sel.tolist(), d_pos, strict=True):
            other = pairs.get(s.ids[i])
            if other is None or s.index[other] in sel:
                continue
            j = s.index[other]
            sel.append(j)
            y.append(g.points[j] + _REFLECT @ (pos - g.points[i]))
            metrics.append(_REFLECT @ m_one @ _REFLECT)
    n_drag = len(sel)
    dragged = np.array(sel, dtype=np.int64)
    w = [1.0] * n_drag
    taken = set(sel)
    for p in pin_ids:
        j = s.index[p]
        if j not in taken:
            sel.append(j)
            y.append(g.points[j])
            metrics.append(_I3)
            w.append(PIN_WEIGHT)
            taken.add(j)
    keep = s.ids if hold is True else () if hold is False else tuple(hold)
    gap = np.linalg.norm(s.rest[:, None, :] - s.rest[dragged][None, :, :], axis=2).min(axis=1)
    fall = np.minimum(1.0, (gap / (s.hold_radius * s.mouth_width)) ** 2) * s.hold_weight
    riding = g.memo(("riding", dragged.tobytes()), lambda: riding_along(s, g, dragged))
    fall[(gap >= FAR_RADIUS * s.mouth_width) & ~riding] = FAR_WEIGHT
    fall[riding] = 0.0  # they ride the dragged point's rigid part: they must move with it, so none is held
    # The held points in one go (a drag step holds dozens; a Python loop over them was a tenth of the step).
    order = dict.fromkeys(s.index[k] for k in keep if k in s.index)  # first occurrence, in order
    held = np.fromiter((j for j in order if j not in taken), dtype=np.int64)
    sel_a = np.concatenate([np.array(sel, dtype=np.int64), held])
    y_a = np.concatenate([np.array(y, dtype=np.float64).reshape(-1, 3), g.points[held]])
    w_a = np.concatenate([np.array(w, dtype=np.float64), fall[held]])
    metric = np.concatenate([np.array(metrics, dtype=np.float64).reshape(-1, 3, 3),
                             np.broadcast_to(np.eye(3), (len(held), 3, 3))])
    # 2. The candidates for these dragged points (once per gesture and set of dragged points).
    cand = g.memo(("candidates", dragged.tobytes(), m_one.tobytes(), locked.tobytes(), mirror),
                  lambda: _candidates(s, g, dragged, m_one, locked, mirror))
    active = g.active & cand

    def miss(pts: F64) -> float:
        """The dragged points' worst miss, in the drag's metric (metres)."""
        d = np.einsum("sab,sb->sa", metric[:n_drag], pts[:n_drag] - y_a[:n_drag])
        return float(np.linalg.norm(d, axis=1).max())

    def run(act: NDArray[np.bool_], iters: int) -> tuple[F64, int, F64]:
        return s._lsq(sel_a, y_a, w_a, prev, prev, locked | ~act, iters, s.drag_smooth, metric, chord=True)

    if active.any():
        r, its, pts = run(active, max_iter)
    else:
        r, its, pts = prev.copy(), 0, s._forward(prev)[sel_a]
    e = miss(pts)
    # 3. Few controls: add the candidate that explains most of the miss while the point misses.
    for _ in range(3):
        if e <= ADD_TOLERANCE_M:
            break
        best = _best_candidates(s, g, cand & ~active, sel_a, y_a, w_a, metric, pts, r, e)
        if not best:
            break
        tries = []
        for c in best:  # the two best by correlation, each tried: the better fit joins
            trial = active.copy()
            trial[c] = True
            r2, its2, pts2 = run(trial, max(max_iter, 3))
            tries.append((miss(pts2), c, trial, r2, its2, pts2))
        e2, c, trial, r2, its2, pts2 = min(tries, key=lambda x: x[0])
        if e2 < e * (1.0 - ADD_MIN_GAIN) and e - e2 > 1e-5:
            active, r, its, pts, e = trial, r2, its + its2, pts2, e2
            g.refused.pop(c, None)
        else:
            g.refused[c] = e
    # 4. Still short with candidates left: the greedy choice may have taken a road that ends early. Try
    #    every candidate at once; if that gets much nearer, keep only the controls it really moved.
    if e > ADD_TOLERANCE_M and (cand & ~active).any() and not _refused(g.all_refused, e):
        r2, its2, pts2 = run(cand, max(max_iter, 4))
        e2 = miss(pts2)
        if e2 < 0.5 * e and e - e2 > 0.05e-3:
            kept = cand & ((np.abs(r2 - prev) > 0.005 * SPAN) | active)
            r3, its3, pts3 = run(kept, max(max_iter, 4))
            e3 = miss(pts3)
            if e3 <= e2 + 0.02e-3:
                active, r, its, pts, e = kept, r3, its + its2 + its3, pts3, e3
            else:
                active, r, its, pts, e = cand.copy(), r2, its + its2, pts2, e2
            g.all_refused = 0.0
        else:
            g.all_refused = e
    g.active = active | g.active
    if max_iter > 2:
        # Letting go ends the gesture: the next drag, even of the same point from the same state, chooses its
        # controls afresh (it keeps only the anchor's points and Jacobian).
        s._gesture = Gesture(start.tobytes(), g.points, g.jac, np.zeros(N_CONTROLS, dtype=bool),
                             np.zeros(N_CONTROLS, dtype=bool))
    res = np.linalg.norm(pts - y_a, axis=1)
    used = tuple(NAMES[c] for c in np.flatnonzero(active))
    return Solution(r, tuple(s.ids[i] for i in sel_a), y_a, pts, res, "lsq", its, s.mouth_width, used)


def _gesture(s: Solver, start: F64, dragged: I64) -> Gesture:
    """The gesture of this anchor state and these dragged points, new when either changed."""
    key = start.tobytes() + np.sort(dragged).tobytes()
    g = s._gesture
    if g is None or g.key != key:
        if g is not None and g.key[:start.nbytes] == start.tobytes():
            pts, jac = g.points, g.jac
        else:
            pts, jac = s._linearise(start)
        g = Gesture(key, pts, jac, np.zeros(N_CONTROLS, dtype=bool), np.zeros(N_CONTROLS, dtype=bool))
        s._gesture = g
    return g


def _refused(at: float, e: float) -> bool:
    """Whether a try refused at a miss of ``at`` should not be made again at a miss of ``e`` (only once the
    miss has grown by half, and by 0.05 mm)."""
    return bool(at) and e < max(1.5 * at, at + 0.05e-3)


def riding_along(s: Solver, g: Gesture, dragged: I64) -> NDArray[np.bool_]:
    """(k,) the feature points that must move with the dragged ones because they ride the same rigid part:
    for each rigid control whose column at a dragged point is at least twice its largest muscle column
    (the chin and the jaw, a lid, a pupil), the points that control moves by at least a tenth as much.
    The far-point hold spares them (the mouth corners open with the chin)."""
    out = np.zeros(len(s.ids), dtype=bool)
    size = np.linalg.norm(g.jac, axis=1) * SPAN  # (k, 39) metres per full range
    size[:, _HEAD_INDEX] = 0.0
    rigid = np.zeros(N_CONTROLS, dtype=bool)
    rigid[RIGID_INDEX] = True
    for i in dragged.tolist():
        muscle = float(np.where(rigid, 0.0, size[i]).max())
        for c in np.flatnonzero(rigid & (size[i] > 0.0) & (size[i] >= 2.0 * muscle)).tolist():
            out |= size[:, c] >= 0.1 * size[i, c]
    return out


def _candidates(s: Solver, g: Gesture, dragged: I64, metric: F64, locked: NDArray[np.bool_],
                mirror: bool) -> NDArray[np.bool_]:
    """(39,) the controls that may move for these dragged points (rule 1 of the module docstring)."""
    cols = np.einsum("ab,kbc->kac", metric, g.jac[dragged])  # (d, 3, 39)
    size = np.linalg.norm(cols, axis=1).max(axis=0) * SPAN  # metres per full range
    head = np.zeros(N_CONTROLS, dtype=bool)
    head[_HEAD_INDEX] = True
    body = np.where(head, 0.0, size)
    out = body >= CANDIDATE_FRACTION * body.max()
    out &= body > 0.0
    if not mirror:
        sides = set(point_sides(s)[dragged].tolist())
        cs = _CONTROL_SIDES
        if sides == {1}:
            out &= cs != -1
        elif sides == {-1}:
            out &= cs != 1
    out &= ~locked
    return np.asarray(out, dtype=bool)


def _best_candidates(s: Solver, g: Gesture, pool: NDArray[np.bool_], sel: I64, y: F64, w: F64, metric: F64,
                     pts: F64, r: F64, e: float, n: int = 2) -> list[int]:
    """The (up to ``n``) controls in ``pool`` whose columns best explain the weighted residual at ``pts``
    and can move that way inside their ranges, best first (none refused at a similar miss)."""
    scale = np.sqrt(w) / s.mouth_width
    res = (np.einsum("sab,sb->sa", metric, pts - y) * scale[:, None]).reshape(-1)
    js = (np.matmul(metric, g.jac[sel]) * scale[:, None, None]).reshape(-1, N_CONTROLS) * SPAN
    gains: list[tuple[float, int]] = []
    for c in np.flatnonzero(pool).tolist():
        if c in g.refused and _refused(g.refused[c], e):
            continue
        col = js[:, c]
        nn = float(col @ col)
        if nn <= 0.0:
            continue
        corr = float(col @ res)
        du = -corr / nn  # the change (in spans) that would cut the residual most
        u = r[c] / SPAN[c]
        if (du > 0 and u >= s.hi_u[c] - 1e-12) or (du < 0 and u <= s.lo_u[c] + 1e-12):
            continue
        gains.append((corr * corr / nn, c))
    return [c for gain, c in sorted(gains, reverse=True)[:n] if gain > 0.0]
