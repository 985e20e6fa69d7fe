"""The studio's GL scene: the face's renderers, the interactive proxy, the camera, and what the viewport
texture shows.

The viewport panel asks this module for a picture (:func:`draw_viewport`) and for the renderer under the
mouse (:func:`drawn_renderer`); the shell builds and frees the GL side (:func:`init_gl`,
:func:`rebuild_renderer` when the document's face changes, :func:`release_gl`) and exports the viewport as
shown (:func:`viewport_image`). The GL objects live in :class:`~app.studio.state.StudioState` (``gl``,
``renderer``, ``proxy``, ``proxy_renderer``, ``camera``, ``tex``); nothing else creates or releases them.

Interactive level of detail: while a gesture is live (any widget held: a slider, a feature point, the
camera; or playback), a second renderer deforms and draws the head's proxy (:mod:`facecore.lod`: a subset
of the mesh's own vertices, about a quarter of them, that deform exactly like the full mesh's), and the
full mesh is drawn once when the gesture ends. The full renderer is not touched during the gesture (it
deforms lazily, on that last frame). The proxy is built off the GUI thread at start; until it is ready,
gestures draw the full mesh.

No ImGui here: whether a gesture is live is the viewport's to say (it asks ImGui) and is passed in.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError

from .state import StudioState

if TYPE_CHECKING:
    from app.render import FaceRenderer
    from facecore.face import Face
    from facecore.lod import Proxy

#: The viewport's backdrop: (top, bottom) linear RGB.
BACKGROUND = ((0.36, 0.38, 0.42), (0.16, 0.17, 0.19))


# ------------------------------------------------------------------------------------------ lifecycle


def init_gl(st: StudioState) -> None:
    """Attach moderngl to the window's GL context and build the renderer (the window's post_init)."""
    import moderngl

    st.gl = moderngl.create_context()
    st.gl_renderer = str(st.gl.info.get("GL_RENDERER", ""))
    rebuild_renderer(st)
    # The teach solver's tables take a moment on a large head: build them now, off the GUI thread, so the
    # first teach drag does not stall.
    threading.Thread(target=_warm_solver, args=(st.face,), daemon=True).start()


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
        st.renderer = FaceRenderer(st.gl, st.face, fp64=False)
        st.renderer.passes = pass_mode(st)
    except Exception as e:  # a face the GPU cannot take must not take the studio down
        st.error(f"cannot draw this face on the GPU: {e}")
        st.renderer = None
    st.camera = None
    st.tex = None  # the old renderer's texture went with it
    st.needs_redraw = True
    st.gl.screen.use()


def release_gl(st: StudioState) -> None:
    """Free every GL object the studio made (the window's before_exit)."""
    _release_proxy(st)
    if st.renderer is not None:
        st.renderer.release()
        st.renderer = None
    if st.library is not None:
        st.library.release()


def pass_mode(st: StudioState) -> str:
    """Where the renderers' per-change passes run ("gpu" or "cpu") for the view's ``passes`` setting:
    "auto" is "cpu" on a software rasteriser (app/render/cpu_passes.py), "gpu" on a GPU."""
    mode = st.view.passes
    if mode in ("gpu", "cpu"):
        return mode
    from app.render.cpu_passes import auto_passes

    return auto_passes(st.gl_renderer)


def _warm_solver(face: Face) -> None:
    try:  # the CPU passes' compiled walk too (numba's cache makes this a load after `make`)
        from app.render.cpu_passes import warm

        warm()
    except Exception:
        pass
    try:
        from facecore.solve import solver_for

        solver_for(face)
    except Exception:  # a face without feature points: teach says so when opened
        pass


# -------------------------------------------------------------------------------- the proxy (level of detail)


def _build_proxy(st: StudioState, face: Face, target: int) -> None:
    """Worker thread: the face's level-of-detail proxy (numpy only); the GUI thread makes its renderer."""
    try:
        from facecore.lod import proxy_for

        proxy = proxy_for(face, target)
        from facecore.wrinkles import wrinkle_rig

        wrinkle_rig(proxy.face)  # cached: its renderer, made on the GUI thread, then does not measure it
    except Exception as e:  # a face the proxy cannot be made for: gestures draw the full mesh
        st.say(f"no interactive proxy for this face ({e.__class__.__name__}: {e})")
        return
    if st.face is face:
        st.proxy = (face, proxy)  # with its face: a later face's renderer must not take it


def _start_proxy(st: StudioState) -> None:
    st.proxy = None
    face = st.doc.face
    if not st.view.lod or face is None or face.n_vertices < st.view.lod_min_vertices:
        return
    threading.Thread(target=_build_proxy, args=(st, face, int(st.view.lod_vertices)), daemon=True).start()


def _release_proxy(st: StudioState) -> None:
    if st.proxy_renderer is not None:
        st.proxy_renderer.release()
        st.proxy_renderer = None
    if st.drawn_by == "proxy":
        st.drawn_by = None


def ensure_proxy_renderer(st: StudioState) -> FaceRenderer | None:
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
    from app.render.glutil import uniform
    from app.render.materials import CREASE_GAIN

    try:
        fr = FaceRenderer(st.gl, proxy.face, fp64=False)
        fr.passes = pass_mode(st)
    except Exception as e:  # cannot draw the proxy: gestures draw the full mesh
        st.say(f"no interactive proxy ({e})")
        st.proxy = None
        return None
    for full, mine in zip(st.renderer.shade_programs, fr.shade_programs, strict=True):  # plain, wrinkled
        for name in ("u_iris_pupil", "u_eye_centre_rest", "u_eye_forward", "u_mouth_front", "u_mouth_depth"):
            if name in full and name in mine:
                uniform(mine, name).write(uniform(full, name).read())
        if "u_crease_gain" in mine:
            uniform(mine, "u_crease_gain").value = (CREASE_GAIN[0], CREASE_GAIN[1] * float(proxy.edge_scale))
    fr.invalidate()  # shading uniforms written from here: its next draw draws all (it has drawn nothing yet)
    st.proxy_renderer = fr
    st.gl.screen.use()
    return fr


def proxy_of(st: StudioState) -> Proxy | None:
    """The :class:`facecore.lod.Proxy` the viewport draws during gestures (None until it is built)."""
    return st.proxy[1] if st.proxy is not None and st.proxy[0] is st.face else None


# ------------------------------------------------------------------------------------- camera and picture


def frame_camera(st: StudioState, view: str, aspect: float) -> None:
    """Put the camera at a standard view (front / three_quarter / side) of the face."""
    from app.render import Camera

    st.camera = Camera.framed(st.face, view, aspect)
    st.view.view = view
    st.needs_redraw = True


def overlays(st: StudioState) -> tuple[str, ...]:
    """The overlay layers the view settings ask for (teach mode draws its own feature points)."""
    out: list[str] = []
    if st.view.show_muscles:
        out += ["muscles", "zones", "sphincters"]
    if st.view.show_points and not st.teach.active:
        out.append("points")
    return tuple(out)


def draw_viewport(st: StudioState, size: tuple[int, int], live: bool) -> None:
    """Bring ``st.tex`` up to date for a viewport of ``size`` (w, h) pixels; ``live``: a gesture is in
    progress (a widget held or playback). Needs ``st.renderer``; frames the camera if there is none."""
    assert st.renderer is not None and st.gl is not None
    if st.camera is None:
        frame_camera(st, st.view.view, size[0] / size[1])
    assert st.camera is not None
    # 1. Redraw only when anything visible changed: the shown state, the size, the resolution, the
    # highlighted muscle (or the camera and overlays, which set needs_redraw themselves).
    r = st.current_state()
    key = r.tobytes()
    if key != st.drawn_state:
        st.needs_redraw = True
    if size != st.fb_size:
        st.fb_size = size
        st.needs_redraw = True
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
    # In rig mode the markers snap to the vertex under the mouse: the full mesh's own, so the full mesh.
    use_proxy = (st.view.lod and not st.view.wireframe and not st.rig.active and live and proxy is not None
                 and (st.needs_redraw or st.tex is None))
    if not live and st.drawn_by == "proxy":
        st.needs_redraw = True
    fr = proxy if use_proxy and proxy is not None else st.renderer
    which = "proxy" if use_proxy else "full"
    fr.passes = pass_mode(st)  # a change of the setting deforms again (FaceRenderer.passes)
    if st.needs_redraw or st.tex is None:
        # Deform only when the state differs from this renderer's last one (then it runs in draw()).
        if fr.update(r):
            st.deforms += 1
        st.render_scale = scale
        draw_size = (max(16, int(size[0] * scale)), max(16, int(size[1] * scale)))
        fr.wrinkles = st.view.wrinkles
        st.tex = fr.draw(st.camera, draw_size, overlays=overlays(st), wireframe=st.view.wireframe,
                         # teach: no picking mid-drag; rig: the drag itself picks (the picture is still)
                         pick=(st.teach.active and st.teach.dragging is None) or st.rig.active,
                         background=BACKGROUND, highlight=st.highlighted)
        st.gl.screen.use()  # or ImGui would draw into the renderer's framebuffer
        st.needs_redraw = False
        st.draws += 1
        st.drawn_by = which
        st.drawn_state = key
        st.lod_draws[which] += 1


def drawn_renderer(st: StudioState) -> FaceRenderer | None:
    """The renderer whose picture the viewport shows (it answers picks under the mouse)."""
    return st.proxy_renderer if st.drawn_by == "proxy" and st.proxy_renderer is not None else st.renderer


def viewport_image(st: StudioState) -> NDArray[np.uint8]:
    """The viewport as shown, drawn again with the full mesh at the viewport's full size (whatever
    resolution the last interactive frame used): (H, W, 3) uint8, top row first."""
    if st.renderer is None or st.camera is None or st.gl is None or st.fb_size[1] <= 0:
        raise MienError("nothing drawn yet")
    st.renderer.update(st.current_state())
    st.renderer.wrinkles = st.view.wrinkles
    st.renderer.passes = pass_mode(st)
    st.renderer.draw(st.camera, st.fb_size, overlays=overlays(st), wireframe=st.view.wireframe,
                     background=BACKGROUND)
    st.gl.screen.use()
    st.needs_redraw = True
    return st.renderer.read_image()


__all__ = ["BACKGROUND", "draw_viewport", "drawn_renderer", "ensure_proxy_renderer", "frame_camera", "init_gl",
           "overlays", "pass_mode", "proxy_of", "rebuild_renderer", "release_gl", "viewport_image"]
