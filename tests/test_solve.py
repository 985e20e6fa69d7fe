"""Inverse kinematics (facecore.solve): the feature point forward model, its Jacobian, the box QP, and both
solvers on the synthetic face (fast); the built-in head figures are in test_solve_head.py."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.deform import LINEAR_INDEX
from facecore.face import Face
from facecore.solve import SolveError, Solver, box_qp, solver_for

RIGID = ["eyelid_l", "eyelid_r", "eye_pitch_l", "eye_pitch_r", "eye_yaw_l", "eye_yaw_r", "jaw_open", "jaw_thrust",
         "jaw_slide"]


def random_state(rng: np.random.Generator, head: bool = False) -> np.ndarray:
    """A reachable state: about half the muscles and sphincters on, jaw, lids and eyes anywhere in range."""
    r = np.zeros(39)
    on = rng.uniform(size=len(LINEAR_INDEX)) < 0.5
    r[LINEAR_INDEX] = rng.uniform(0, 1, len(LINEAR_INDEX)) * fc.HI[LINEAR_INDEX] * on
    names = RIGID + (["head_pitch", "head_yaw", "head_roll", "tongue_raise"] if head else [])
    for n in names:
        i = fc.INDEX[n]
        r[i] = rng.uniform(fc.LO[i], fc.HI[i])
    return r


@pytest.fixture(scope="module")
def solver(synth: Face) -> Solver:
    return Solver(synth)


@pytest.fixture(scope="module")
def tongue_face(synth: Face) -> Face:
    """The synthetic face with a feature point on the tongue tip (6.1): exercises the tongue's chain."""
    tongue = np.flatnonzero(synth.rig.tongue.weights > 0.9)
    tip = int(tongue[np.argmax(synth.rest[tongue, 2])])
    return Face(synth.rest, synth.faces, synth.rig, {**synth.landmarks, "6.1": tip}, synth.labels, "tongue")


# ------------------------------------------------------------------------------------------ forward model


def test_points_match_deform_at_the_landmarks(synth: Face, solver: Solver, tongue_face: Face) -> None:
    rng = np.random.default_rng(3)
    ts = Solver(tongue_face)
    for _ in range(5):
        r = random_state(rng, head=True)
        full = fc.deform(synth, r)
        np.testing.assert_allclose(solver.points(r), full[solver.vertices], atol=1e-12)
        np.testing.assert_allclose(ts.points(r), full[ts.vertices], atol=1e-12)
    assert set(solver.point_map()) == set(synth.landmarks)


def test_jacobian_matches_finite_differences(tongue_face: Face) -> None:
    s = Solver(tongue_face)
    rng = np.random.default_rng(4)
    r = random_state(rng, head=True) * 0.6
    f0, jac = s._linearise(r)
    for c in range(39):
        h = 1e-6 * fc.SPAN[c]
        r2 = r.copy()
        r2[c] += h
        fd = (s.points(r2) - f0) / h
        scale = max(np.abs(jac[:, :, c]).max(), 1e-6)
        assert np.abs(fd - jac[:, :, c]).max() < 1e-4 * scale + 1e-9, fc.NAMES[c]
    # The tongue tip really is moved by the jaw through the tongue's moving root.
    assert np.abs(jac[s.index["6.1"], :, fc.INDEX["tongue_raise"]]).max() > 1e-4


# --------------------------------------------------------------------------------------------- box QP


def test_box_qp_satisfies_kkt_and_matches_scipy() -> None:
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.normal(size=(30, 12))
        b = rng.normal(size=30) * 3
        lo = -rng.uniform(0, 1, 12)
        hi = rng.uniform(0, 1, 12)
        hi[0] = lo[0]  # one variable held
        h, g = a.T @ a + 1e-9 * np.eye(12), a.T @ b
        x, _ = box_qp(h, g, lo, hi, np.zeros(12))
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        grad = h @ x - g
        inner = (x > lo + 1e-9) & (x < hi - 1e-9)
        assert np.abs(grad[inner]).max(initial=0.0) < 1e-8
        assert np.all(grad[(x <= lo + 1e-12) & (lo < hi)] >= -1e-8)
        assert np.all(grad[(x >= hi - 1e-12) & (lo < hi)] <= 1e-8)
        ref = lsq_linear(a[:, 1:], b - a[:, 0] * lo[0], bounds=(lo[1:], hi[1:]), tol=1e-12).x
        np.testing.assert_allclose(x[1:], ref, atol=1e-6)


# ------------------------------------------------------------------------------------ least squares


def test_lsq_round_trip_on_the_synthetic_face(solver: Solver) -> None:
    rng = np.random.default_rng(6)
    errs = []
    for _ in range(25):
        r = random_state(rng)
        sol = solver.solve(solver.point_map(r))
        assert np.all(sol.state >= fc.LO) and np.all(sol.state <= fc.HI)
        np.testing.assert_allclose(sol.reached, solver.points(sol.state)[[solver.index[i] for i in sol.ids]])
        errs.append(sol.relative)
    e = np.concatenate(errs)
    assert np.median(e) <= 0.01 and np.percentile(e, 95) <= 0.03


def test_independent_parts_are_recovered_exactly_by_both_solvers(solver: Solver) -> None:
    r = fc.from_mapping({"jaw_open": 0.7, "eyelid_l": 0.9, "eyelid_r": 0.3, "eye_pitch_l": 12.0,
                         "eye_yaw_r": -20.0, "jaw_slide": 0.05})
    for method in ("lsq", "paper"):
        sol = solver.solve(solver.point_map(r), method=method)
        for n in ("jaw_open", "eyelid_l", "eyelid_r"):
            assert abs(sol.state[fc.INDEX[n]] - r[fc.INDEX[n]]) < 0.01, (method, n)
        for n in ("eye_pitch_l", "eye_yaw_r"):
            assert abs(sol.state[fc.INDEX[n]] - r[fc.INDEX[n]]) < 0.5, (method, n)
        assert sol.worst < 0.005 * solver.mouth_width, method


def test_displacement_mode_equals_position_mode(solver: Solver) -> None:
    r = fc.from_mapping({"zygomatic_major_l": 0.2, "jaw_open": 0.3})
    pos = solver.point_map(r)
    disp = {k: v - solver.rest[solver.index[k]] for k, v in pos.items()}
    a = solver.solve(pos)
    b = solver.solve(disp, mode="displacement")
    np.testing.assert_allclose(a.state, b.state, atol=1e-9)
    np.testing.assert_allclose(a.targets, b.targets, atol=1e-15)


def test_unreachable_targets_are_solved_as_close_as_possible(solver: Solver) -> None:
    far = solver.rest[solver.index["8.3"]] + np.array([0.0, 0.5, 0.0])  # half a metre up
    for method in ("lsq", "paper"):
        sol = solver.solve({"8.3": far}, method=method)
        assert sol.worst > 0.3 and sol.worst_id == "8.3"
        assert np.all(sol.state >= fc.LO) and np.all(sol.state <= fc.HI)
        assert sol.residual_map()["8.3"] == pytest.approx(np.linalg.norm(sol.reached[0] - far))


def test_unseen_and_locked_controls_keep_the_previous_state(solver: Solver) -> None:
    prev = fc.from_mapping({"tongue_raise": 0.5, "jaw_open": 0.2})
    target = solver.point_map(fc.from_mapping({"tongue_raise": 0.5, "jaw_open": 0.6}))
    sol = solver.solve(target, previous=prev)
    assert sol.state[fc.INDEX["tongue_raise"]] == pytest.approx(0.5, abs=1e-9)  # no point sees the tongue
    assert sol.state[fc.INDEX["jaw_open"]] == pytest.approx(0.6, abs=0.01)
    held = solver.solve(target, previous=prev, lock=["jaw_open"])
    assert held.state[fc.INDEX["jaw_open"]] == pytest.approx(0.2, abs=1e-12)
    assert held.worst > sol.worst


def test_bad_input_is_a_one_line_error(solver: Solver) -> None:
    with pytest.raises(SolveError, match="feature point '12.1'"):
        solver.solve({"12.1": [0, 0, 0]})
    with pytest.raises(SolveError, match="three finite numbers"):
        solver.solve({"8.3": [0, 0]})
    with pytest.raises(SolveError, match="unknown solver"):
        solver.solve({"8.3": [0, 0, 0]}, method="magic")
    with pytest.raises(SolveError, match="mode"):
        solver.solve({"8.3": [0, 0, 0]}, mode="relative")
    with pytest.raises(SolveError, match="lock"):
        solver.solve({"8.3": [0, 0, 0]}, lock=["jaw_opne"])
    with pytest.raises(SolveError, match="no feature points"):
        Solver(Face(solver.face.rest, solver.face.faces, solver.face.rig, {}, solver.face.labels))


# ------------------------------------------------------------------------------------------------ drag


def test_drag_holds_the_rest_and_never_uses_the_other_side(solver: Solver) -> None:
    # The synthetic face's lip muscles have wide zones that reach the brows and the other corner: a drag
    # (issue 17: far points stay put) moves the corner only as far as that allows, with the left side's
    # controls only.
    state = fc.zeros()
    start = solver.point_map(state)
    goal = start["8.3"] + np.array([0.004, 0.004, 0.0])
    for k in range(1, 11):
        sol = solver.drag(state, {"8.3": start["8.3"] + (goal - start["8.3"]) * k / 10}, anchor=fc.zeros())
        state = sol.state
    now = solver.point_map(state)
    assert np.linalg.norm(now["8.3"] - goal) <= np.linalg.norm(goal - start["8.3"]) + 1e-9
    for name in fc.NAMES:
        if name.endswith("_r") or name.startswith("head_"):
            assert state[fc.INDEX[name]] == 0.0, name
    for fdp in ("4.1", "4.2", "4.5", "4.6", "8.4"):
        assert np.linalg.norm(now[fdp] - start[fdp]) < 0.5e-3, fdp


def test_drag_in_screen_space_leaves_depth_to_the_muscles(solver: Solver) -> None:
    start = solver.point_map()
    goal = start["4.5"] + np.array([0.0, 0.003, 0.0])  # outer brow up 3 mm on the screen
    plain = solver.drag(fc.zeros(), {"4.5": goal}, max_iter=10)
    screen = solver.drag(fc.zeros(), {"4.5": goal}, max_iter=10, view=(0.0, 0.0, -1.0))
    across = [np.linalg.norm((s.reached[s.ids.index("4.5")] - goal)[:2]) for s in (plain, screen)]
    assert across[1] < across[0]
    assert screen.state[fc.INDEX["frontalis_outer_l"]] > plain.state[fc.INDEX["frontalis_outer_l"]]
    with pytest.raises(SolveError, match="view"):
        solver.drag(fc.zeros(), {"4.5": goal}, view=(0.0, 0.0, 0.0))


def test_repeated_drag_steps_open_the_jaw_and_both_solvers_report_residuals(solver: Solver) -> None:
    # (How fast a drag step is, is the bench's "solve drag step" rows, not a test's.)
    state = fc.from_mapping({"jaw_open": 0.3, "zygomatic_major_l": 0.1})
    target = solver.point_map(state)["2.1"] + np.array([0.0, -0.001, 0.0])
    for _ in range(16):
        sol = solver.drag(state, {"2.1": target})
    assert sol.state[fc.INDEX["jaw_open"]] > 0.3
    paper = solver.drag(state, {"2.1": target}, method="paper")
    assert paper.residual.shape == (len(solver.ids),) and paper.method == "paper"


def test_solver_for_caches_per_face(synth: Face) -> None:
    assert solver_for(synth) is solver_for(synth)
    assert fc.solve_points(synth, {"2.1": synth.rest[synth.landmarks["2.1"]]}).worst < 1e-9


# --------------------------------------------------------------------------------------- paper's rules


def test_paper_sphincter_rule_by_direction(solver: Solver) -> None:
    # Pursing pulls the lip points toward the mouth's centre: the sphincter is solved from what the linear
    # muscles (found from the other points) leave.
    # (Without the jaw's points: the jaw is an independent part, solved first, and would take the lower
    # lip's forward pucker for a thrust.)
    r = fc.from_mapping({"orbicularis_oris": 0.6})
    pts = {k: v for k, v in solver.point_map(r).items() if k not in ("2.1", "2.3")}
    sol = solver.solve(pts, method="paper")
    assert sol.state[fc.INDEX["orbicularis_oris"]] == pytest.approx(0.6, abs=0.03)
    # A pull away from the mouth's centre is a linear muscle's only: the sphincter stays at rest.
    r = fc.from_mapping({"risorius_l": 0.2, "risorius_r": 0.2})
    sol = solver.solve({k: solver.point_map(r)[k] for k in ("8.3", "8.4")}, method="paper")
    assert sol.state[fc.INDEX["orbicularis_oris"]] == 0.0
    assert sol.state[fc.INDEX["risorius_l"]] > 0.0 or sol.state[fc.INDEX["zygomatic_major_l"]] > 0.0


def test_paper_two_nearest_muscles_split_exactly(solver: Solver) -> None:
    # 3.5, the left pupil, is in no muscle zone; 4.5 (outer brow) with only its two nearest muscles acting
    # is split exactly (eq. 3 with lambda = 1 is exact when the displacement lies in their span).
    t = solver._paper
    j = solver.index["4.5"]
    cov = np.flatnonzero(t.covers[j, :23])
    near = cov[np.argsort(t.dist[j, cov])[:2]]
    r = fc.zeros()
    r[LINEAR_INDEX[near[0]]] = 0.1
    r[LINEAR_INDEX[near[1]]] = 0.05
    sol = solver.solve({"4.5": solver.point_map(r)["4.5"]}, method="paper")
    np.testing.assert_allclose(sol.state[LINEAR_INDEX[near]], [0.1, 0.05], atol=1e-6)
    assert sol.worst < 1e-7
