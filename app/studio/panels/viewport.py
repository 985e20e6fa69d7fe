"""Viewport: the deformed head, orbit / pan / zoom, standard views, wireframe and overlays, and teach
mode's draggable feature points.

The face is drawn by :class:`app.render.FaceRenderer` into its own texture, shown with ``imgui.image``.
It deforms (transform feedback) only when the face state changes and redraws only when the state, the
camera, the size or the overlays changed: an idle viewport costs one textured quad per frame.

Interactive level of detail: while a gesture is live (any widget held: a slider, a feature point, the
camera; or playback), a second renderer deforms and draws the head's proxy (:mod:`facecore.lod`: a subset
of the mesh's own vertices, about a quarter of them, that deform exactly like the full mesh's), and the
full mesh is drawn once when the gesture ends. The full renderer is not touched during the gesture (it
deforms lazily, on that last frame). The proxy is built off the GUI thread at start; until it is ready,
gestures draw the full mesh.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from imgui_bundle import imgui

from ..state import StudioState

VIEW_LABELS = (("front", "Front"), ("three_quarter", "3/4"), ("side", "Side"))
BACKGROUND = ((0.36, 0.38, 0.42), (0.16, 0.17, 0.19))
POINT_BUTTON = 12.0  # px: the grab area of a feature point in teach mode


def init_gl(st: StudioState) -> None:
    """Attach moderngl to the window's GL context and build the renderer (post_init)."""
    import threading

    import moderngl

    st.gl = moderngl.create_context()
    rebuild_renderer(st)
    # The teach solver's tables take a moment on a large head: build them now, off the GUI thread, so the
    # first teach drag does not stall.
    threading.Thread(target=_warm_solver, args=(st.face,), daemon=True).start()


def _warm_solver(face: object) -> None:
    try:
        from facecore.solve import solver_for

        solver_for(face)  # type: ignore[arg-type]
    except Exception:  # a face without feature points: teach says so when opened
        pass


def _build_proxy(st: StudioState, face: object, target: int) -> None:
    """Worker thread: the face's level-of-detail proxy (numpy only); the GUI thread makes its renderer."""
    try:
        from facecore.lod import proxy_for

        proxy = proxy_for(face, target)  # type: ignore[arg-type]
    except Exception as e:  # a face the proxy cannot be made for: gestures draw the full mesh
        st.say(f"no interactive proxy for this face ({e.__class__.__name__}: {e})")
        return
    if st.face is face:
        st.proxy = (face, proxy)  # with its face: a later face's renderer must not take it


def _start_proxy(st: StudioState) -> None:
    import threading

    st.proxy = None
    face = st.face
    if not st.view.lod or face is None or face.n_vertices < st.view.lod_min_vertices:
        return
    threading.Thread(target=_build_proxy, args=(st, face, int(st.view.lod_vertices)), daemon=True).start()


def _release_proxy(st: StudioState) -> None:
    if st.proxy_renderer is not None:
        st.proxy_renderer.release()
        st.proxy_renderer = None
    if st.drawn_by == "proxy":
        st.drawn_by = None


def ensure_proxy_renderer(st: StudioState) -> Any:
    """The proxy's renderer, made on the GUI thread once the proxy is ready (None until then).

    It shades like the full renderer: the eye and mouth constants are copied from the full renderer (the
    proxy's own measurement of the iris edge would differ a little), and the crease threshold grows with
    the proxy's edge length, since the crease term (an umbrella Laplacian per unit edge) does too."""
    if st.proxy_renderer is not None or st.proxy is None or st.renderer is None or st.gl is None:
        return st.proxy_renderer
    face, proxy = st.proxy
    if face is not st.face:
        return None  # a proxy of an earlier face
    from app.render import FaceRenderer
    from app.render.renderer import CREASE_GAIN

    try:
        fr = FaceRenderer(st.gl, proxy.face, fp64=False)
    except Exception as e:  # cannot draw the proxy: gestures draw the full mesh
        st.say(f"no interactive proxy ({e})")
        st.proxy = None
        return None
    full, mine = st.renderer.shade_program, fr.shade_program
    for name in ("u_iris_pupil", "u_eye_centre_rest", "u_eye_forward", "u_mouth_front", "u_mouth_depth"):
        if name in full and name in mine:
            mine[name].write(full[name].read())
    if "u_crease_gain" in mine:
        mine["u_crease_gain"].value = (CREASE_GAIN[0], CREASE_GAIN[1] * float(proxy.edge_scale))
    st.proxy_renderer = fr
    st.gl.screen.use()
    return fr


def gesture_live(st: StudioState) -> bool:
    """Whether the animator is in the middle of something continuous: a widget held (slider, feature
    point, camera drag, a key in the curves) or playback."""
    return bool(imgui.is_any_item_active() or st.play.playing)


def proxy_of(st: StudioState) -> Any:
    """The :class:`facecore.lod.Proxy` the viewport draws during gestures (None until it is built)."""
    return st.proxy[1] if st.proxy is not None and st.proxy[0] is st.face else None


def rebuild_renderer(st: StudioState) -> None:
    """A renderer for the document's face (after opening a document made for another face)."""
    if st.gl is None:
        return
    if st.renderer is not None:
        st.renderer.release()
        st.renderer = None
    _release_proxy(st)
    _start_proxy(st)
    try:
        from app.render import FaceRenderer
    except ImportError as e:  # the renderer package not built yet: the studio still runs
        st.say(f"renderer unavailable ({e})")
        return
    try:
        # Single precision: on screen the difference is invisible and llvmpipe deforms ~2x faster; the
        # double-precision path is for parity tests and export.
        try:
            st.renderer = FaceRenderer(st.gl, st.face, fp64=False)
        except TypeError:
            st.renderer = FaceRenderer(st.gl, st.face)
    except Exception as e:  # a face the GPU cannot take must not take the studio down
        st.error(f"cannot draw this face on the GPU: {e}")
        st.renderer = None
    st.camera = None
    st.tex = None  # the old renderer's texture went with it
    st.needs_redraw = True
    st.gl.screen.use()


def release_gl(st: StudioState) -> None:
    _release_proxy(st)
    if st.renderer is not None:
        st.renderer.release()
        st.renderer = None
    if st.library is not None:
        st.library.release()


def frame_camera(st: StudioState, view: str, aspect: float) -> None:
    from app.render import Camera

    st.camera = Camera.framed(st.face, view, aspect)
    st.view.view = view
    st.needs_redraw = True


def project(st: StudioState, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(k, 3) world points -> (k, 3) pixel x, y (from the top-left of the image) and view depth."""
    w, h = size
    mvp = st.camera.view_projection(w / h)
    p = np.c_[points, np.ones(len(points))] @ mvp.T
    ndc = p[:, :3] / p[:, 3:4]
    return np.c_[(ndc[:, 0] + 1.0) * 0.5 * w, (1.0 - ndc[:, 1]) * 0.5 * h, p[:, 3]]


def _overlays(st: StudioState) -> tuple[str, ...]:
    out: list[str] = []
    if st.view.show_muscles:
        out += ["muscles", "zones", "sphincters"]
    if st.view.show_points and not st.teach.active:
        out.append("points")
    return tuple(out)


def toolbar(st: StudioState) -> None:
    for view, label in VIEW_LABELS:
        if imgui.small_button(f"{label}###view_{view}"):
            size = st.fb_size if st.fb_size[1] > 0 else (16, 9)
            frame_camera(st, view, size[0] / size[1])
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
    c, st.teach.active = imgui.checkbox("Teach", st.teach.active)
    changed |= c
    if changed:
        st.needs_redraw = True


def viewport_panel(st: StudioState) -> None:
    toolbar(st)
    avail = imgui.get_content_region_avail()
    size = (max(16, int(avail.x)), max(16, int(avail.y)))
    if st.renderer is None:
        imgui.text_disabled("No renderer (see the status bar).")
        return
    if st.camera is None:
        frame_camera(st, st.view.view, size[0] / size[1])
    # 1. Redraw only when anything visible changed: the shown state, the size, the resolution, the
    # highlighted muscle (or the camera and overlays, which set needs_redraw themselves).
    r = st.current_state()
    key = r.tobytes()
    if key != st.drawn_state:
        st.needs_redraw = True
    if size != st.fb_size:
        st.fb_size = size
        st.needs_redraw = True
    live = gesture_live(st)
    # While something is being dragged or played, optionally draw at a reduced resolution; the
    # full-resolution frame follows as soon as the interaction ends.
    scale = st.view.interactive_scale if live else 1.0
    if scale != st.render_scale:
        st.needs_redraw = True
    # With the muscle overlay on, the muscle under the mouse in the Controls panel is drawn brighter.
    rig = st.face.rig
    hover = st.hover_control if st.view.show_muscles and st.hover_control in {**rig.muscles, **rig.sphincters} \
        else None
    if hover != st.highlighted:
        st.highlighted = hover
        st.needs_redraw = True
    # 2. Which mesh: the proxy for a change during a live gesture (once it is built), the full mesh
    # otherwise, and the full mesh again, once, when a gesture drawn with the proxy has ended. A proxy
    # renderer is only made between gestures, so a drag never stalls on building one.
    proxy = st.proxy_renderer if (st.proxy_renderer is not None or live) else ensure_proxy_renderer(st)
    # With the wireframe on the animator is looking at the mesh itself: always the full one.
    use_proxy = (st.view.lod and not st.view.wireframe and live and proxy is not None
                 and (st.needs_redraw or st.tex is None))
    if not live and st.drawn_by == "proxy":
        st.needs_redraw = True
    fr = proxy if use_proxy else st.renderer
    which = "proxy" if use_proxy else "full"
    if st.needs_redraw or st.tex is None:
        # Deform only when the state differs from this renderer's last one (then it runs in draw()).
        if fr.update(r):
            st.deforms += 1
        st.render_scale = scale
        draw_size = (max(16, int(size[0] * scale)), max(16, int(size[1] * scale)))
        st.tex = fr.draw(st.camera, draw_size, overlays=_overlays(st), wireframe=st.view.wireframe,
                         pick=st.teach.active, background=BACKGROUND, highlight=st.highlighted)
        st.gl.screen.use()  # or ImGui would draw into the renderer's framebuffer
        st.needs_redraw = False
        st.draws += 1
        st.drawn_by = which
        st.drawn_state = key
        st.lod_draws[which] += 1
    # 3. The image and an invisible canvas over it for the mouse.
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


def _camera_input(st: StudioState, size: tuple[int, int], origin: Any) -> None:
    io = imgui.get_io()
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
    fr = st.proxy_renderer if st.drawn_by == "proxy" and st.proxy_renderer is not None else st.renderer
    try:
        hit = fr.pick(x * st.render_scale, y * st.render_scale)
    except RuntimeError:
        return
    if hit is None:
        return
    ids = sorted(st.face.landmarks)
    pos = st.positions()[[st.face.landmarks[k] for k in ids]]
    st.teach.point = ids[int(np.argmin(np.linalg.norm(pos - hit.position, axis=1)))]


def _teach_points(st: StudioState, size: tuple[int, int], origin: Any) -> None:
    """Every feature point as a small draggable button (``##fdp_8.3``) over the image."""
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
    for fdp, (x, y, _depth) in zip(ids, screen, strict=True):
        if not (0 <= x < size[0] and 0 <= y < size[1]):
            continue
        cx, cy = origin.x + x, origin.y + y
        imgui.set_cursor_screen_pos(imgui.ImVec2(cx - half, cy - half))
        imgui.set_next_item_allow_overlap()  # overlapping handles: the one submitted last takes the mouse
        imgui.invisible_button(f"##fdp_{fdp}", imgui.ImVec2(POINT_BUTTON, POINT_BUTTON))
        hovered = imgui.is_item_hovered()
        if imgui.is_item_activated():
            teach_panel.begin_drag(st, fdp)
        if imgui.is_item_active() and st.teach.dragging == fdp:
            drag = imgui.get_mouse_drag_delta(imgui.MouseButton_.left, 0.0)
            teach_panel.drag_to(st, fdp, drag.x, drag.y, size)
        if imgui.is_item_deactivated() and st.teach.dragging == fdp:
            teach_panel.end_drag(st)
        if hovered:
            imgui.set_tooltip(f"FDP {fdp}: drag to teach")
        selected = fdp == st.teach.point
        col = imgui.IM_COL32(255, 200, 40, 255) if selected else imgui.IM_COL32(60, 220, 255, 230)
        if st.teach.dragging == fdp:
            col = imgui.IM_COL32(255, 90, 60, 255)
        r = 5.0 if selected or hovered else 3.5
        dl.add_circle_filled(imgui.ImVec2(cx, cy), r, col)
        dl.add_circle(imgui.ImVec2(cx, cy), r + 1.0, imgui.IM_COL32(0, 0, 0, 160))
    if st.teach.dragging is not None and st.teach.drag_origin is not None:
        (x0, y0, _), = project(st, st.teach.drag_origin[None, :], size)
        dl.add_circle(imgui.ImVec2(origin.x + x0, origin.y + y0), 4.0, imgui.IM_COL32(255, 255, 255, 200))
