"""Teach: drag a feature point on the face and the solver finds the muscles that put it there.

The viewport shows every MPEG-4 feature point as a small handle (``##fdp_8.3``) while teach mode is on.
Dragging one moves its target in the camera's image plane at the point's depth (the depth is left to the
muscles); Shift-drag moves it along the surface normal instead. On every drag step the chosen solver
(``facecore.solve``: bounded least squares or the paper's rules) solves the 39 controls for that target
(``Solver.drag``: only the few controls that move the point change), with the other points held where they
were when the drag began (optional), pinned points held strongly, and with Mirror on the matching point of
the other side dragged too. Letting go settles on the last target. A target the face cannot reach leaves
the point as near as it gets, and the marker shows the gap in a warning colour with the miss in mm. The
result goes into the pose through ``controls.set``; the whole drag is one undo step. "Record keys" (or K)
keys the pose at the playhead. Right-click a handle to pin or unpin it.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
from imgui_bundle import imgui

import facecore as fc
from facecore.errors import MienError

from ..state import StudioState

if TYPE_CHECKING:
    from facecore.solve import Solution, Solver

SOLVERS = (("lsq", "Least squares (all controls)"), ("paper", "Paper's rules (section 2.3)"))
# The FDP groups MPEG-4 animation moves on the face (SPEC.md section 3): chin and inner lips, eyes, brows,
# cheeks, outer lips, nose. The others (ears, skull, head pivot) are rigging points, hidden by default.
FACE_GROUPS = ("2", "3", "4", "5", "8", "9")
# A dragged point that misses its target by more than this (metres, across the screen) is drawn in the
# warning colour with the miss: the reach figure for the end of a gesture.
GAP_WARN_M = 0.3e-3
# Gauss-Newton steps when the mouse is let go: the drag settles on the last target.
SETTLE_ITERATIONS = 8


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
    t.drag_target = None
    t.drag_normal = point_normal(st, fdp)
    t.held = {k: np.asarray(v, dtype=np.float64).copy() for k, v in pts.items() if k != fdp}
    st.doc.history.begin(f"teach drag {fdp}")


def point_normal(st: StudioState, fdp: str) -> np.ndarray:
    """(3,) the unit surface normal at the feature point ``fdp`` on the mesh as shown (area-weighted over
    the triangles around its vertex)."""
    v = st.face.landmarks[fdp]
    faces = np.asarray(st.face.faces)
    around = faces[(faces == v).any(axis=1)]
    pos = st.positions()
    n = np.cross(pos[around[:, 1]] - pos[around[:, 0]], pos[around[:, 2]] - pos[around[:, 0]]).sum(axis=0)
    length = float(np.linalg.norm(n))
    out: np.ndarray = n / length if length > 0 else np.array([0.0, 0.0, 1.0])
    return out


def drag_target(st: StudioState, dx_px: float, dy_px: float, size: tuple[int, int],
                along_normal: bool = False) -> np.ndarray:
    """World target for a drag of (dx, dy) pixels (y down) of the point that started at ``drag_origin``:
    the mouse displacement in the image plane at the point's depth, or (``along_normal``, Shift) the
    mouse's upward motion along the surface normal."""
    cam = st.camera
    origin = st.teach.drag_origin
    assert origin is not None and cam is not None  # a drag starts on a point the viewport drew
    right, up, back = cam.basis()
    depth = float(np.dot(origin - cam.eye(), -back))
    per_px = 2.0 * depth * math.tan(math.radians(cam.fov_deg) / 2.0) / max(size[1], 1)
    if along_normal and st.teach.drag_normal is not None:
        normal_out: np.ndarray = origin - st.teach.drag_normal * dy_px * per_px
        return normal_out
    out: np.ndarray = origin + right * dx_px * per_px - up * dy_px * per_px
    return out


def drag_to(st: StudioState, fdp: str, dx_px: float, dy_px: float, size: tuple[int, int],
            along_normal: bool = False) -> Solution | None:
    """One drag step: solve and put the solution into the pose (inside the open gesture). A step whose
    target did not move since the last one solves nothing."""
    t = st.teach
    if t.drag_origin is None or t.drag_start_state is None:
        return None
    target = drag_target(st, dx_px, dy_px, size, along_normal)
    if t.drag_target is not None and np.array_equal(target, t.drag_target):
        return None
    t.drag_target = target
    assert st.camera is not None
    # A screen-plane drag fixes the point across the screen and leaves its depth to the muscles.
    t.drag_view = None if along_normal and t.drag_normal is not None else -st.camera.basis()[2]
    return solve_drag(st, {fdp: target}, view=t.drag_view)


def solve_drag(st: StudioState, moved: dict[str, np.ndarray], view: np.ndarray | None = None,
               max_iter: int = 2) -> Solution | None:
    """``Solver.drag``: the ``moved`` points go to their targets, the others (if held) stay where the
    state at the start of the drag put them, pinned points stay put, and with Mirror on the matching
    points follow mirrored; the solve starts from the current state. The solution goes into the pose
    with ``controls.set``."""
    t = st.teach
    start = t.drag_start_state if t.drag_start_state is not None else st.current_state()
    t0 = time.perf_counter()
    try:
        sol = solver(st).drag(st.current_state(), moved, method=t.solver, hold=t.hold_others, anchor=start,
                              view=view, pins=sorted(t.pins - set(moved)), mirror=st.mirror, max_iter=max_iter)
    except MienError as e:
        st.error(str(e))
        return None
    t.last_solve_ms = (time.perf_counter() - t0) * 1000.0
    t.residual = sol.residual_map()
    t.worst = sol.worst
    t.moved_controls = sol.controls
    # The pose is the keyed layer: what the clips add at the playhead is taken back out.
    pose = fc.clamp(sol.state - st.doc.clips_at(st.play.time)) if st.doc.clips else sol.state
    st.run("controls.set", values=dict(zip(fc.NAMES, (float(v) for v in pose), strict=True)))
    fdp = next(iter(moved))
    k = sol.ids.index(fdp)
    miss = sol.reached[k] - sol.targets[k]
    if view is not None:  # across the screen: the depth was the muscles' to choose
        v = np.asarray(view, dtype=np.float64) / float(np.linalg.norm(view))
        miss = miss - v * float(miss @ v)
    t.gap = (fdp, sol.targets[k].copy(), sol.reached[k].copy(), float(np.linalg.norm(miss)),
             st.current_state().tobytes())
    return sol


def end_drag(st: StudioState) -> None:
    t = st.teach
    if t.dragging is not None and t.drag_target is not None and t.solver == "lsq":
        solve_drag(st, {t.dragging: t.drag_target}, view=t.drag_view, max_iter=SETTLE_ITERATIONS)
    t.dragging = None
    t.drag_origin = None
    t.drag_start_state = None
    t.drag_target = None
    t.held = {}
    st.doc.history.end()


def gap_shown(st: StudioState) -> tuple[str, np.ndarray, np.ndarray, float] | None:
    """The last drag's miss while the face still shows the pose it left and the miss is worth showing:
    (fdp, target, reached, metres)."""
    g = st.teach.gap
    if g is None or g[3] <= GAP_WARN_M or g[4] != st.current_state().tobytes():
        return None
    return g[0], g[1], g[2], g[3]


def toggle_pin(st: StudioState, fdp: str) -> None:
    pins = st.teach.pins
    if fdp in pins:
        pins.discard(fdp)
        st.say(f"unpinned {fdp}")
    else:
        pins.add(fdp)
        st.say(f"pinned {fdp}")
    st.needs_redraw = True


def pin_all_but(st: StudioState, fdp: str | None) -> None:
    """Pin every feature point teach mode offers except ``fdp``."""
    st.teach.pins = {k for k in point_ids(st) if k != fdp}
    st.say(f"pinned {len(st.teach.pins)} points")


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
        imgui.set_tooltip("The other points stay where they were (the dragged point's near neighbours may "
                          "follow it; points 4 cm away stay put)")
    imgui.same_line()
    c, t.all_points = imgui.checkbox("All points", t.all_points)
    if c:
        st.needs_redraw = True
    _, st.mirror = imgui.checkbox("Mirror##teach_mirror", st.mirror)
    if imgui.is_item_hovered():
        imgui.set_tooltip("Drag the matching point on the other side too, mirrored")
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
    imgui.same_line()
    c, pinned = imgui.checkbox("Pinned##teach_pin", t.point in t.pins)
    if c and t.point is not None:
        toggle_pin(st, t.point)
    if imgui.button("Pin all but this##teach_pin_all"):
        pin_all_but(st, t.point)
    imgui.same_line()
    if imgui.button("Unpin all##teach_unpin"):
        t.pins = set()
    if t.pins:
        imgui.same_line()
        imgui.text_disabled(f"{len(t.pins)} pinned")
    if imgui.button("Record keys##teach_record"):
        record_keys(st)
    imgui.same_line()
    if imgui.button("Reset pose##teach_reset"):
        st.run("controls.reset")
    imgui.separator()
    gap = gap_shown(st)
    if gap is not None:
        imgui.text_colored(imgui.ImVec4(1.0, 0.55, 0.1, 1.0),
                           f"{gap[0]} is out of reach: {gap[3] * 1000.0:.2f} mm short")
    if t.moved_controls:
        imgui.text_wrapped("Moved: " + ", ".join(t.moved_controls))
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
