"""The studio's one app state: the document plus everything about the session that is not saved.

Panels read the document and the state and issue commands (:meth:`Document.run`); they keep no model state
of their own. What lives here and not in the document: the playhead and playback, selections, the camera
and overlays, the GL objects, teach mode's drag, rig mode's mesh and drag, the library's cache, messages, and
frame timing.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.errors import MienError
from facecore.face import Face

from .document import Document

if TYPE_CHECKING:  # the GL side's types; this module imports no GL (app.studio.scene fills these fields)
    import moderngl

    from app.render import Camera, FaceRenderer
    from facecore.lod import Proxy

    from .panels.library import Library

F64 = NDArray[np.float64]

STEP_FPS = 30.0  # arrow keys step one frame at this rate


def load_face(path: str | None) -> Face:
    """The face for ``path`` (None: the built-in head): the one resolver every command uses."""
    from app.faces import resolve_face

    return resolve_face(path)


@dataclass
class Playback:
    time: float = 0.0
    playing: bool = False
    loop: bool = True
    speed: float = 1.0
    last_tick: float = 0.0  # perf_counter of the last advanced frame


@dataclass
class ViewSettings:
    view: str = "front"
    wireframe: bool = False
    show_muscles: bool = False
    show_points: bool = False
    wrinkles: bool = True  # the wrinkle shading (FaceRenderer.wrinkles)
    # Resolution factor of the viewport while a widget is dragged or playback runs (1 = always full). Half
    # resolution blurs the face as it moves for a few milliseconds (`mien bench`): full by default.
    interactive_scale: float = 1.0
    # Interactive level of detail (facecore.lod): while a gesture is live (a slider, point or camera drag,
    # playback) the viewport deforms and draws a proxy of the head with about `lod_vertices` vertices, a
    # subset of the mesh's own that deform exactly like them, and draws the full mesh once the gesture
    # ends. Meshes with fewer than `lod_min_vertices` vertices are always drawn in full, and so is the
    # wireframe (it is the mesh itself the animator is looking at then).
    lod: bool = True
    lod_vertices: int = 20000  # facecore.lod.DEFAULT_TARGET
    lod_min_vertices: int = 40000
    # Where the renderers deform: "auto" runs the per-change passes (deformation, normals, wrinkle
    # amplitudes) on the CPU when the window's OpenGL is a software rasteriser (Mesa's llvmpipe on a
    # machine without a GPU, where the emulated shaders take about 8x as long: app/render/cpu_passes.py)
    # and as shaders on a GPU; "gpu" and "cpu" force one (View > Deform on).
    passes: str = "auto"


@dataclass
class TeachState:
    active: bool = False
    solver: str = "lsq"
    hold_others: bool = True
    all_points: bool = False
    point: str | None = "8.3"
    dragging: str | None = None
    drag_origin: F64 | None = None  # world position of the dragged point when the drag began
    drag_start_state: F64 | None = None
    held: dict[str, F64] = field(default_factory=dict)
    residual: dict[str, float] = field(default_factory=dict)
    worst: float = 0.0
    last_solve_ms: float = 0.0
    # Pinned feature points: held strongly in every drag (not saved: a way of working, not the pose).
    pins: set[str] = field(default_factory=set)
    drag_target: F64 | None = None  # where the mouse asks the dragged point to be, this step
    drag_normal: F64 | None = None  # the surface normal at the dragged point (Shift-drag moves along it)
    drag_view: F64 | None = None  # the viewing direction of a screen-plane drag step (None: along the normal)
    # The last drag's miss, shown on the marker while the pose is the one the drag left: (fdp, target,
    # reached, metres, the state bytes it is valid for).
    gap: tuple[str, F64, F64, float, bytes] | None = None
    moved_controls: tuple[str, ...] = ()  # what the last drag step let move (its active set)


@dataclass
class RigState:
    """Rig mode: a mesh opened with File > Open mesh, its feature points corrected by dragging markers.

    The points themselves are the document's face's ``landmarks`` (FDP -> vertex index of the mesh file,
    whose vertex order the face keeps), so undo of a point move is undo of the face (``rig.point``). What
    lives here is what a refit needs and the face does not keep: the mesh file's own positions (file units
    and axes), triangles and surface, the landmarks file's units, parts and raw points."""

    active: bool = False  # the markers are drawn and draggable in the viewport
    mesh_path: str | None = None
    positions: F64 | None = None  # (V, 3) float64, the file's units and axes
    triangles: NDArray[np.int64] | None = None  # (F, 3) int64
    surface: Any = None  # facecore.face.Surface or None
    units: str | None = None
    parts: dict[str, int] = field(default_factory=dict)
    raw_points: dict[str, Any] = field(default_factory=dict)  # as read or detected (index or (3,) point)
    source: str = ""  # where the points came from, one line
    message: str = ""  # what is missing (no detector, detection failed), one line; "" when rigged
    face: Face | None = None  # the face the session rigged last (the rig is live while the document has it)
    landmarks_input: str = ""
    point: str | None = None  # the selected feature point
    dragging: str | None = None
    drag_vertex: int | None = None  # the vertex under the mouse during a drag (snapped)
    refit_ms: float = 0.0  # the last refit's wall time
    marker_cache: tuple[Any, F64] | None = None  # (key, (k, 3) marker positions as shown)


@dataclass
class Popup:
    """A modal question or message, shown by the app shell."""

    kind: str  # "message", "unsaved", "recover", "open", "save_as", "export", "open_mesh", "save_face"
    text: str = ""
    then: str | None = None  # for "unsaved": what to do after Save / Discard ("new", "open:<path>", "quit")
    path_input: str = ""


class StudioState:
    """Everything the panels share. One per window."""

    def __init__(self, doc: Document | None = None, *, screenshot_mode: bool = False) -> None:
        self.doc = doc if doc is not None else Document(load_face(None))
        if self.doc.face is None:
            self.doc.attach_face(load_face(self.doc.face_path), self.doc.face_path)
        self.play = Playback()
        self.view = ViewSettings()
        self.teach = TeachState()
        self.rig = RigState()
        self.track: Any = None  # the Track panel's session (app.studio.panels.track.TrackSession), on first use
        self.mirror = False
        self.hover_control: str | None = None  # the slider under the mouse: its muscle is highlighted
        self.filter_text = ""
        self.selected_keys: set[tuple[str, float]] = set()
        self.selected_clip: int | None = None
        self.curve_controls: list[str] = []  # shown in the curves panel
        self.drags: dict[int, Any] = {}  # widget id -> drag in progress (timeline keys and clips)
        self.popups: list[Popup] = []
        self.status = ""
        self.status_time = 0.0
        self.recent: list[str] = []
        self.screenshot_mode = screenshot_mode
        self.allow_idling = True  # hello_imgui may slow to a few frames a second when nothing happens
        self.quit_requested = False
        self.exit_confirmed = False
        # GL side, made and released by app.studio.scene (post_init, a new face, before_exit)
        self.gl: moderngl.Context | None = None
        self.gl_renderer = ""  # the window context's GL_RENDERER (scene.init_gl), e.g. "llvmpipe (LLVM 15...)"
        self.renderer: FaceRenderer | None = None
        self.proxy_renderer: FaceRenderer | None = None  # the level-of-detail proxy's renderer, once built
        self.proxy: tuple[Face, Proxy] | None = None  # (face, its facecore.lod.Proxy), once built
        self.drawn_by: str | None = None  # "full" or "proxy": which renderer drew the viewport's texture
        self.lod_draws = {"full": 0, "proxy": 0}
        self.camera: Camera | None = None
        self.tex: moderngl.Texture | None = None  # the viewport's picture (the drawing renderer's texture)
        self.fb_size: tuple[int, int] = (0, 0)
        self.needs_redraw = True
        self.render_scale = 1.0
        self.highlighted: str | None = None
        self.window_bg: tuple[float, float, float, float] | None = None  # see app.flat_backgrounds
        self.status_bg: tuple[float, float, float, float] | None = None
        self.drawn_state = b""  # the face state (bytes) the viewport's texture shows
        self.draws = 0  # viewport redraws, for the "idle viewport does not redraw" test
        self.deforms = 0
        self._cpu_positions: tuple[bytes, F64] | None = None
        # library
        self.library: Library | None = None
        # work that must run on the GUI thread (GL calls), queued by tests and tools from other threads
        self.gui_calls: list[tuple[Callable[[], Any], dict[str, Any]]] = []
        # timing
        self.frame_times: deque[float] = deque(maxlen=600)
        self.track_rect: str | None = None  # a control whose slider rectangle is recorded (benchmarks)
        self.item_rects: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {}
        self.panel_ms: dict[str, float] = {}  # time each panel took in the last frame
        self.panel_log: deque[dict[str, float]] = deque(maxlen=600)
        self._last_frame = time.perf_counter()
        self.autosave_revision = -1
        self.autosave_time = time.perf_counter()

    # 1. The face.
    @property
    def face(self) -> Face:
        """The document's face; the studio always attaches one (constructor, open, recover)."""
        face = self.doc.face
        assert face is not None, "the studio's document has no face attached"
        return face

    # 2. Messages.
    def say(self, text: str) -> None:
        """A one-line status message (shown in the status bar for a few seconds)."""
        self.status = text
        self.status_time = time.perf_counter()

    def error(self, text: str) -> None:
        """A message box: bad files and failed commands end up here, never as a crash."""
        self.popups.append(Popup("message", text))
        self.say(text)

    def run(self, name: str, /, **kwargs: Any) -> Any:
        """``doc.run`` with user errors turned into a message instead of an exception."""
        try:
            return self.doc.run(name, **kwargs)
        except MienError as e:
            self.error(str(e))
            return None

    # 3. Time.
    def set_time(self, t: float) -> None:
        """Move the playhead (clamped at 0); animated controls follow their curves (live edits are
        dropped)."""
        t = max(0.0, float(t))
        if t != self.play.time or self.doc.keys:
            self.play.time = t
            self.doc.sync_to_time(t)

    def step(self, frames: int) -> None:
        self.play.playing = False
        self.set_time(round(self.play.time * STEP_FPS + frames) / STEP_FPS)

    def toggle_play(self) -> None:
        self.play.playing = not self.play.playing
        self.play.last_tick = time.perf_counter()
        if self.play.playing and self.play.time >= self.doc.duration - 1e-9:
            self.set_time(0.0)

    def tick(self, now: float | None = None) -> None:
        """Advance playback by the wall time since the last tick (times the speed)."""
        now = time.perf_counter() if now is None else now
        if not self.play.playing:
            self.play.last_tick = now
            return
        dt = (now - self.play.last_tick) * self.play.speed
        self.play.last_tick = now
        t = self.play.time + dt
        end = self.doc.duration
        if t > end:
            if self.play.loop:
                t = t % end if end > 0 else 0.0
            else:
                t = end
                self.play.playing = False
        self.set_time(t)

    # 4. What is shown.
    def current_state(self) -> F64:
        """(39,) the face state the viewport shows now: the pose plus clips at the playhead."""
        return self.doc.shown(self.play.time)

    def positions(self) -> F64:
        """(V, 3) deformed positions of what is shown: read back from the renderer's buffer when there is
        one (what is on screen), else the CPU reference."""
        if self.renderer is not None:
            self.renderer.update(self.current_state())
            return np.asarray(self.renderer.positions(), dtype=np.float64)
        r = self.current_state()
        key = r.tobytes()
        if self._cpu_positions is None or self._cpu_positions[0] != key:
            self._cpu_positions = (key, fc.deform(self.face, r))
        return self._cpu_positions[1]

    # 5. GL work from another thread (the test engine runs tests in its own thread).
    def on_gui(self, fn: Callable[[], Any]) -> dict[str, Any]:
        """Queue ``fn`` to run on the GUI thread at the next frame; the returned dict gets ``result`` (or
        ``error``) once it ran."""
        box: dict[str, Any] = {}
        self.gui_calls.append((fn, box))
        return box

    def run_gui_calls(self) -> None:
        while self.gui_calls:
            fn, box = self.gui_calls.pop(0)
            try:
                box["result"] = fn()
            except Exception as e:  # handed back to the caller, which decides
                box["error"] = e

    # 6. Frame timing.
    def frame_tick(self) -> None:
        now = time.perf_counter()
        self.frame_times.append((now - self._last_frame) * 1000.0)
        self._last_frame = now

    def keyable_controls(self) -> list[str]:
        """What K keys: every animated control and every control away from rest."""
        pose = self.doc.pose
        return [n for i, n in enumerate(fc.NAMES) if n in self.doc.keys or pose[i] != 0.0]

    def open_path_default(self) -> str:
        return str(self.doc.path.parent) if self.doc.path else str(Path.cwd())
