"""The studio window: runner params, docking layout, menus, files, autosave, shortcuts, popups.

``hello_imgui`` owns the window and the GL context; the renderer attaches to it in ``post_init``. The
docking layout is remembered in the user's config folder (``paths.layout_path()``), disabled in tests
and screenshots so they always see the default layout.

Files: New / Open / Save / Save as / Export / recent files, autosave and recovery are
:mod:`app.studio.actions` (the panels call them too; their names are re-exported here); the GL side is
:mod:`app.studio.scene`. This module only wires them to menus, shortcuts, popups and the window.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from imgui_bundle import hello_imgui, imgui, immapp

from facecore.errors import MienError

from . import paths, scene
from .actions import (
    AUTOSAVE_SECONDS,
    autosave,
    do_then,
    export,
    guard_unsaved,
    new_document,
    open_mesh,
    open_path,
    read_any,
    recover,
    remove_autosave,
    replace_document,
    save,
    save_face_files,
)
from .document import Document
from .panels import controls, curves, library, rig, teach, timeline, track, viewport
from .state import Popup, StudioState, load_face

TITLE = "Mien studio"
MESH_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".off", ".stl")  # facecore.meshio.MESH_FORMATS
#: Multisampling of the window's framebuffer. hello_imgui asks for 8 samples by default; ImGui anti-aliases
#: its own shapes and text (feathered edges, a glyph atlas) and the viewport is a texture, so samples buy
#: nothing visible, while on llvmpipe they cost about 15 ms of every 1280x720 frame. None: hello_imgui's
#: default.
WINDOW_SAMPLES: int | None = 0


# ------------------------------------------------------------------------------------------ shortcuts


def shortcuts(st: StudioState) -> None:
    io = imgui.get_io()
    if io.want_text_input or imgui.is_any_item_active():
        return
    k = imgui.Key
    ctrl, shift = io.key_ctrl, io.key_shift
    pressed = imgui.is_key_pressed
    if ctrl:
        if pressed(k.z, False):
            label = st.doc.redo() if shift else st.doc.undo()
            st.say(f"{'redo' if shift else 'undo'}: {label}" if label else "nothing to undo")
        elif pressed(k.y, False):
            label = st.doc.redo()
            st.say(f"redo: {label}" if label else "nothing to redo")
        elif pressed(k.s, False):
            if shift:
                st.popups.append(Popup("save_as", path_input=str(st.doc.path or Path.cwd() / "untitled.mien.yaml")))
            else:
                save(st)
        elif pressed(k.o, False):
            guard_unsaved(st, "open_dialog")
        elif pressed(k.n, False):
            guard_unsaved(st, "new")
        elif pressed(k.a, False):
            st.selected_keys = {(c, key.t) for c, ks in st.doc.keys.items() for key in ks}
        return
    if pressed(k.space, False):
        st.toggle_play()
    elif pressed(k.k, False):
        names = st.keyable_controls()
        if names:
            st.run("key.add", controls=names, t=st.play.time)
            st.say(f"keyed {len(names)} controls at {st.play.time:.2f} s")
    elif pressed(k.left_arrow):
        st.step(-1)
    elif pressed(k.right_arrow):
        st.step(1)
    elif pressed(k.home, False):
        st.set_time(0.0)
    elif pressed(k.end, False):
        st.set_time(st.doc.duration)
    elif pressed(k.delete, False) or pressed(k.backspace, False):
        timeline.delete_selection(st)


# --------------------------------------------------------------------------------------------- menus


def menus(st: StudioState) -> None:
    file_menu(st)
    view_menu(st)


def view_menu(st: StudioState) -> None:
    if imgui.begin_menu("View"):
        for name, label in viewport.VIEW_LABELS:
            if imgui.menu_item(f"{label} view", "", st.view.view == name)[0]:
                size = st.fb_size if st.fb_size[1] > 0 else (16, 9)
                scene.frame_camera(st, name, size[0] / size[1])
        c1, st.view.wireframe = imgui.menu_item("Wireframe", "", st.view.wireframe)
        c2, st.view.show_muscles = imgui.menu_item("Muscles", "", st.view.show_muscles)
        c3, st.view.show_points = imgui.menu_item("Feature points", "", st.view.show_points)
        if c1 or c2 or c3:
            st.needs_redraw = True
        if imgui.begin_menu("Deform on"):
            # Where the renderers' per-change passes run (app/render/cpu_passes.py): Auto picks the CPU on
            # a software rasteriser, where the emulated shaders are several times slower.
            auto = f"Auto ({scene.pass_mode(st).upper() if st.view.passes == 'auto' else 'by GL renderer'})"
            for mode, label in (("auto", auto), ("gpu", "GPU shaders"), ("cpu", "CPU")):
                if imgui.menu_item(label, "", st.view.passes == mode)[0]:
                    st.view.passes = mode
                    st.needs_redraw = True
            imgui.text_disabled(st.gl_renderer or "no GL context")
            imgui.end_menu()
        imgui.separator()
        rp = hello_imgui.get_runner_params()
        for w in rp.docking_params.dockable_windows:
            if imgui.menu_item(w.label, "", w.is_visible)[0]:
                w.is_visible = not w.is_visible
        if imgui.menu_item("Restore default layout", "", False)[0]:
            rp.docking_params.layout_reset = True
        imgui.end_menu()


def file_menu(st: StudioState) -> None:
    if imgui.begin_menu("File"):
        if imgui.menu_item("New", "Ctrl+N", False)[0]:
            guard_unsaved(st, "new")
        if imgui.menu_item("Open...", "Ctrl+O", False)[0]:
            guard_unsaved(st, "open_dialog")
        if imgui.begin_menu("Open recent", bool(st.recent)):
            for p in st.recent:
                if imgui.menu_item(p, "", False)[0]:
                    guard_unsaved(st, f"open:{p}")
            imgui.end_menu()
        if imgui.menu_item("Open mesh...", "", False)[0]:
            guard_unsaved(st, "open_mesh_dialog")
        imgui.separator()
        if imgui.menu_item("Save", "Ctrl+S", False)[0]:
            save(st)
        if imgui.menu_item("Save as...", "Ctrl+Shift+S", False)[0]:
            st.popups.append(Popup("save_as", path_input=str(st.doc.path or Path.cwd() / "untitled.mien.yaml")))
        if imgui.menu_item("Save face...", "", False, rig.live(st))[0]:
            rig.ask_save_face(st)
        imgui.separator()
        if imgui.begin_menu("Export"):
            base = (st.doc.path.parent if st.doc.path else Path.cwd()) / st.doc.name
            for label, suffix in (("glTF with morph targets (.glb)...", ".glb"), ("Motion CSV (.csv)...", ".csv"),
                                  ("Viewport picture (.png)...", ".png")):
                if imgui.menu_item(label, "", False)[0]:
                    st.popups.append(Popup("export", path_input=str(base) + suffix))
            imgui.end_menu()
        imgui.separator()
        if imgui.menu_item("Quit", "", False)[0]:
            guard_unsaved(st, "quit")
        imgui.end_menu()
    if imgui.begin_menu("Edit"):
        u, r = st.doc.history.undo_label(), st.doc.history.redo_label()
        if imgui.menu_item(f"Undo {u or ''}", "Ctrl+Z", False, u is not None)[0]:
            st.doc.undo()
        if imgui.menu_item(f"Redo {r or ''}", "Ctrl+Shift+Z", False, r is not None)[0]:
            st.doc.redo()
        imgui.separator()
        if imgui.menu_item("Select all keys", "Ctrl+A", False)[0]:
            st.selected_keys = {(c, key.t) for c, ks in st.doc.keys.items() for key in ks}
        if imgui.menu_item("Key pose", "K", False)[0]:
            teach.record_keys(st)
        if imgui.menu_item("Reset pose", "", False)[0]:
            st.run("controls.reset")
        imgui.end_menu()
    if imgui.begin_menu("Playback"):
        if imgui.menu_item("Play / pause", "Space", st.play.playing)[0]:
            st.toggle_play()
        _, st.play.loop = imgui.menu_item("Loop", "", st.play.loop)
        if imgui.menu_item("Step back", "Left", False)[0]:
            st.step(-1)
        if imgui.menu_item("Step forward", "Right", False)[0]:
            st.step(1)
        imgui.end_menu()


def status_bar(st: StudioState) -> None:
    if st.status_bg is not None:  # one layer of the window background, as before flat_backgrounds
        pos, size = imgui.get_window_pos(), imgui.get_window_size()
        imgui.get_window_draw_list().add_rect_filled(pos, imgui.ImVec2(pos.x + size.x, pos.y + size.y),
                                                     imgui.color_convert_float4_to_u32(imgui.ImVec4(*st.status_bg)))
    doc = st.doc
    name = doc.path.name if doc.path else doc.name
    times = list(st.frame_times)[-60:]
    ms = sorted(times)[len(times) // 2] if times else 0.0
    speed = "" if st.screenshot_mode else f"{ms:.1f} ms/frame  |  "
    imgui.text(f"{name}{' *' if doc.dirty else ''}  |  t = {st.play.time:.2f} s / {doc.duration:.2f} s  |  "
               f"{speed}{st.status if time.perf_counter() - st.status_time < 8 else ''}")


# --------------------------------------------------------------------------------------------- popups


def popups(st: StudioState) -> None:
    if not st.popups:
        return
    p = st.popups[0]
    title = {"message": "Message", "unsaved": "Unsaved changes", "recover": "Recover",
             "open": "Open", "save_as": "Save as", "export": "Export", "open_mesh": "Open mesh",
             "save_face": "Save face"}[p.kind] + "###mien_popup"
    if not imgui.is_popup_open("###mien_popup"):
        imgui.open_popup(title)
    imgui.set_next_window_size(imgui.ImVec2(560, 0))
    if not imgui.begin_popup_modal(title, None, imgui.WindowFlags_.always_auto_resize)[0]:
        return
    done = False
    if p.kind == "message":
        imgui.text_wrapped(p.text)
        done = imgui.button("OK##popup_ok", imgui.ImVec2(120, 0))
    elif p.kind == "unsaved":
        imgui.text(p.text)
        imgui.text("Save them first?")
        if imgui.button("Save##popup_save"):
            done = True
            if save(st) and p.then:
                do_then(st, p.then)
        imgui.same_line()
        if imgui.button("Discard##popup_discard"):
            done = True
            if p.then:
                do_then(st, p.then)
        imgui.same_line()
        done |= imgui.button("Cancel##popup_cancel")
    elif p.kind == "recover":
        imgui.text_wrapped(p.text)
        if imgui.button("Recover##popup_recover"):
            done = True
            recover(st)
        imgui.same_line()
        if imgui.button("Discard##popup_discard"):
            done = True
            remove_autosave()
    elif p.kind in ("open", "save_as", "export", "open_mesh", "save_face"):
        imgui.text("File path:" if p.kind != "open_mesh" else "Mesh (OBJ, PLY, GLB, glTF, OFF, STL):")
        imgui.set_next_item_width(540)
        enter, p.path_input = imgui.input_text("##popup_path", p.path_input,
                                               imgui.InputTextFlags_.enter_returns_true)
        folder = Path(p.path_input).expanduser()
        folder = folder if folder.is_dir() else folder.parent
        if folder.is_dir():
            imgui.begin_child("##popup_files", imgui.ImVec2(540, 180), imgui.ChildFlags_.borders)
            try:
                entries = sorted(folder.iterdir(), key=lambda e: (not e.is_dir(), e.name.lower()))
            except OSError:
                entries = []
            if imgui.selectable("..##up", False)[0]:
                p.path_input = str(folder.parent)
            for e in entries[:300]:
                wanted = MESH_SUFFIXES if p.kind == "open_mesh" else (".yaml", ".yml")
                if e.name.startswith(".") or not (e.is_dir() or e.suffix.lower() in wanted):
                    continue
                if imgui.selectable(e.name + ("/" if e.is_dir() else ""), False)[0]:
                    p.path_input = str(e)
            imgui.end_child()
        if p.kind == "open_mesh":
            imgui.text("Landmarks file (optional: without it, or for the points it lacks, the detector's):")
            imgui.set_next_item_width(540)
            _, st.rig.landmarks_input = imgui.input_text("##popup_landmarks", st.rig.landmarks_input)
        verb = {"open": "Open", "save_as": "Save", "export": "Export", "open_mesh": "Open",
                "save_face": "Save"}[p.kind]
        if imgui.button(f"{verb}##popup_go") or enter:
            target = Path(p.path_input).expanduser()
            if target.is_dir():
                p.path_input = str(target) + os.sep
            else:
                done = True
                if p.kind == "open":
                    open_path(st, target)
                elif p.kind == "open_mesh":
                    open_mesh(st, target, st.rig.landmarks_input or None)
                elif p.kind == "save_face":
                    save_face_files(st, target)
                elif p.kind == "export":
                    export(st, target)
                else:
                    save(st, target)
        imgui.same_line()
        done |= imgui.button("Cancel##popup_cancel")
    if done:
        # The popup acted; a new one it queued (a message) shows next frame.
        st.popups.remove(p)
        imgui.close_current_popup()
    imgui.end_popup()


# ------------------------------------------------------------------------------------------ the runner


def make_runner_params(st: StudioState, *, size: tuple[int, int] = (1600, 1000), remember_layout: bool = True,
                       extra_gui: Callable[[], None] | None = None) -> hello_imgui.RunnerParams:
    """Runner params for the studio on ``st``: window, docking layout, menus, status bar, callbacks."""
    rp = hello_imgui.RunnerParams()
    rp.app_window_params.window_title = TITLE
    rp.app_window_params.window_geometry.size = size
    rp.app_window_params.restore_previous_geometry = remember_layout
    rp.imgui_window_params.default_imgui_window_type = \
        hello_imgui.DefaultImGuiWindowType.provide_full_screen_dock_space
    rp.imgui_window_params.enable_viewports = False
    rp.imgui_window_params.show_menu_bar = True
    rp.imgui_window_params.show_menu_app = False
    rp.imgui_window_params.show_menu_view = False  # our View menu comes after File and Edit
    rp.imgui_window_params.show_status_bar = True
    rp.imgui_window_params.remember_status_bar_settings = False
    rp.imgui_window_params.show_status_fps = False
    if WINDOW_SAMPLES is not None:
        rp.renderer_backend_options.open_gl_options.anti_aliasing_samples = WINDOW_SAMPLES
    if remember_layout:
        rp.ini_folder_type = hello_imgui.IniFolderType.absolute_path
        paths.config_dir().mkdir(parents=True, exist_ok=True)
        rp.ini_filename = str(paths.layout_path())
    else:
        rp.ini_disable = True
    # Idle at a low rate when nothing happens; playback turns idling off (see pre_new_frame).
    rp.fps_idling.fps_idle = 12.0
    rp.fps_idling.enable_idling = True

    # 1. Docking: viewport in the middle, controls left, timeline + curves below, library + teach right.
    rp.docking_params.docking_splits = [
        hello_imgui.DockingSplit("MainDockSpace", "LeftSpace", imgui.Dir.left, 0.27),
        hello_imgui.DockingSplit("MainDockSpace", "BottomSpace", imgui.Dir.down, 0.34),
        hello_imgui.DockingSplit("MainDockSpace", "RightSpace", imgui.Dir.right, 0.28),
    ]

    def win(label: str, space: str, fn: Callable[[StudioState], None]) -> hello_imgui.DockableWindow:
        w = hello_imgui.DockableWindow(label, space, lambda: _guarded(st, label, fn))
        w.remember_is_visible = remember_layout
        return w

    rp.docking_params.dockable_windows = [
        win("Viewport", "MainDockSpace", viewport.viewport_panel),
        win("Controls", "LeftSpace", controls.controls_panel),
        win("Timeline", "BottomSpace", timeline.timeline_panel),
        win("Curves", "BottomSpace", curves.curves_panel),
        win("Library", "RightSpace", library.library_panel),
        win("Teach", "RightSpace", teach.teach_panel),
        win("Rig", "RightSpace", rig.rig_panel),
        win("Track", "RightSpace", track.track_panel),
    ]

    # 2. Callbacks.
    def post_init() -> None:
        try:
            scene.init_gl(st)
        except Exception as e:  # no GL 3.3: the studio still opens and says why
            st.error(f"OpenGL: {e}")
        if not st.screenshot_mode and paths.autosave_path().exists():
            st.popups.append(Popup("recover", f"Mien found unsaved work from a session that ended without "
                                              f"closing ({paths.autosave_path()}). Recover it?"))

    def before_exit() -> None:
        if st.exit_confirmed or not st.doc.dirty:
            remove_autosave()
        else:
            autosave(st, force=True)
        track.release(st)
        scene.release_gl(st)

    def pre_new_frame() -> None:
        flat_backgrounds(rp, st)
        st.frame_tick()
        st.panel_log.append(dict(st.panel_ms))
        st.panel_ms.clear()  # a panel hidden behind a tab is not run: no stale time for it
        st.tick()
        rp.fps_idling.enable_idling = st.allow_idling and not st.play.playing

    def show_gui() -> None:
        st.run_gui_calls()
        shortcuts(st)
        popups(st)
        autosave(st)
        if extra_gui is not None:
            extra_gui()

    def confirm_exit() -> bool:
        # Called before NewFrame: no ImGui here. Ask in a popup and exit from there.
        if st.doc.dirty and not st.exit_confirmed:
            st.popups.append(Popup("unsaved", f"'{st.doc.name}' has unsaved changes.", then="quit"))
            return False
        return True

    rp.callbacks.post_init = post_init
    rp.callbacks.before_exit = before_exit
    rp.callbacks.pre_new_frame = pre_new_frame
    rp.callbacks.show_gui = show_gui
    rp.callbacks.show_menus = lambda: menus(st)
    rp.callbacks.show_status = lambda: status_bar(st)
    rp.callbacks.confirm_exit = confirm_exit
    return rp


def flat_backgrounds(rp: hello_imgui.RunnerParams, st: StudioState) -> None:
    """Paint the window background once, as the clear colour, instead of once per window.

    On llvmpipe every blended pixel costs (about 6 ms per 1280x720 layer on 2 cores), and the full-screen
    dock space plus the docked panels painted the same translucent ``WindowBg`` over the whole window
    twice every frame: half of an idle frame. With ``WindowBg`` transparent ImGui emits no background
    quads at all (``AddRectFilled`` skips alpha 0), and the clear colour is set to exactly what the two
    layers blended to, so the picture is unchanged. A panel that is not docked paints its own background
    (:func:`_guarded`), and ImPlot's plot background, which defaults to ``WindowBg``, is set explicitly.
    Runs before every frame and does nothing once applied (a theme reloaded later is handled again).
    """
    style = imgui.get_style()
    c = style.color_(imgui.Col_.window_bg)
    if c.w == 0.0:
        return
    clear = rp.imgui_window_params.background_color
    a = float(c.w)
    under = [float(clear.x), float(clear.y), float(clear.z)]
    layers: list[tuple[float, float, float, float]] = []
    for _layer in range(2):  # the dock space's host window, then the docked panel on top
        under = [a * float(u) + (1.0 - a) * v for u, v in zip((c.x, c.y, c.z), under, strict=True)]
        layers.append((under[0], under[1], under[2], 1.0))
    st.window_bg = (float(c.x), float(c.y), float(c.z), a)
    st.status_bg = layers[0]  # the status bar lay over the host window only
    rp.imgui_window_params.background_color = imgui.ImVec4(under[0], under[1], under[2], 1.0)
    try:
        from imgui_bundle import implot

        implot.get_style().set_color_(implot.Col_.plot_bg, imgui.ImVec4(c.x, c.y, c.z, a))
    except Exception:  # no ImPlot context (yet): its plots then show the frame colour behind them
        pass
    style.set_color_(imgui.Col_.window_bg, imgui.ImVec4(c.x, c.y, c.z, 0.0))


def _own_background(st: StudioState) -> None:
    """A floating (undocked) panel paints the background :func:`flat_backgrounds` took from it."""
    if st.window_bg is None or imgui.is_window_docked():
        return
    pos, size = imgui.get_window_pos(), imgui.get_window_size()
    top = pos.y + imgui.get_frame_height()  # below the title bar, drawn already
    imgui.get_window_draw_list().add_rect_filled(imgui.ImVec2(pos.x, top), imgui.ImVec2(pos.x + size.x, pos.y + size.y),
                                                 imgui.color_convert_float4_to_u32(imgui.ImVec4(*st.window_bg)))


def _guarded(st: StudioState, label: str, fn: Callable[[StudioState], None]) -> None:
    """Run one panel; a bug in a panel becomes a message instead of taking the studio down."""
    t0 = time.perf_counter()
    _own_background(st)
    try:
        fn(st)
    except MienError as e:
        st.error(str(e))
    except Exception as e:
        if os.environ.get("MIEN_STUDIO_RAISE"):
            raise
        st.error(f"{label}: internal error: {e.__class__.__name__}: {e}")
    finally:
        st.panel_ms[label] = (time.perf_counter() - t0) * 1000.0


@contextlib.contextmanager
def window_gl() -> Iterator[None]:
    """Let the window's GLX context become current on this thread, then give back the EGL one.

    libglvnd allows one client API's context current per thread: if a headless EGL context (``mien
    render`` code, GL tests) is current when GLFW makes its GLX context current, X answers BadAccess and
    Xlib ends the process. So the EGL context is released for the window's lifetime and made current again
    afterwards, so the code that owns it carries on as before.
    """
    egl = None
    saved = None
    try:
        egl = ctypes.CDLL("libEGL.so.1")
        for fn in ("eglGetCurrentContext", "eglGetCurrentDisplay"):
            getattr(egl, fn).restype = ctypes.c_void_p
        egl.eglGetCurrentSurface.restype = ctypes.c_void_p
        egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
        egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
        egl.eglMakeCurrent.restype = ctypes.c_uint
        current = egl.eglGetCurrentContext()
        if current:
            egl_draw, egl_read = 0x3059, 0x305A  # EGL_DRAW, EGL_READ
            saved = (egl.eglGetCurrentDisplay(), egl.eglGetCurrentSurface(egl_draw),
                     egl.eglGetCurrentSurface(egl_read), current)
            egl.eglMakeCurrent(saved[0], None, None, None)
    except (OSError, AttributeError):
        egl = None  # no libEGL: nothing can be current
    try:
        yield
    finally:
        if egl is not None and saved is not None:
            egl.eglMakeCurrent(*saved)


def open_window(run_once: Callable[[], object], tries: int = 4) -> None:
    """Call ``run_once`` (one ``immapp.run`` of a window), again if GLFW could not open the display.

    Under Xvfb, opening the display now and then fails just after the process closed its previous window
    (about one window in fifteen, back to back, once frames are fast); a moment later it opens. A missing
    display fails every try and the error is raised as before; with no display named at all nothing is
    tried (GLFW would print a screen of errors first)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("glfwInit: no display (DISPLAY and WAYLAND_DISPLAY are not set)")
    for attempt in range(tries):
        try:
            with _signals_kept():
                run_once()
            return
        except RuntimeError as e:
            if "glfwInit" not in str(e) or attempt == tries - 1:
                raise
            time.sleep(0.2 * (attempt + 1))


#: Signals whose handling a window run may take over and must give back.
_KEPT_SIGNALS = ("SIGPIPE", "SIGSEGV", "SIGABRT", "SIGBUS", "SIGFPE", "SIGILL")


@contextlib.contextmanager
def _signals_kept() -> Iterator[None]:
    """Run a window with the process's signal handling given back afterwards. imgui's test engine
    (the GUI tests, ``python -m app.studio.guide``) installs a crash handler for SIGPIPE, SIGSEGV and others
    that crashes once the engine is gone: the next write to a closed pipe (a dataset worker that has
    just exited) then killed the process instead of raising BrokenPipeError. Each disposition is saved
    and restored whole by sigaction(2) into an opaque buffer (no struct layout to get wrong)."""
    if os.name != "posix":  # no sigaction (Windows; ctypes.CDLL(None) is a TypeError there): nothing to keep
        yield
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        sigaction = libc.sigaction
        sigaction.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    except (OSError, AttributeError):  # a libc without it: nothing to keep
        yield
        return
    saved = []
    for name in _KEPT_SIGNALS:
        num = getattr(signal, name, None)
        if num is None:
            continue
        buf = ctypes.create_string_buffer(512)  # larger than any libc's struct sigaction
        if sigaction(int(num), None, buf) == 0:
            saved.append((int(num), buf))
    try:
        yield
    finally:
        for num, buf in saved:
            sigaction(num, buf, None)


def add_ons() -> immapp.AddOnsParams:
    return immapp.AddOnsParams(with_implot=True)


def make_state(file: str | None = None, face_path: str | None = None, *, screenshot_mode: bool = False
               ) -> StudioState:
    """The app state for ``mien studio [FILE] [--face FACE]``: errors in FILE become a message."""
    face = load_face(face_path)
    st = StudioState(Document(face, face_path), screenshot_mode=screenshot_mode)
    st.recent = paths.load_recent()
    if file:
        open_path(st, file)
        if face_path is not None and st.doc.face_path is None:
            # A file made for the built-in head, opened with --face: it is for that face now.
            st.doc.attach_face(face, face_path)
    return st


def run(file: str | None = None, face_path: str | None = None, size: tuple[int, int] = (1600, 1000)) -> int:
    st = make_state(file, face_path)
    with window_gl():
        open_window(lambda: immapp.run(make_runner_params(st, size=size), add_ons()))
    return 0


def screenshot(out: str | os.PathLike[str], file: str | None = None, face_path: str | None = None,
               frames: int = 8, size: tuple[int, int] = (1600, 1000), at_time: float | None = None,
               setup: Callable[[StudioState], None] | None = None) -> StudioState:
    """Open the studio, render ``frames`` frames, save a PNG of the window to ``out`` and close.

    ``at_time``: put the playhead there first (a unit's expression is at its end, not at 0); a negative
    value means the end of the document."""
    import numpy as np
    from PIL import Image

    st = make_state(file, face_path, screenshot_mode=True)
    if at_time is not None:
        st.set_time(st.doc.duration if at_time < 0 else at_time)
    count = {"n": 0}

    def extra() -> None:
        if count["n"] == 0 and setup is not None:
            setup(st)
        count["n"] += 1
        if count["n"] >= frames:
            hello_imgui.get_runner_params().app_shall_exit = True

    rp = make_runner_params(st, size=size, remember_layout=False, extra_gui=extra)
    rp.fps_idling.enable_idling = False
    with window_gl():
        open_window(lambda: immapp.run(rp, add_ons()))
    img = np.asarray(hello_imgui.final_app_window_screenshot())
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(img[..., :3])).save(out)
    return st


__all__ = ["AUTOSAVE_SECONDS", "autosave", "do_then", "export", "guard_unsaved", "make_runner_params", "make_state",
           "new_document", "open_mesh", "open_path", "open_window", "read_any", "recover", "remove_autosave",
           "replace_document", "run", "save", "save_face_files", "screenshot"]
