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
hundred numbers (``mien bench`` times it against its 2 ms target).

The package, one job a module: :mod:`.common` (the error, :class:`Solution`, the mouth width),
:mod:`.qp` (the box-bounded QP), :mod:`.lsq` (:class:`Solver`: the feature points' forward model, bounded
least squares, drags), :mod:`.paper` (the paper's rules, which :class:`Solver` runs for ``method="paper"``).

Shapes: k feature points, positions ``(k, 3) float64`` metres; a face state ``(39,) float64``.
"""

from __future__ import annotations

from .common import METHODS, RIGID_INDEX, Method, Mode, Solution, SolveError
from .lsq import Solver, solve_points, solver_for
from .qp import box_qp

__all__ = ["METHODS", "RIGID_INDEX", "Method", "Mode", "Solution", "SolveError", "Solver", "box_qp",
           "solve_points", "solver_for"]
