"""Inverse kinematics (SPEC.md section 5, step 2): the 39 controls from feature point targets.

Given a face and, for one instant, target positions for some of its MPEG-4 feature points (FDPs), find a
face state ``r`` (39,) whose forward kinematics (:func:`facecore.deform.deform`) puts the points there.
Two solvers share one forward model of the feature points and are compared on the same targets:

``"lsq"``
    One bounded least-squares problem over all 39 controls at once, each kept inside its range. The muscle
    and sphincter part is linear in the 26 contractions (the rows of the sparse basis at the landmark
    vertices); the rigid parts (jaw, lids, eyes, tongue, head) are linearised, so the whole is a damped
    Gauss-Newton (Levenberg-Marquardt) iteration whose every step is a small box-constrained quadratic
    program. A regulariser pulls toward the previous state, so a drag moves the face smoothly and controls
    the targets do not see stay where they were.
``"paper"``
    The paper's rules (section 2.3 step 2): the independent parts by inverting their own forward
    equations from the points they move; then, with the rigid parts undone, each point's remaining
    displacement is the muscles': a point in one muscle's zone inverts that muscle, a point in several
    splits its displacement over the two nearest muscles (eq. 3, lambda = 1), and a point under a sphincter
    and a linear muscle follows the direction rule.
    Choices the paper leaves open: the parts are solved head first (the skull and ear points only the head
    moves), then eyes, lids, jaw, tongue (SPEC lists eyes first; the head must be undone before the others
    can be read); each part's forward equation is inverted numerically, by a few damped Gauss-Newton steps
    on its own points, not in closed form; eq. 3's split is the least-squares fit of the point's
    displacement onto the two nearest muscles' fields at that point, and a muscle seen by several points
    takes their estimates averaged with weights proportional to its field strength squared.

Both report the residual per point (metres). Unreachable targets are not errors: the solvers get as close
as they can within the control ranges and say how close.

:class:`Solver` precomputes everything per face (the landmark rows of the basis, the per-landmark rig
weights), so one drag step with every point held but one is a few Gauss-Newton steps on arrays of a few
hundred numbers: well under the 2 ms a drag may take.

Shapes: k feature points, positions ``(k, 3) float64`` metres; a face state ``(39,) float64``.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kinematics
from .controls import HI, INDEX, LO, N_CONTROLS, SPAN, clamp, indices
from .deform import LINEAR_INDEX, LINEAR_NAMES
from .errors import MienError
from .face import fdp_sort_key

if TYPE_CHECKING:
    from .face import Face

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Method = Literal["lsq", "paper"]
Mode = Literal["position", "displacement"]

__all__ = ["METHODS", "Solution", "SolveError", "Solver", "box_qp", "random_states", "round_trip_errors",
           "solve_points", "solver_for"]

METHODS: tuple[str, ...] = ("lsq", "paper")

# The 13 controls that are not muscle/sphincter contractions: the rigid parts, linearised by the solver.
RIGID_INDEX: I64 = np.array(sorted(set(range(N_CONTROLS)) - set(LINEAR_INDEX.tolist())), dtype=np.int64)

# A muscle "covers" a point when one unit of contraction would move it more than this fraction of the mouth
# width: the zone edge, where the falloff has reached (almost) zero.
_ZONE_EPS = 1e-4


class SolveError(MienError, ValueError):
    """Bad solver input a user can cause: an unknown feature point, a target that is not three numbers."""


# ------------------------------------------------------------------------------------- a box-bounded QP


def box_qp(h: F64, g: F64, lo: F64, hi: F64, x0: F64, max_iter: int | None = None) -> tuple[F64, int]:
    """Minimise ``1/2 x'Hx - g'x`` subject to ``lo <= x <= hi``; H (n, n) symmetric positive definite.

    A primal active-set method started from ``x0`` (clipped): solve the free variables exactly, step back
    to the first bound crossed, and release a bound whose multiplier has the wrong sign. A variable with
    ``lo == hi`` is held. Finite (no cycling in practice for SPD H) and fast for the n = 39 of a face
    state: each step is one small dense solve. Returns (x, steps).
    """
    n = len(g)
    x = np.clip(x0, lo, hi).astype(np.float64)
    held = lo >= hi
    grad = h @ x - g
    at_lo = (x <= lo) & ((grad > 0) | held)
    at_hi = (x >= hi) & (grad < 0) & ~held
    bound = at_lo | at_hi | held
    limit = 4 * n + 10 if max_iter is None else max_iter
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


# --------------------------------------------------------------------------------------------- results


@dataclass
class Solution:
    """What a solve found.

    Attributes
    ----------
    state : (39,) float64, the solved face state, every control inside its range
    ids : the feature points that had targets, in the order of the arrays below
    targets : (k, 3) the target positions (metres)
    reached : (k, 3) where the solved state puts those points
    residual : (k,) ``|reached - targets|`` in metres: 0 where a target was reached
    method : "lsq" or "paper"
    iterations : Gauss-Newton steps (lsq) or passes (paper)
    mouth_width : the face's mouth width (8.3 to 8.4 at rest), the scale residuals are quoted against
    """

    state: F64
    ids: tuple[str, ...]
    targets: F64
    reached: F64
    residual: F64
    method: str
    iterations: int
    mouth_width: float

    @property
    def worst(self) -> float:
        """The largest residual (metres), 0 without targets."""
        return float(self.residual.max()) if self.residual.size else 0.0

    @property
    def worst_id(self) -> str | None:
        return self.ids[int(np.argmax(self.residual))] if self.residual.size else None

    @property
    def relative(self) -> F64:
        """(k,) residuals as fractions of the mouth width."""
        out: F64 = self.residual / self.mouth_width
        return out

    def residual_map(self) -> dict[str, float]:
        """``{fdp: residual in metres}``."""
        return {k: float(v) for k, v in zip(self.ids, self.residual, strict=True)}


# ----------------------------------------------------------------------------------------------- solver


class Solver:
    """Both inverse-kinematics solvers for one face, with everything that depends only on the face
    precomputed: the landmark rows of the linear basis (3k, 26), the per-landmark rig weights and the zone
    tables of the paper's rules.

    Parameters
    ----------
    face : the rigged face; its ``landmarks`` are the points targets may name
    smooth : weight of the pull toward the previous state in :meth:`solve`, in mouth widths of residual
        per control span. Small, so reachable targets are reached to well under 1 % of the mouth width;
        controls the targets do not determine at all still stay at their previous values.
    drag_smooth : the same weight for :meth:`drag`: larger, so one dragged point moves the few controls
        that move it most and leaves the rest of the face alone (a full span of a control costs as much as
        missing the target by ``drag_smooth`` mouth widths).
    """

    def __init__(self, face: Face, *, smooth: float = 2e-3, drag_smooth: float = 0.1, hold_weight: float = 0.1,
                 hold_radius: float = 0.3, reg_floor: float = 0.5) -> None:
        if not face.landmarks:
            raise SolveError(f"face {face.name!r} has no feature points to solve for")
        self.face = face
        self.smooth = float(smooth)
        self.drag_smooth = float(drag_smooth)
        self.hold_weight = float(hold_weight)
        self.hold_radius = float(hold_radius)
        self.depth_weight = 0.01
        self.ids: tuple[str, ...] = tuple(sorted(face.landmarks, key=fdp_sort_key))
        self.index: dict[str, int] = {k: i for i, k in enumerate(self.ids)}
        self.vertices: I64 = np.array([face.landmarks[k] for k in self.ids], dtype=np.int64)
        k = len(self.ids)
        # 1. The landmark rows of the sparse basis: (k, 3, 26), metres per unit contraction.
        rows = (3 * self.vertices[:, None] + np.arange(3)[None, :]).ravel()
        self.basis: F64 = np.asarray(face.basis[rows].toarray(), dtype=np.float64).reshape(k, 3, -1)
        self.rest: F64 = np.asarray(face.rest[self.vertices], dtype=np.float64)
        # The rigid parts on the feature points: the same chain deform runs on the whole mesh.
        self.kin = face.chain.subset(self.vertices)
        self.mouth_width = _mouth_width(face)
        # 2. Which rigid controls move any landmark: the others need no Jacobian column.
        self.rigid_active: I64 = np.array([c for c in RIGID_INDEX if self.kin.moved_by(int(c)).any()],
                                          dtype=np.int64)
        # 3. How much each control moves the face's feature points, at rest, in mouth widths per span: the
        #    regulariser weighs a change by the motion it causes (Marquardt's scaling), so a drag prefers
        #    the local muscles under the dragged point to head turns and other moves that shift everything.
        _, jac0 = self._linearise(np.zeros(N_CONTROLS))
        motion = np.linalg.norm(jac0.reshape(-1, N_CONTROLS), axis=0) * SPAN / self.mouth_width
        floor = reg_floor * float(np.median(motion[motion > 0])) if np.any(motion) else 1.0
        self.reg_scale: F64 = np.maximum(motion, floor)  # controls that move no point still stay put
        self.lo_u: F64 = LO / SPAN
        self.hi_u: F64 = HI / SPAN
        self._paper = _PaperTables(self)
        self._anchor: tuple[bytes, F64] = (b"", self.rest)

    # -- forward ---------------------------------------------------------------------------------------

    def points(self, r: ArrayLike | None = None) -> F64:
        """(k, 3) positions of all the face's feature points (order ``ids``) for the face state ``r``
        (default rest); the same as ``deform(face, r)[vertices]`` at a fraction of the cost."""
        rs = np.zeros(N_CONTROLS) if r is None else clamp(r)
        if rs.ndim != 1:
            raise SolveError(f"points takes one face state (39,), got {rs.shape}")
        return self._forward(rs)

    def point_map(self, r: ArrayLike | None = None) -> dict[str, F64]:
        """``{fdp: (3,) position}`` for the face state ``r`` (default rest)."""
        return dict(zip(self.ids, self.points(r), strict=True))

    def _forward(self, r: F64) -> F64:
        """(k, 3) feature points for one state r (39,) inside its ranges."""
        q = self.rest + self.basis @ r[LINEAR_INDEX]
        out: F64 = kinematics.apply(self.kin, q, r[None])[0]
        return out

    def _linearise(self, r: F64) -> tuple[F64, F64]:
        """Feature points f (k, 3) at state r (39,) and the Jacobian df/dr (k, 3, 39).

        The rigid map is p = A q + t per point for a fixed state (every vertex turns about fixed pivots by
        angles set by its own weights), so the muscle columns are exactly A @ B; the rigid columns come
        from the chain rule through the rigid parts (:func:`facecore.kinematics.jacobian`).
        """
        q = self.rest + self.basis @ r[LINEAR_INDEX]
        f, a, jac = kinematics.jacobian(self.kin, q, r)
        jac[:, :, LINEAR_INDEX] = np.einsum("kab,kbc->kac", a, self.basis)
        return f, jac

    def _affine(self, r: F64) -> tuple[F64, F64, F64]:
        """The rigid map at state r (39,) as p = A q + t per point: (q (k, 3), A (k, 3, 3), t (k, 3))."""
        q = self.rest + self.basis @ r[LINEAR_INDEX]
        p, a, _ = kinematics.jacobian(self.kin, q, r)
        return q, a, p - np.einsum("kab,kb->ka", a, q)

    # -- input ------------------------------------------------------------------------------------------

    def _targets(self, targets: Mapping[str, ArrayLike], mode: str) -> tuple[I64, F64]:
        """(ids (s,) into ``ids``, target positions (s, 3)) from ``{fdp: position or displacement}``."""
        if mode not in ("position", "displacement"):
            raise SolveError(f"mode must be 'position' or 'displacement', got {mode!r}")
        index = self.index
        try:
            sel = np.fromiter((index[k] for k in targets), dtype=np.int64, count=len(targets))
        except KeyError as e:
            raise SolveError(f"feature point {e.args[0]!r} is not on face {self.face.name!r} "
                             f"(it has {', '.join(self.ids)})") from None
        try:
            pos = np.array(list(targets.values()), dtype=np.float64).reshape(len(sel), 3)
            ok = bool(np.isfinite(pos).all())
        except (TypeError, ValueError):
            ok = False
        if not ok:
            for fdp, value in targets.items():  # the slow path only to name the culprit
                v = np.asarray(value, dtype=np.float64) if _numeric(value) else np.zeros(0)
                if v.shape != (3,) or not np.isfinite(v).all():
                    raise SolveError(f"target of feature point {fdp!r} must be three finite numbers, "
                                     f"got {value!r}")
        if len(np.unique(sel)) != len(sel):
            raise SolveError("a feature point has two targets")
        if mode == "displacement":
            pos = pos + self.rest[sel]
        return sel, pos

    # -- solving ----------------------------------------------------------------------------------------

    def solve(self, targets: Mapping[str, ArrayLike], *, previous: ArrayLike | None = None,
              method: str = "lsq", mode: str = "position", weights: Mapping[str, float] | None = None,
              lock: Iterable[str] = (), max_iter: int = 30, start: ArrayLike | None = None,
              smooth: float | None = None, view: ArrayLike | None = None,
              view_ids: Iterable[str] | None = None) -> Solution:
        """Solve the face state that puts the feature points at ``targets``.

        Parameters
        ----------
        targets : ``{fdp: (3,) position}`` (``mode="position"``) or displacement from rest
            (``mode="displacement"``), metres
        previous : (39,) the state to stay close to (default rest); controls no target sees keep its values
        method : "lsq" (bounded least squares over all controls) or "paper" (the paper's rules)
        weights : optional ``{fdp: weight}`` (default 1): how much each target counts (lsq)
        lock : names of controls held at their ``previous`` value
        max_iter : Gauss-Newton steps at most (lsq)
        start : (39,) where the iteration starts (default ``previous``); teach starts each key from the
            solution of the key before
        smooth : the pull toward ``previous`` (default the solver's ``smooth``)
        view : (3,) a viewing direction: for targets picked on a screen, which fix two coordinates and not
            the depth, the residual along it counts only ``depth_weight`` (lsq). ``residual`` still reports
            the full 3-D distance.
        view_ids : the targets ``view`` applies to (default all)
        """
        prev = np.zeros(N_CONTROLS) if previous is None else clamp(previous)
        if prev.ndim != 1:
            raise SolveError(f"previous must be one face state (39,), got {prev.shape}")
        sel, y = self._targets(targets, mode)
        locked = np.zeros(N_CONTROLS, dtype=bool)
        try:
            locked[indices(lock)] = True
        except MienError as e:
            raise SolveError(f"lock: {e}") from None
        if method == "lsq":
            w = np.ones(len(sel)) if not weights else np.array([float(weights.get(k, 1.0)) for k in targets])
            if not (np.isfinite(w).all() and (w >= 0).all()):
                raise SolveError("target weights must be finite and >= 0")
            x0 = prev if start is None else clamp(start)
            mu = self.smooth if smooth is None else float(smooth)
            metric = None
            if view is not None:
                v = np.asarray(view, dtype=np.float64).reshape(-1)
                if v.shape != (3,) or not np.isfinite(v).all() or not np.linalg.norm(v) > 0:
                    raise SolveError(f"view must be a non-zero 3-vector, got {view!r}")
                v = v / np.linalg.norm(v)
                # sqrt: the metric multiplies the residual, whose square the cost adds.
                squash = np.eye(3) - (1.0 - np.sqrt(self.depth_weight)) * np.outer(v, v)
                on = np.ones(len(sel), dtype=bool) if view_ids is None else np.isin(
                    np.array(list(targets)), list(view_ids))
                metric = np.where(on[:, None, None], squash, np.eye(3))
            r, its, reached = self._lsq(sel, y, w, prev, x0, locked, max_iter, mu, metric)
        elif method == "paper":
            r, its = self._paper.solve(sel, y, prev, locked)
            reached = self._forward(r)[sel]
        else:
            raise SolveError(f"unknown solver {method!r} (expected one of {', '.join(METHODS)})")
        res = np.linalg.norm(reached - y, axis=1)
        return Solution(r, tuple(self.ids[i] for i in sel), y, reached, res, method, its, self.mouth_width)

    def drag(self, previous: ArrayLike, moved: Mapping[str, ArrayLike], *, method: str = "lsq",
             hold: bool | Iterable[str] = True, anchor: ArrayLike | None = None, lock: Iterable[str] = (),
             max_iter: int = 2, view: ArrayLike | None = None) -> Solution:
        """One step of a point drag: the points in ``moved`` go to their new positions, every other
        feature point (``hold=True``; or only the ids in ``hold``) is held where ``anchor`` puts it.

        Parameters
        ----------
        previous : (39,) the face state before this step: the solve starts there and stays close to it
        moved : ``{fdp: (3,) position}`` of the dragged point(s)
        anchor : (39,) the state whose feature points are held (default ``previous``). Pass the state at
            the start of the gesture, so the held points do not creep over the many steps of one drag.
        max_iter : Gauss-Newton steps; a drag moves a little at a time, so two are plenty
        view : (3,) the camera's viewing direction: a point dragged on the screen is asked to follow the
            mouse across the screen, its depth left to the muscles (:meth:`solve`'s ``view``)
        """
        prev = clamp(previous)
        held = prev if anchor is None else clamp(anchor)
        # One gesture holds one anchor over many steps: keep its feature points.
        key = held.tobytes()
        if self._anchor[0] != key:
            self._anchor = (key, self.points(held))
        now = self._anchor[1]
        keep = self.ids if hold is True else () if hold is False else tuple(hold)
        targets: dict[str, ArrayLike] = {k: now[self.index[k]] for k in keep if k in self.index}
        targets.update(moved)
        # Held points near a dragged one are held less (weight ~ distance²): the skin there moves with it.
        near = np.array([self.index[k] for k in moved if k in self.index], dtype=np.int64)
        if near.size:
            gap = np.linalg.norm(self.rest[:, None, :] - self.rest[near][None, :, :], axis=2).min(axis=1)
            fall = np.minimum(1.0, (gap / (self.hold_radius * self.mouth_width)) ** 2) * self.hold_weight
        else:
            fall = np.full(len(self.ids), self.hold_weight)
        weights = {k: float(fall[self.index[k]]) for k in keep if k not in moved and k in self.index}
        return self.solve(targets, previous=prev, method=method, lock=lock, max_iter=max_iter,
                          smooth=self.drag_smooth, weights=weights, view=view, view_ids=list(moved))

    def _lsq(self, sel: I64, y: F64, w: F64, prev: F64, x0: F64, locked: NDArray[np.bool_], max_iter: int,
             smooth: float, metric: F64 | None = None) -> tuple[F64, int, F64]:
        """Damped Gauss-Newton in span-scaled controls u = r / span, each step a box QP (:func:`box_qp`).

        Cost: sum_j w_j |M_j (f_j(r) - y_j)|² / mw² + smooth² sum_c (s_c (u_c - u_prev_c))², s the
        regulariser's per-control scale; M_j (s, 3, 3) an optional metric per target (default I);
        locked controls have lo = hi.
        Returns (state (39,), steps, the selected points at the state (s, 3)).
        """
        lo, hi = self.lo_u.copy(), self.hi_u.copy()
        u_prev = prev / SPAN
        lo[locked] = hi[locked] = u_prev[locked]
        u = np.clip(x0 / SPAN, lo, hi)
        u[locked] = u_prev[locked]
        scale = (np.sqrt(w) / self.mouth_width)[:, None, None]  # residuals in mouth widths
        mu2 = smooth ** 2 * self.reg_scale ** 2  # (39,)

        def residual(fs: F64) -> F64:
            d = fs - y
            if metric is not None:
                d = np.einsum("sab,sb->sa", metric, d)
            out: F64 = (d * scale[:, :, 0]).reshape(-1)
            return out

        def cost_of(uu: F64) -> tuple[float, F64, F64]:
            """Cost, scaled residual (3s,) and the points (s, 3) at uu."""
            fs = self._forward(uu * SPAN)[sel]
            res = residual(fs)
            return float(res @ res + np.sum(mu2 * (uu - u_prev) ** 2)), res, fs

        def jacobian(uu: F64) -> tuple[F64, F64]:
            """The scaled Jacobian in u (3s, 39) at uu, and the points there (s, 3)."""
            f, jac = self._linearise(uu * SPAN)
            js = jac[sel]
            if metric is not None:
                js = np.einsum("sab,sbc->sac", metric, js)
            out: F64 = (js * (SPAN[None, None, :] * scale)).reshape(-1, N_CONTROLS)
            return out, f[sel]

        # A trial point costs one forward pass; the Jacobian is taken only where a step starts.
        jac, pts = jacobian(u)
        res = residual(pts)
        cost = float(res @ res + np.sum(mu2 * (u - u_prev) ** 2))
        damp = 1e-6
        its = 0
        for its in range(1, max_iter + 1):  # noqa: B007 - the count is returned
            if its > 1:
                jac, _ = jacobian(u)
            h0 = jac.T @ jac
            g0 = h0 @ u - jac.T @ res
            step = gain = 0.0
            while damp < 1e4:
                u_new, _ = box_qp(h0 + np.diag(mu2 + damp), g0 + mu2 * u_prev + damp * u, lo, hi, u)
                cost_new, res_new, pts_new = cost_of(u_new)
                if cost_new <= cost + 1e-15:
                    step = float(np.max(np.abs(u_new - u)))
                    gain = cost - cost_new
                    u, cost, res, pts = u_new, cost_new, res_new, pts_new
                    damp = max(damp * 0.1, 1e-9)
                    break
                damp *= 10.0
            # Stop when the step or the gain is negligible: 1e-6 of a span, 1e-9 of the cost.
            if step < 1e-6 or gain <= 1e-9 * max(cost, 1e-30):
                break
        r: F64 = np.clip(u * SPAN, LO, HI)
        return r, its, pts


def _numeric(value: object) -> bool:
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return True


def _mouth_width(face: Face) -> float:
    """8.3 to 8.4 at rest, else the rig's mouth width, else a quarter of the face height."""
    lm = face.landmarks
    if "8.3" in lm and "8.4" in lm:
        d = float(np.linalg.norm(face.rest[lm["8.3"]] - face.rest[lm["8.4"]]))
        if d > 0:
            return d
    if face.rig.jaw is not None and face.rig.jaw.mouth_width > 0:
        return float(face.rig.jaw.mouth_width)
    return max(face.height / 4.0, 1e-6)


# ------------------------------------------------------------------------------------- the paper's rules


class _PaperTables:
    """Per-face tables for the paper's solver: which rigid part moves which point, which muscles and
    sphincters cover it, and how near each muscle is."""

    def __init__(self, s: Solver) -> None:
        self.s = s
        kin = s.kin
        k = len(s.ids)
        eps = _ZONE_EPS * s.mouth_width
        strength = np.linalg.norm(s.basis, axis=1)  # (k, 26): metres per unit contraction
        self.strength = strength
        self.covers = strength > eps  # (k, 26)
        n_lin = len(MUSCLE_NAMES_LIN)
        self.muscle_cols = np.arange(n_lin)
        self.sphincter_cols = np.arange(n_lin, len(LINEAR_NAMES))
        # Distance from each point to each muscle's line segment, origin to insertion: "nearest" in eq. 3.
        self.dist = np.full((k, n_lin), np.inf)
        for j, name in enumerate(MUSCLE_NAMES_LIN):
            m = s.face.rig.muscles.get(name)
            if m is None:
                continue
            a, b = m.origin, m.insertion
            t = np.clip(((s.rest - a) @ (b - a)) / float((b - a) @ (b - a)), 0.0, 1.0)
            self.dist[:, j] = np.linalg.norm(s.rest - (a + t[:, None] * (b - a)), axis=1)
        self.sphincter_centre = np.zeros((len(self.sphincter_cols), 3))
        self.sphincter_frame = np.repeat(np.eye(3)[None], len(self.sphincter_cols), axis=0)
        for i, col in enumerate(self.sphincter_cols):
            sp = s.face.rig.sphincters.get(LINEAR_NAMES[col])
            if sp is not None:
                self.sphincter_centre[i] = sp.centre
                self.sphincter_frame[i] = np.asarray(sp.frame, dtype=np.float64)
        # The independent parts and the points each is inverted from (SPEC.md section 5 step 2).
        no_muscle = ~self.covers.any(axis=1)
        stages = {st.name: st for st in kin.stages}
        weight = {name: kin.weights(st) for name, st in stages.items()}  # (k,) per part
        rigid_w = np.zeros(k)
        for name, w in weight.items():
            if name != "head":
                rigid_w = np.maximum(rigid_w, np.abs(w))
        self.parts: list[tuple[str, I64, NDArray[np.bool_]]] = []
        if "head" in weight:
            # The head from the points nothing else moves (skull, ears, nose bridge, eye corners).
            pts = no_muscle & (rigid_w == 0) & (weight["head"] > 0.99)
            self.parts.append(("head", _idx(["head_pitch", "head_yaw", "head_roll"]), pts))
        for kind in ("eye", "eyelid"):
            for name, st in stages.items():
                if name.startswith(kind + "_"):
                    self.parts.append((kind if kind == "eye" else "lid", np.array(st.controls, dtype=np.int64),
                                       weight[name] > 0.5))
        if "jaw" in weight:
            self.parts.append(("jaw", _idx(["jaw_open", "jaw_thrust", "jaw_slide"]), weight["jaw"] > 0.5))
        if "tongue" in weight:
            self.parts.append(("tongue", np.array(stages["tongue"].controls, dtype=np.int64),
                               weight["tongue"] > 0.5))

    def solve(self, sel: I64, y: F64, prev: F64, locked: NDArray[np.bool_], passes: int = 1) -> tuple[F64, int]:
        s = self.s
        r = prev.copy()
        given = np.zeros(len(s.ids), dtype=bool)
        given[sel] = True
        tgt = np.zeros((len(s.ids), 3))
        tgt[sel] = y
        lin_seen = np.zeros(len(LINEAR_NAMES), dtype=bool)
        for _ in range(passes):
            # 1. Independent parts: invert each part's own forward equation from the points it moves
            #    (damped Gauss-Newton over that part's controls only, everything else as it stands),
            #    head first: its points must be undone before the eyes, lids, jaw and tongue can be read.
            for _name, ctrls, pts in self.parts:
                use = pts & given
                free = [int(c) for c in ctrls if not locked[c]]
                if not use.any() or not free:
                    continue
                lock = np.ones(N_CONTROLS, dtype=bool)
                lock[free] = False
                part_sel = np.flatnonzero(use)
                r, _, _ = s._lsq(part_sel, tgt[part_sel], np.ones(len(part_sel)), r, r, lock, 10, s.smooth)
            # 2. Undo the rigid parts at every given point: what is left is the muscles' displacement.
            c, seen = self._muscles(r, sel, y, locked)
            lin_seen |= seen
            r[LINEAR_INDEX] = np.where(seen, c, prev[LINEAR_INDEX])
        return clamp(r), passes

    def _muscles(self, r: F64, sel: I64, y: F64, locked: NDArray[np.bool_]) -> tuple[F64, NDArray[np.bool_]]:
        """The 26 contractions from the pre-rigid displacements of the given points, by the paper's rules.

        Returns (c (26,), seen (26,)): which contractions some point determined.
        """
        s = self.s
        _, a, t = s._affine(r)
        # The rigid map is p = A q + t per point: its inverse takes each target back before the rigid parts.
        pre = np.linalg.solve(a[sel], (y - t[sel])[..., None])[..., 0]
        dp = pre - s.rest[sel]  # (s, 3): each point's muscle displacement, ΔP of eq. 3
        n_lin = len(self.muscle_cols)
        num = np.zeros(len(LINEAR_NAMES))
        den = np.zeros(len(LINEAR_NAMES))
        deferred: list[tuple[int, int, F64]] = []  # (point, sphincter column, ΔP): wait for the muscles
        for row, j in enumerate(sel):
            d = dp[row]
            cov_m = np.flatnonzero(self.covers[j, :n_lin])
            cov_s = self.sphincter_cols[self.covers[j, n_lin:]]
            if cov_s.size:
                sc = int(cov_s[np.argmax(self.strength[j, cov_s])])
                # Toward or away in the sphincter's own plane: its pucker (forward) is neither.
                frame = self.sphincter_frame[sc - n_lin][:2]
                toward = float((frame @ d) @ (frame @ (self.sphincter_centre[sc - n_lin] - s.rest[j]))) > 0.0
                if cov_m.size == 0 or toward:
                    # Moving toward the sphincter (or under it alone): the linear muscles come from the
                    # other points first, the sphincter from what they leave.
                    deferred.append((row, sc, d))
                    continue
                # Moving away from it: only the linear muscles act on this point.
            if cov_m.size == 0:
                continue
            # Eq. 3: the two nearest muscles, the displacement split along their directions, lambda = 1.
            near = cov_m[np.argsort(self.dist[j, cov_m])[:2]]
            fields = s.basis[j][:, near]  # (3, 1 or 2): displacement per unit contraction
            sol, *_ = np.linalg.lstsq(fields, d, rcond=None)
            # Each estimate counts by the muscle's pull at the point, squared (its own least squares).
            for col, cval in zip(near, sol, strict=True):
                wt = float(self.strength[j, col] ** 2)
                num[col] += wt * float(cval)
                den[col] += wt
        seen = den > 0
        c = np.where(seen, num / np.where(seen, den, 1.0), 0.0)
        c = np.clip(c, LO[LINEAR_INDEX], HI[LINEAR_INDEX])
        lin_locked = locked[LINEAR_INDEX]
        c = np.where(lin_locked, r[LINEAR_INDEX], c)
        for row, sc, d in deferred:
            j = int(sel[row])
            rem = d - s.basis[j][:, :n_lin] @ c[:n_lin]
            fld = s.basis[j][:, sc]
            wt = float(fld @ fld)
            num[sc] += float(rem @ fld)
            den[sc] += wt
            seen[sc] = True
        for sc in self.sphincter_cols.tolist():
            if den[sc] > 0 and not lin_locked[sc]:
                c[sc] = float(np.clip(num[sc] / den[sc], LO[LINEAR_INDEX[sc]], HI[LINEAR_INDEX[sc]]))
        return c, seen


MUSCLE_NAMES_LIN: tuple[str, ...] = LINEAR_NAMES[:23]


def _idx(names: list[str]) -> I64:
    return np.array(indices(names), dtype=np.int64)


# ------------------------------------------------------------------------------------------ conveniences

_SOLVERS: weakref.WeakKeyDictionary[Face, Solver] = weakref.WeakKeyDictionary()


def solver_for(face: Face) -> Solver:
    """The :class:`Solver` of ``face``, built once and cached for as long as the face lives."""
    s = _SOLVERS.get(face)
    if s is None:
        s = Solver(face)
        _SOLVERS[face] = s
    return s


def solve_points(face: Face, targets: Mapping[str, ArrayLike], *, method: str = "lsq", mode: str = "position",
                 previous: ArrayLike | None = None) -> Solution:
    """One solve on ``face`` with its cached :class:`Solver`; see :meth:`Solver.solve`."""
    return solver_for(face).solve(targets, method=method, mode=mode, previous=previous)


# ----------------------------------------------------------------------------------- round-trip checks

ROUND_TRIP_RIGID: tuple[str, ...] = ("eyelid_l", "eyelid_r", "eye_pitch_l", "eye_pitch_r", "eye_yaw_l",
                                     "eye_yaw_r", "jaw_open", "jaw_thrust", "jaw_slide")


def random_states(n: int, seed: int = 0) -> F64:
    """(n, 39) random reachable face states for round trips: each of the 26 muscles and sphincters on with
    probability 1/2 at a uniform contraction in its range, jaw (open, thrust, slide), lids and eyes uniform
    in their ranges; tongue and head at rest."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n, N_CONTROLS))
    for r in out:
        on = rng.uniform(size=len(LINEAR_INDEX)) < 0.5
        r[LINEAR_INDEX] = rng.uniform(0.0, 1.0, len(LINEAR_INDEX)) * HI[LINEAR_INDEX] * on
        for name in ROUND_TRIP_RIGID:
            i = INDEX[name]
            r[i] = rng.uniform(LO[i], HI[i])
    return out


def round_trip_errors(solver: Solver, states: ArrayLike, method: str = "lsq") -> F64:
    """Forward each state (n, 39) to all the feature points, solve back from rest, and return the feature
    point errors (n, k) as fractions of the mouth width."""
    rs = clamp(states)
    out = np.zeros((len(rs), len(solver.ids)))
    for i, r in enumerate(np.atleast_2d(rs)):
        out[i] = solver.solve(solver.point_map(r), method=method).relative
    return out
