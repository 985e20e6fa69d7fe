"""Teach: drag a feature point on the face and the solver finds the muscles that put it there.

The viewport shows every MPEG-4 feature point as a small handle (``##fdp_8.3``) while teach mode is on.
Dragging one moves its target in the camera's image plane at the point's depth; on every drag step the
chosen solver (``facecore.solve``: bounded least squares or the paper's rules) solves the 39 controls for
that target (``Solver.drag``), with the other points held where they were when the drag began (optional),
starting from and regularised toward the state of the previous step. The result goes into the pose through
``controls.set``; the whole drag is one undo step. "Record keys" keys the pose at the playhead.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from imgui_bundle import imgui

import facecore as fc
from facecore.errors import MienError

from ..state import StudioState

if TYPE_CHECKING:
    from facecore.solve import Solver

SOLVERS = (("lsq", "Least squares (all controls)"), ("paper", "Paper's rules (section 2.3)"))
# The FDP groups MPEG-4 animation moves on the face (SPEC.md section 3): chin and inner lips, eyes, brows,
# cheeks, outer lips, nose. The others (ears, skull, head pivot) are rigging points, hidden by default.
FACE_GROUPS = ("2", "3", "4", "5", "8", "9")
# Points closer than this (fraction of the mouth width, at rest) to the dragged one are not held: they
# are its neighbours on the same lip or lid and should follow it, not fight it.
NEIGHBOUR_RADIUS = 0.3


def solver(st: StudioState) -> Solver:
    from facecore.solve import solver_for

    return solver_for(st.face)


def point_ids(st: StudioState) -> list[str]:
    """The feature points teach mode offers (the face-animation groups unless "all points" is on)."""
    if not st.face.landmarks:
        return []
    try:
        ids = list(solver(st).ids)
    except MienError:
        return []
    if st.teach.all_points:
        return ids
    return [i for i in ids if i.split(".")[0] in FACE_GROUPS]


def held_points(st: StudioState, fdp: str) -> list[str]:
    """The points held still while ``fdp`` is dragged: all others but its near neighbours."""
    s = solver(st)
    rest = s.rest
    here = rest[s.index[fdp]]
    radius = NEIGHBOUR_RADIUS * float(s.mouth_width)
    return [k for k in s.ids if k != fdp and float(np.linalg.norm(rest[s.index[k]] - here)) > radius]


def point_positions(st: StudioState, ids: list[str]) -> np.ndarray:
    """(k, 3) where the feature points ``ids`` are on the face as shown."""
    s = solver(st)
    pts = s.points(st.current_state())
    return np.asarray(pts[[s.index[i] for i in ids]], dtype=np.float64)


def begin_drag(st: StudioState, fdp: str) -> None:
    t = st.teach
    s = solver(st)
    state = st.current_state()
    pts = s.point_map(state)
    t.point = fdp
    t.dragging = fdp
    t.drag_origin = np.asarray(pts[fdp], dtype=np.float64).copy()
    t.drag_start_state = state.copy()
    t.held = {k: np.asarray(v, dtype=np.float64).copy() for k, v in pts.items() if k != fdp}
    st.doc.history.begin(f"teach drag {fdp}")


def drag_target(st: StudioState, dx_px: float, dy_px: float, size: tuple[int, int]) -> np.ndarray:
    """World target for a drag of (dx, dy) pixels (y down) of the point that started at ``drag_origin``:
    the mouse displacement in the image plane at the point's depth."""
    cam = st.camera
    origin = st.teach.drag_origin
    assert origin is not None and cam is not None  # a drag starts on a point the viewport drew
    right, up, back = cam.basis()
    depth = float(np.dot(origin - cam.eye(), -back))
    per_px = 2.0 * depth * math.tan(math.radians(cam.fov_deg) / 2.0) / max(size[1], 1)
    out: np.ndarray = origin + right * dx_px * per_px - up * dy_px * per_px
    return out


def drag_to(st: StudioState, fdp: str, dx_px: float, dy_px: float, size: tuple[int, int]) -> Any:
    """One drag step: solve and put the solution into the pose (inside the open gesture)."""
    t = st.teach
    if t.drag_origin is None or t.drag_start_state is None:
        return None
    return solve_drag(st, {fdp: drag_target(st, dx_px, dy_px, size)})


def solve_drag(st: StudioState, moved: dict[str, np.ndarray]) -> Any:
    """``Solver.drag``: the ``moved`` points go to their targets, the others (if held) stay where the
    state at the start of the drag put them; the solve starts from the current state. The solution goes
    into the pose with ``controls.set``."""
    t = st.teach
    start = t.drag_start_state if t.drag_start_state is not None else st.current_state()
    t0 = time.perf_counter()
    try:
        hold: list[str] | bool = False
        if t.hold_others:
            hold = sorted(set.intersection(*(set(held_points(st, k)) for k in moved)))
        sol = solver(st).drag(st.current_state(), moved, method=t.solver, hold=hold, anchor=start)
    except MienError as e:
        st.error(str(e))
        return None
    t.last_solve_ms = (time.perf_counter() - t0) * 1000.0
    t.residual = sol.residual_map()
    t.worst = sol.worst
    # The pose is the keyed layer: what the clips add at the playhead is taken back out.
    pose = fc.clamp(sol.state - st.doc.clips_at(st.play.time)) if st.doc.clips else sol.state
    st.run("controls.set", values=dict(zip(fc.NAMES, (float(v) for v in pose), strict=True)))
    return sol


def end_drag(st: StudioState) -> None:
    t = st.teach
    t.dragging = None
    t.drag_origin = None
    t.drag_start_state = None
    t.held = {}
    st.doc.history.end()


def record_keys(st: StudioState) -> None:
    """Key every control that is animated or away from rest at the playhead (one undo step)."""
    names = st.keyable_controls()
    if not names:
        st.say("nothing to record: the face is at rest")
        return
    st.run("key.add", controls=names, t=st.play.time)
    st.say(f"recorded {len(names)} keys at {st.play.time:.2f} s")


def teach_panel(st: StudioState) -> None:
    t = st.teach
    changed, t.active = imgui.checkbox("Teach mode (drag points in the viewport)", t.active)
    if changed:
        st.needs_redraw = True
    imgui.set_next_item_width(-1)
    labels = [label for _, label in SOLVERS]
    current = [k for k, _ in SOLVERS].index(t.solver)
    c, idx = imgui.combo("##solver", current, labels)
    if c:
        t.solver = SOLVERS[idx][0]
    _, t.hold_others = imgui.checkbox("Hold the other points", t.hold_others)
    if imgui.is_item_hovered():
        imgui.set_tooltip("Points farther than 0.3 mouth widths from the dragged one stay where they were")
    imgui.same_line()
    c, t.all_points = imgui.checkbox("All points", t.all_points)
    if c:
        st.needs_redraw = True
    ids = point_ids(st)
    if not ids:
        imgui.text_disabled("This face has no feature points.")
        return
    if t.point not in ids:
        t.point = ids[0]
    imgui.set_next_item_width(120)
    c, i = imgui.combo("Point##teach_point", ids.index(t.point), ids)
    if c:
        t.point = ids[i]
    if imgui.button("Record keys##teach_record"):
        record_keys(st)
    imgui.same_line()
    if imgui.button("Reset pose##teach_reset"):
        st.run("controls.reset")
    imgui.separator()
    mw = float(getattr(solver(st), "mouth_width", 0.0) or 0.0)
    if t.residual:
        pct = f" ({100.0 * t.worst / mw:.2f} % of mouth width)" if mw > 0 else ""
        imgui.text(f"Worst residual: {t.worst * 1000.0:.2f} mm{pct}")
        imgui.text(f"Solve: {t.last_solve_ms:.2f} ms ({t.solver})")
        worst = sorted(t.residual.items(), key=lambda kv: -kv[1])[:6]
        if imgui.begin_table("##residuals", 2, imgui.TableFlags_.borders_inner_h):
            imgui.table_setup_column("point")
            imgui.table_setup_column("residual (mm)")
            imgui.table_headers_row()
            for fdp, res in worst:
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.text(fdp)
                imgui.table_next_column()
                imgui.text(f"{res * 1000.0:.3f}")
            imgui.end_table()
    else:
        imgui.text_disabled("Drag a point in the viewport to solve.")
