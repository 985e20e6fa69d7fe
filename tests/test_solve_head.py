"""The issue's required figures on the built-in head: the paper's yawn taught from feature points, 200
random round trips, and drags (the same numbers ``mien bench`` reports; the drag-step time is a bench row,
``solve drag step lsq median``, not a test: a stopwatch in a test fails at random on a loaded machine)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.benchmarks.solve import random_states, round_trip_errors
from facecore.face import Face
from facecore.solve import Solver
from facecore.teach import spec_from_states, teach

YAWN_T = [0.75, 1.25, 1.5, 2.25, 2.5]
YAWN_JAW = [0.4, 0.8, 0.95, 1.0, 0.0]
YAWN_LID = [0.0, 1.0, 1.0, 1.0, 0.0]


@pytest.fixture(scope="module")
def head() -> Face:
    face: Face = fc.default_face()
    return face


@pytest.fixture(scope="module")
def solver(head: Face) -> Solver:
    return Solver(head)


def test_head_points_match_deform(head: Face, solver: Solver) -> None:
    rng = np.random.default_rng(11)
    for _ in range(2):
        r = rng.uniform(fc.LO, fc.HI)
        np.testing.assert_allclose(solver.points(r), fc.deform(head, r)[solver.vertices], atol=1e-12)


@pytest.mark.parametrize("method", ["lsq", "paper"])
def test_yawn_taught_from_points_on_the_built_in_head(head: Face, solver: Solver, method: str) -> None:
    keys = np.array([fc.from_mapping({"jaw_open": j, "eyelid_l": e, "eyelid_r": e})
                     for j, e in zip(YAWN_JAW, YAWN_LID, strict=True)])
    spec = spec_from_states(head, YAWN_T, keys, name="yawn")
    res = teach(head, spec, method, fps=30, solver_obj=solver)
    for name, want in (("jaw_open", YAWN_JAW), ("eyelid_l", YAWN_LID), ("eyelid_r", YAWN_LID)):
        np.testing.assert_allclose(res.key_states[:, fc.INDEX[name]], want, atol=0.02, err_msg=name)
    assert res.worst < 0.01 * solver.mouth_width
    assert res.unit.start == 0.75 and res.unit.end == 2.5


def test_round_trips_200_states(solver: Solver) -> None:
    states = random_states(200, seed=5)
    lsq = round_trip_errors(solver, states, "lsq")
    assert np.median(lsq) <= 0.01, "least-squares median feature point error over 1 % of mouth width"
    assert np.percentile(lsq, 95) <= 0.03, "least-squares 95th percentile over 3 % of mouth width"
    # The paper's rules, beside it (bench: "solve round trip paper ..."): worse, as expected of rules that
    # take the independent parts first, but not wildly so. A loose guard against regressions only.
    paper = round_trip_errors(solver, states[:60], "paper")
    assert np.median(paper) <= 0.02 and np.percentile(paper, 95) <= 0.15


@pytest.mark.parametrize(("fdp", "move", "muscle", "still"), [
    ("8.3", (0.003, 0.003, 0.0), "zygomatic_major_l", ("8.4", "2.5", "4.1", "4.2", "3.5", "3.6", "9.3", "11.1")),
    ("4.1", (0.0, 0.004, 0.0), "frontalis_inner_l", ("4.2", "8.3", "8.4", "2.1", "3.5", "11.1")),
    ("3.1", (0.0, -0.004, 0.0), "eyelid_l", ("3.2", "4.1", "8.3", "2.1", "3.5", "11.1")),
])
def test_drag_on_the_head_follows_the_mouse_and_is_local(solver: Solver, fdp: str, move: tuple[float, ...],
                                                          muscle: str, still: tuple[str, ...]) -> None:
    """A screen-space drag (view along -z): the point follows across the screen, the rest stays."""
    state = fc.zeros()
    start = solver.point_map(state)
    goal = start[fdp] + np.array(move)
    for k in range(1, 11):
        target = start[fdp] + (goal - start[fdp]) * k / 10
        state = solver.drag(state, {fdp: target}, anchor=fc.zeros(), view=(0.0, 0.0, 1.0)).state
    now = solver.point_map(state)
    across = np.linalg.norm((now[fdp] - goal)[:2])
    assert across < 0.15 * np.linalg.norm(goal - start[fdp]), f"{fdp} {across * 1e3:.2f} mm short"
    assert state[fc.INDEX[muscle]] > 0.01
    moved = np.linalg.norm(now[fdp] - start[fdp])
    for other in still:
        assert np.linalg.norm(now[other] - start[other]) < 0.1 * moved, other


def test_paper_point_in_one_muscle_zone_inverts_that_muscle(head: Face, solver: Solver) -> None:
    """SPEC section 5 step 2, the single-zone rule, on points whose only mover is found from the basis
    itself (not the solver's tables): one linear control (muscle or sphincter) reaches them and no rigid
    part but the head moves them. (The cheek point 5.1 used to be such a point; since the cheek raiser lifts the cheek,
    as AU 6 does, two muscles reach it, and the head's single-mover points are its sphincters'.)"""
    from facecore.deform import LINEAR_INDEX

    # the head turns every point; jaw, lids, eyes and tongue are the rigid parts that compete locally
    rigid = np.any([solver.kin.moved_by(int(c)) for c in range(fc.N_CONTROLS)
                    if not fc.NAMES[c].startswith("head_")], axis=0)
    found = []
    for fdp in solver.ids:
        v = head.landmarks[fdp]
        rows = head.basis[3 * v:3 * v + 3].toarray()
        movers = [fc.NAMES[LINEAR_INDEX[k]] for k in range(rows.shape[1]) if np.abs(rows[:, k]).max() > 1e-9]
        if len(movers) == 1 and not rigid[solver.index[fdp]]:
            found.append((fdp, movers[0]))
    assert found, "no feature point is reached by a single control"
    for fdp, mover in found:
        value = 0.5 * fc.HI[fc.INDEX[mover]]
        r = fc.from_mapping({mover: value})
        sol = solver.solve({fdp: solver.point_map(r)[fdp]}, method="paper")
        assert sol.state[fc.INDEX[mover]] == pytest.approx(value, abs=1e-6), (fdp, mover)
        assert sol.worst < 1e-6, (fdp, mover)
