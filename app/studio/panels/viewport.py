"""Viewport: the deformed head, orbit / pan / zoom, standard views, wireframe and overlays, and teach
mode's draggable feature points, and rig mode's markers (:mod:`app.studio.panels.rig`).

The face is drawn by :class:`app.render.FaceRenderer` into its own texture, shown with ``imgui.image``;
which renderer draws (the full mesh, or the level-of-detail proxy during a gesture) and when is
:mod:`app.studio.scene`'s business, which also builds and frees them. It deforms (transform feedback) only
when the face state changes and redraws only when the state, the camera, the size or the overlays
changed: an idle viewport costs one textured quad per frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from imgui_bundle import imgui

from .. import actions, scene
from ..state import StudioState
from . import rig as rig_panel

VIEW_LABELS = (("front", "Front"), ("three_quarter", "3/4"), ("side", "Side"))
POINT_BUTTON = 12.0  # px: the grab area of a feature point in teach mode


def gesture_live(st: StudioState) -> bool:
    """Whether the animator is in the middle of something continuous: a widget held (slider, feature
    point, camera drag, a key in the curves) or playback."""
    return bool(imgui.is_any_item_active() or st.play.playing)


def project(st: StudioState, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(k, 3) world points -> (k, 3) pixel x, y (from the top-left of the image) and view depth."""
    assert st.camera is not None  # only called while the viewport is drawn, which frames one
    w, h = size
    mvp = st.camera.view_projection(w / h)
    p = np.c_[points, np.ones(len(points))] @ mvp.T
    ndc = p[:, :3] / p[:, 3:4]
    out: np.ndarray = np.c_[(ndc[:, 0] + 1.0) * 0.5 * w, (1.0 - ndc[:, 1]) * 0.5 * h, p[:, 3]]
    return out


def toolbar(st: StudioState) -> None:
    for view, label in VIEW_LABELS:
        if imgui.small_button(f"{label}###view_{view}"):
            size = st.fb_size if st.fb_size[1] > 0 else (16, 9)
            scene.frame_camera(st, view, size[0] / size[1])
        imgui.same_line()
    changed = False
    c, st.view.wireframe = imgui.checkbox("Wireframe", st.view.wireframe)
    changed |= c
    imgui.same_line()
    c, st.view.show_muscles = imgui.checkbox("Muscles", st.view.show_muscles)
    changed |= c
    imgui.same_line()
    c, st.view.show_points = imgui.checkbox("Points", st.view.show_points)
    changed |= c
    imgui.same_line()
    c, st.view.wrinkles = imgui.checkbox("Wrinkles", st.view.wrinkles)
    changed |= c
    imgui.same_line()
    c, st.teach.active = imgui.checkbox("Teach", st.teach.active)
    changed |= c
    if changed:
        st.needs_redraw = True


def viewport_panel(st: StudioState) -> None:
    toolbar(st)
    avail = imgui.get_content_region_avail()
    size = (max(16, int(avail.x)), max(16, int(avail.y)))
    actions.sync_face(st)  # a rig point moved (or was undone): the face under the renderer changed
    if st.renderer is None:
        imgui.text_disabled("No renderer (see the status bar).")
        return
    scene.draw_viewport(st, size, gesture_live(st))
    assert st.tex is not None
    # The image and an invisible canvas over it for the mouse.
    origin = imgui.get_cursor_screen_pos()
    imgui.image(imgui.ImTextureRef(st.tex.glo), imgui.ImVec2(*size), uv0=imgui.ImVec2(0, 1),
                uv1=imgui.ImVec2(1, 0))
    imgui.set_cursor_screen_pos(origin)
    imgui.set_next_item_allow_overlap()
    imgui.invisible_button("##viewport_canvas", imgui.ImVec2(*size),
                           imgui.ButtonFlags_.mouse_button_left | imgui.ButtonFlags_.mouse_button_right
                           | imgui.ButtonFlags_.mouse_button_middle)
    _camera_input(st, size, origin)
    if st.teach.active:
        _teach_points(st, size, origin)
    if st.rig.active and rig_panel.live(st):
        rig_panel.draw_markers(st, size, origin)


def _camera_input(st: StudioState, size: tuple[int, int], origin: Any) -> None:
    io = imgui.get_io()
    assert st.camera is not None  # the viewport framed one before drawing
    if imgui.is_item_active() and st.teach.dragging is None:
        d = io.mouse_delta
        if d.x or d.y:
            if imgui.is_mouse_down(imgui.MouseButton_.left) and not io.key_shift:
                st.camera = st.camera.orbit(d.x, d.y)
                st.needs_redraw = True
            elif imgui.is_mouse_down(imgui.MouseButton_.right) or imgui.is_mouse_down(imgui.MouseButton_.middle) \
                    or io.key_shift:
                st.camera = st.camera.pan(d.x, d.y, size[1])
                st.needs_redraw = True
    if imgui.is_item_hovered() and io.mouse_wheel != 0.0:
        st.camera = st.camera.zoom(math.pow(0.9, io.mouse_wheel))
        st.needs_redraw = True
    # A click (no drag) on the mesh in teach mode picks the nearest feature point.
    if st.teach.active and imgui.is_item_deactivated() and st.teach.dragging is None:
        drag = imgui.get_mouse_drag_delta(imgui.MouseButton_.left, 0.0)
        if abs(drag.x) + abs(drag.y) < 3.0:
            m = io.mouse_pos
            _pick_point(st, m.x - origin.x, m.y - origin.y)


def _pick_point(st: StudioState, x: float, y: float) -> None:
    # Whichever mesh drew the picture under the mouse answers (only the hit point is used).
    fr = scene.drawn_renderer(st)
    if fr is None:
        return
    try:
        hit = fr.pick(x * st.render_scale, y * st.render_scale)
    except RuntimeError:
        return
    if hit is None:
        return
    ids = sorted(st.face.landmarks)
    pos = st.positions()[[st.face.landmarks[k] for k in ids]]
    st.teach.point = ids[int(np.argmin(np.linalg.norm(pos - hit.position, axis=1)))]


PIN_COLOUR = (235, 80, 235)  # pinned points: magenta squares
WARN_COLOUR = (255, 140, 20)  # a dragged point that misses its target: orange, with the miss in mm


def _teach_points(st: StudioState, size: tuple[int, int], origin: Any) -> None:
    """Every feature point as a small draggable button (``##fdp_8.3``) over the image; pinned points as
    squares; the dragged point's target and, when it is out of reach, the gap with the miss in mm.
    Left-drag moves a point in the image plane (Shift: along the surface normal); right-click pins it."""
    from . import teach as teach_panel

    ids = teach_panel.point_ids(st)
    if not ids:
        return
    # The chosen point last, so where handles overlap (inner and outer lip corners) it is the one grabbed.
    if st.teach.point in ids:
        ids = [i for i in ids if i != st.teach.point] + [st.teach.point]
    world = teach_panel.point_positions(st, ids)
    screen = project(st, world, size)
    dl = imgui.get_window_draw_list()
    half = POINT_BUTTON / 2.0
    io = imgui.get_io()
    gap = teach_panel.gap_shown(st)
    for fdp, (x, y, _depth) in zip(ids, screen, strict=True):
        if not (0 <= x < size[0] and 0 <= y < size[1]):
            continue
        cx, cy = origin.x + x, origin.y + y
        imgui.set_cursor_screen_pos(imgui.ImVec2(cx - half, cy - half))
        imgui.set_next_item_allow_overlap()  # overlapping handles: the one submitted last takes the mouse
        imgui.invisible_button(f"##fdp_{fdp}", imgui.ImVec2(POINT_BUTTON, POINT_BUTTON))
        if st.track_rect == f"fdp_{fdp}":  # the benchmark drags this handle with real mouse events
            st.item_rects[st.track_rect] = ((cx - half, cy - half), (cx + half, cy + half))
        hovered = imgui.is_item_hovered()
        if imgui.is_item_activated():
            teach_panel.begin_drag(st, fdp)
        if imgui.is_item_active() and st.teach.dragging == fdp:
            drag = imgui.get_mouse_drag_delta(imgui.MouseButton_.left, 0.0)
            teach_panel.drag_to(st, fdp, drag.x, drag.y, size, along_normal=io.key_shift)
        if imgui.is_item_deactivated() and st.teach.dragging == fdp:
            teach_panel.end_drag(st)
        if hovered and imgui.is_mouse_clicked(imgui.MouseButton_.right):
            teach_panel.toggle_pin(st, fdp)
        pinned = fdp in st.teach.pins
        if hovered:
            imgui.set_tooltip(f"FDP {fdp}{' (pinned)' if pinned else ''}: drag to teach (Shift: along the "
                              "surface normal), right-click to " + ("unpin" if pinned else "pin"))
        selected = fdp == st.teach.point
        col = imgui.IM_COL32(255, 200, 40, 255) if selected else imgui.IM_COL32(60, 220, 255, 230)
        if st.teach.dragging == fdp:
            col = imgui.IM_COL32(255, 90, 60, 255)
        if gap is not None and gap[0] == fdp:
            col = imgui.IM_COL32(*WARN_COLOUR, 255)
        r = 5.0 if selected or hovered else 3.5
        if pinned:
            dl.add_rect_filled(imgui.ImVec2(cx - r, cy - r), imgui.ImVec2(cx + r, cy + r),
                               imgui.IM_COL32(*PIN_COLOUR, 255))
            dl.add_rect(imgui.ImVec2(cx - r - 1, cy - r - 1), imgui.ImVec2(cx + r + 1, cy + r + 1),
                        imgui.IM_COL32(0, 0, 0, 200))
            if selected or st.teach.dragging == fdp or (gap is not None and gap[0] == fdp):
                dl.add_circle(imgui.ImVec2(cx, cy), r + 3.0, col, 0, 2.0)
        else:
            dl.add_circle_filled(imgui.ImVec2(cx, cy), r, col)
            dl.add_circle(imgui.ImVec2(cx, cy), r + 1.0, imgui.IM_COL32(0, 0, 0, 160))
    if st.teach.dragging is not None and st.teach.drag_origin is not None:
        (x0, y0, _), = project(st, st.teach.drag_origin[None, :], size)
        dl.add_circle(imgui.ImVec2(origin.x + x0, origin.y + y0), 4.0, imgui.IM_COL32(255, 255, 255, 200))
    if gap is not None:
        # The gap: a line from where the point got to the target the hand asked for, and the miss in mm.
        (xr, yr, _), (xt, yt, _) = project(st, np.array([gap[2], gap[1]]), size)
        a, b = imgui.ImVec2(origin.x + xr, origin.y + yr), imgui.ImVec2(origin.x + xt, origin.y + yt)
        warn = imgui.IM_COL32(*WARN_COLOUR, 255)
        dl.add_line(a, b, warn, 2.0)
        dl.add_circle(b, 6.0, warn, 0, 2.0)
        label = f"{gap[3] * 1000.0:.1f} mm"
        dl.add_rect_filled(imgui.ImVec2(b.x + 9, b.y - 9), imgui.ImVec2(b.x + 13 + 7.5 * len(label), b.y + 9),
                           imgui.IM_COL32(0, 0, 0, 170), 3.0)
        dl.add_text(imgui.ImVec2(b.x + 11, b.y - 7), warn, label)
