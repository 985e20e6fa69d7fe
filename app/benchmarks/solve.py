"""Inverse kinematics and teaching (issue 5): drag-step speed of both solvers, round-trip accuracy, the
paper's yawn taught from points. On the built-in head when it is available, else the synthetic face."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

import facecore as fc
from facecore.deform import LINEAR_INDEX
from facecore.face import Face
from facecore.solve import Solver

from . import BenchContext, Row

YAWN_T = [0.75, 1.25, 1.5, 2.25, 2.5]
YAWN_JAW = [0.4, 0.8, 0.95, 1.0, 0.0]
YAWN_LID = [0.0, 1.0, 1.0, 1.0, 0.0]


def _face() -> tuple[str, Face]:
    from facecore.head import default_face

    return "built-in head", default_face()


# ----------------------------------------------------------------------------------- round-trip checks

ROUND_TRIP_RIGID: tuple[str, ...] = ("eyelid_l", "eyelid_r", "eye_pitch_l", "eye_pitch_r", "eye_yaw_l",
                                     "eye_yaw_r", "jaw_open", "jaw_thrust", "jaw_slide")


def random_states(n: int, seed: int = 0) -> NDArray[np.float64]:
    """(n, 39) random reachable face states for round trips: each of the 26 muscles and sphincters on with
    probability 1/2 at a uniform contraction in its range, jaw (open, thrust, slide), lids and eyes uniform
    in their ranges; tongue and head at rest."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n, fc.N_CONTROLS))
    for r in out:
        on = rng.uniform(size=len(LINEAR_INDEX)) < 0.5
        r[LINEAR_INDEX] = rng.uniform(0.0, 1.0, len(LINEAR_INDEX)) * fc.HI[LINEAR_INDEX] * on
        for name in ROUND_TRIP_RIGID:
            i = fc.INDEX[name]
            r[i] = rng.uniform(fc.LO[i], fc.HI[i])
    return out


def round_trip_errors(solver: Solver, states: ArrayLike, method: str = "lsq") -> NDArray[np.float64]:
    """Forward each state (n, 39) to all the feature points, solve back from rest, and return the feature
    point errors (n, k) as fractions of the mouth width."""
    rs = fc.clamp(states)
    out = np.zeros((len(rs), len(solver.ids)))
    for i, r in enumerate(np.atleast_2d(rs)):
        out[i] = solver.solve(solver.point_map(r), method=method).relative
    return out


def drag_times(solver: Solver, method: str, steps: int) -> list[float]:
    """Seconds per drag step: one point moved 0.3 mm a step, every other feature point held, for a few
    points in turn (mouth corner, upper lip, inner brow, chin), each drag starting from a mild smile."""
    times: list[float] = []
    base = fc.from_mapping({"zygomatic_major_l": 0.05, "zygomatic_major_r": 0.05, "jaw_open": 0.1})
    moves = {"8.3": (1, 1, 0), "2.2": (0, 1, 0), "4.1": (0, 1, 0), "2.1": (0, -1, 0)}
    for fdp, d in moves.items():
        if fdp not in solver.index:
            continue
        state = base.copy()
        start = solver.points(base)[solver.index[fdp]]
        step = 3e-4 * np.asarray(d, dtype=np.float64) / np.linalg.norm(d)
        solver.drag(state, {fdp: start + step}, method=method, anchor=base)  # warm caches
        for k in range(1, steps + 1):
            t0 = time.perf_counter()
            sol = solver.drag(state, {fdp: start + k * step}, method=method, anchor=base)
            times.append(time.perf_counter() - t0)
            state = sol.state
    return times


def rows(ctx: BenchContext) -> list[Row]:
    label, face = _face()
    solver = Solver(face)
    out: list[Row] = []
    # 1. Dragging: one point moved, the rest held.
    steps = ctx.repeat(25, 6)
    for method in ("lsq", "paper"):
        t = drag_times(solver, method, steps)
        note = "target <= 2 ms" if method == "lsq" else "the paper's rules, for comparison"
        out.append(Row(f"solve drag step {method} median ({label})", 1e3 * float(np.median(t)), "ms",
                       f"{len(t)} steps; {note}"))
    # The synthetic face's drag (what tests/test_solve.py drags; its old stopwatch bound is this row now).
    synth = Solver(fc.synthetic_face())
    t = drag_times(synth, "lsq", steps)
    out.append(Row("solve drag step lsq median (synthetic face)", 1e3 * float(np.median(t)), "ms",
                   f"{len(t)} steps; target <= 2 ms"))
    # 2. Round trips: random reachable states -> feature points -> solved back. Over all points (the
    #    issue's figure) and over the points the state moved at all (the skull and ears never move, which
    #    flatters the first median).
    n = ctx.repeat(200, 30)
    states = random_states(n, seed=5)
    moved = np.array([np.linalg.norm(solver.points(r) - solver.rest, axis=1) for r in states])
    moved = moved > 1e-4 * solver.mouth_width
    for method in ("lsq", "paper"):
        e = round_trip_errors(solver, states, method) * 100.0
        lsq = method == "lsq"
        out += [
            Row(f"solve round trip {method} median point error ({label})", float(np.median(e)), "% MW",
                f"{n} states x {e.shape[1]} points" + (" (target <= 1 %)" if lsq else "")),
            Row(f"solve round trip {method} p95 point error ({label})", float(np.percentile(e, 95)), "% MW",
                f"mouth width 8.3-8.4 = {solver.mouth_width * 1e3:.1f} mm" + (" (target <= 3 %)" if lsq else "")),
            Row(f"solve round trip {method} max point error ({label})", float(e.max()), "% MW", ""),
            Row(f"solve round trip {method} median error, moved points ({label})", float(np.median(e[moved])),
                "% MW", f"{int(moved.sum())} point samples the state moved"),
            Row(f"solve round trip {method} p95 error, moved points ({label})",
                float(np.percentile(e[moved], 95)), "% MW", ""),
        ]
    # 3. The paper's yawn, taught from the feature points its key states put on the face.
    from facecore.teach import spec_from_states, teach

    keys = np.array([fc.from_mapping({"jaw_open": j, "eyelid_l": e, "eyelid_r": e})
                     for j, e in zip(YAWN_JAW, YAWN_LID, strict=True)])
    spec = spec_from_states(face, YAWN_T, keys, name="yawn")
    cols = [fc.INDEX["jaw_open"], fc.INDEX["eyelid_l"], fc.INDEX["eyelid_r"]]
    for method in ("lsq", "paper"):
        res = teach(face, spec, method, solver_obj=solver)
        err = float(np.abs(res.key_states[:, cols] - keys[:, cols]).max())
        out.append(Row(f"teach yawn worst jaw/eyelid error {method} ({label})", err, "",
                       "target <= 0.02 at every key" if method == "lsq" else "paper's solver"))
    return out
