"""The least-squares solver: :class:`Solver` holds one face's feature-point forward model and its
Jacobian (the landmark rows of the sparse basis, the rigid chain on the feature points), solves bounded
least squares over all 39 controls by damped Gauss-Newton with a box QP per step, and runs point drags.
``method="paper"`` hands the same targets to the paper's rules (:mod:`.paper`)."""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import kinematics
from ..controls import HI, LO, N_CONTROLS, SPAN, clamp, indices
from ..deform import LINEAR_INDEX
from ..errors import MienError
from ..face import fdp_sort_key
from .common import F64, I64, METHODS, RIGID_INDEX, Solution, SolveError, mouth_width, numeric
from .paper import PaperTables
from .qp import box_qp

if TYPE_CHECKING:
    from ..face import Face
    from .drag import Gesture

__all__ = ["Solver", "solve_points", "solver_for"]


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
    drag_smooth : the same weight for :meth:`drag`, inside its active set (the few controls a drag lets
        move, which is what keeps it local): small, it only picks the least change among equal fits.
    hold_weight : how much a held point counts in a drag against the dragged point's 1; ``hold_radius``
        (mouth widths): held points nearer the dragged one count less (weight ~ distance²)
    """

    def __init__(self, face: Face, *, smooth: float = 2e-3, drag_smooth: float = 0.01, hold_weight: float = 1e-3,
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
        self.mouth_width = mouth_width(face)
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
        self._paper = PaperTables(self)
        self._anchor: tuple[bytes, F64] = (b"", self.rest)
        self._gesture: Gesture | None = None
        self._rigid_cache: tuple[bytes, tuple[F64, F64, F64]] = (b"", (self.rest, self.rest, self.basis))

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
        jac[:, :, LINEAR_INDEX] = np.matmul(a, self.basis)
        return f, jac

    def _rigid_map(self, r: F64) -> tuple[F64, F64, F64]:
        """The rigid map at r's rigid controls, p = A q + t per point, and the muscle columns A @ basis:
        (A (k, 3, 3), t (k, 3), AB (k, 3, 26)); kept for the last rigid state asked (a drag that moves only
        muscles asks for the same one at every step)."""
        key = r[RIGID_INDEX].tobytes()
        if self._rigid_cache[0] != key:
            _, a, t = self._affine(r)
            self._rigid_cache = (key, (a, t, np.matmul(a, self.basis)))
        return self._rigid_cache[1]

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
                v = np.asarray(value, dtype=np.float64) if numeric(value) else np.zeros(0)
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
             max_iter: int = 2, view: ArrayLike | None = None, pins: Iterable[str] = (),
             mirror: bool = False) -> Solution:
        """One step of a point drag: the points in ``moved`` go to their new positions, every other
        feature point (``hold=True``; or only the ids in ``hold``) is held where ``anchor`` puts it, and
        only the few controls that move the dragged point change (:mod:`facecore.solve.drag`).

        Parameters
        ----------
        previous : (39,) the face state before this step: the solve starts there and stays close to it
        moved : ``{fdp: (3,) position}`` of the dragged point(s)
        anchor : (39,) the state whose feature points are held (default ``previous``). Pass the state at
            the start of the gesture, so the held points do not creep over the many steps of one drag and
            the controls the gesture chose stay chosen.
        max_iter : Gauss-Newton steps; a drag moves a little at a time, so two are plenty (a few more when
            the mouse is let go, to settle on the last target)
        view : (3,) the camera's viewing direction: a point dragged on the screen is asked to follow the
            mouse across the screen, its depth left to the muscles (:meth:`solve`'s ``view``)
        pins : feature points held strongly where ``anchor`` puts them (the others in ``hold`` softly)
        mirror : drag the matching point on the other side too, by the mirrored displacement; one-sided
            controls of the other side may then move
        """
        if method == "lsq":
            from .drag import drag

            return drag(self, previous, moved, hold=hold, anchor=anchor, lock=lock, max_iter=max_iter,
                        view=view, pins=pins, mirror=mirror)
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
        return self.solve(targets, previous=prev, method=method, lock=lock, max_iter=max_iter)

    def _lsq(self, sel: I64, y: F64, w: F64, prev: F64, x0: F64, locked: NDArray[np.bool_], max_iter: int,
             smooth: float, metric: F64 | None = None, chord: bool = False) -> tuple[F64, int, F64]:
        """Damped Gauss-Newton in span-scaled controls u = r / span, each step a box QP (:func:`box_qp`).

        Cost: sum_j w_j |M_j (f_j(r) - y_j)|² / mw² + smooth² sum_c (s_c (u_c - u_prev_c))², s the
        regulariser's per-control scale; M_j (s, 3, 3) an optional metric per target (default I);
        locked controls have lo = hi. ``chord``: keep the first Jacobian for every step (a drag's steps
        are small; each Jacobian through the rigid chain costs more than the rest of a step).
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

        # With every rigid control held, the rigid map is one fixed p = A q + t per point and the problem
        # is linear in the contractions: the points and the Jacobian come from it without the chain.
        fixed = None if (~locked[self.rigid_active]).any() else self._rigid_map(u_prev * SPAN)

        if fixed is not None:
            # p = A (rest + B c) + t on the selected points: a constant and one (3s, 26) matrix
            a_sel = fixed[0][sel]
            base = np.einsum("sab,sb->sa", a_sel, self.rest[sel]) + fixed[1][sel]
            lin = (fixed[2][sel] * SPAN[LINEAR_INDEX]).reshape(-1, len(LINEAR_INDEX))

        def forward(uu: F64) -> F64:
            if fixed is None:
                return self._forward(uu * SPAN)[sel]
            out: F64 = base + (lin @ uu[LINEAR_INDEX]).reshape(-1, 3)
            return out

        def cost_of(uu: F64) -> tuple[float, F64, F64]:
            """Cost, scaled residual (3s,) and the points (s, 3) at uu."""
            fs = forward(uu)
            res = residual(fs)
            return float(res @ res + np.sum(mu2 * (uu - u_prev) ** 2)), res, fs

        def jacobian(uu: F64) -> tuple[F64, F64]:
            """The scaled Jacobian in u (3s, 39) at uu, and the points there (s, 3)."""
            if fixed is None:
                f, jac = self._linearise(uu * SPAN)
                js = jac[sel]
                fs = f[sel]
            else:
                js = np.zeros((len(sel), 3, N_CONTROLS))
                js[:, :, LINEAR_INDEX] = fixed[2][sel]
                fs = forward(uu)
            if metric is not None:
                js = np.matmul(metric, js)  # (einsum is 3x slower on these stacks)
            out: F64 = (js * (SPAN[None, None, :] * scale)).reshape(-1, N_CONTROLS)
            return out, fs

        # A trial point costs one forward pass; the Jacobian is taken only where a step starts.
        jac, pts = jacobian(u)
        res = residual(pts)
        cost = float(res @ res + np.sum(mu2 * (u - u_prev) ** 2))
        damp = 1e-6
        its = 0
        for its in range(1, max_iter + 1):  # noqa: B007 - the count is returned
            if its > 1 and not chord:
                jac, _ = jacobian(u)
            h0 = jac.T @ jac
            g0 = h0 @ u - jac.T @ res
            step = gain = 0.0
            while damp < 1e4:
                hd = h0.copy()
                hd.flat[::N_CONTROLS + 1] += mu2 + damp
                u_new, _ = box_qp(hd, g0 + mu2 * u_prev + damp * u, lo, hi, u)
                if float(np.max(np.abs(u_new - u))) < 1e-9:
                    break  # the model's best step is no step: converged (more damping cannot help)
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
