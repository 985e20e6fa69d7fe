"""Track: open a face video (or an image folder), scrub it with the detected feature points drawn on the
frame, the character following; Record writes the tracked curves onto the timeline as keys.

Tracking runs ``mien track``'s pipeline (:mod:`app.track.pipeline`) on a background thread (the detector
runs in its own process anyway); the panel polls it. Scrubbing puts the tracked state of the frame into
the pose with ``controls.set`` (one slider gesture is one undo step); Record is one ``keys.replace`` from
the playhead on (one undo step), on the controls the clip moves. The Webcam button records a take from
the first camera (the landmark worker's OpenCV) and tracks it like a video; it is greyed out, with the
reason, where no camera exists.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from imgui_bundle import imgui

import facecore as fc
from facecore.errors import MienError

from ..state import StudioState

if TYPE_CHECKING:
    from app.track.pipeline import Tracked

#: Frames shown in the panel are scaled to this width (pixels).
DISPLAY_WIDTH = 320
#: A control is recorded when the clip moves it by more than this fraction of its range.
RECORD_MIN_MOTION = 0.005
#: The webcam the Webcam button records from, and how long a take is (seconds).
CAMERA = 0
CAMERA_TAKE_S = 10.0
#: Keys kept where linear interpolation reproduces the samples within this (range-scaled) tolerance.
RECORD_TOLERANCE = 0.002


@dataclass
class TrackSession:
    """The panel's session (not saved): the video, the tracked result, the frame shown."""

    path_input: str = ""
    fov_deg: float = 50.0  # the camera's vertical field of view (mien track --fov)
    source: str | None = None
    busy: bool = False
    message: str = ""
    result: Tracked | None = None
    frames: list[np.ndarray] = field(default_factory=list)  # display frames (h, w, 3) uint8
    scale: float = 1.0  # display pixels per source pixel
    frame: int = 0
    texture: Any = None  # moderngl.Texture of the frame shown
    texture_frame: int = -1
    thread: threading.Thread | None = None
    box: dict[str, Any] = field(default_factory=dict)
    takes: Any = None  # tempfile.TemporaryDirectory holding the last webcam take (shown until the next)


def session(st: StudioState) -> TrackSession:
    if st.track is None:
        st.track = TrackSession()
    out: TrackSession = st.track
    return out


def camera_reason() -> str | None:
    """None where the first camera may exist, else why the webcam cannot be used (one line)."""
    from app.track.stream import camera_reason as reason

    return reason(CAMERA)


def _display_frames(path: str, fps: float | None) -> tuple[list[np.ndarray], float]:
    """The source's frames scaled to :data:`DISPLAY_WIDTH`, and the scale."""
    from PIL import Image

    p = Path(path)
    if p.is_dir():
        names = sorted(f for f in p.iterdir() if f.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp"))
        images = (np.asarray(Image.open(f).convert("RGB")) for f in names)
    else:
        import imageio.v2 as iio

        images = (np.asarray(f)[..., :3] for f in iio.get_reader(str(p), format="FFMPEG"))
    out, scale = [], 1.0
    for img in images:
        h, w = img.shape[:2]
        scale = DISPLAY_WIDTH / w
        out.append(np.asarray(Image.fromarray(img).resize((DISPLAY_WIDTH, max(1, round(h * scale))))))
    return out, scale


def open_video(st: StudioState, path: str) -> None:
    """Start tracking ``path`` onto the document's face (in the background; the panel shows progress)."""
    path = path.strip()
    if not path:
        session(st).message = "give a video file or an image folder"
        return
    _start(st, path, None)


def open_camera(st: StudioState, index: int = CAMERA, seconds: float = CAMERA_TAKE_S) -> None:
    """Record a ``seconds`` take from camera ``index``, then track it like a video (in the background)."""
    reason = camera_reason() if index == CAMERA else None
    if reason is not None:
        session(st).message = reason
        return
    _start(st, f"camera {index}", (index, seconds))


def _start(st: StudioState, path: str, camera: tuple[int, float] | None) -> None:
    s = session(st)
    if s.busy:
        return
    face = st.face
    fov = float(s.fov_deg)
    s.busy, s.message, s.source, s.box = True, "", path, {}
    box = s.box
    if camera is not None:
        import tempfile

        if s.takes is not None:
            s.takes.cleanup()
        s.takes = tempfile.TemporaryDirectory(prefix="mien-camera-")
    folder = None if s.takes is None else s.takes.name

    def work() -> None:
        from app.track.pipeline import track, track_camera

        try:
            if camera is None:
                res, video = track(path, face, fov_deg=fov), path
            else:
                assert folder is not None
                res = track_camera(camera[0], face, camera[1], folder=folder, fov_deg=fov)
                video = str(Path(folder) / f"camera-{camera[0]}.mp4")
            frames, scale = _display_frames(video, None)
            box["result"] = (res, frames, scale)
        except MienError as e:
            box["error"] = str(e)
        except Exception as e:  # a bug or a codec problem: a message, not a dead panel
            box["error"] = f"{path}: {e.__class__.__name__}: {e}"

    s.thread = threading.Thread(target=work, name="mien-track", daemon=True)
    s.thread.start()


def poll(st: StudioState) -> None:
    """Take the background result once it is there."""
    s = session(st)
    if not s.busy or s.thread is None or s.thread.is_alive():
        return
    s.busy = False
    if "error" in s.box:
        s.message = s.box["error"]
        return
    res, frames, scale = s.box["result"]
    s.result, s.frames, s.scale, s.frame = res, frames[:len(res.states)], scale, 0
    s.texture_frame = -1
    s.message = ""


def show_frame(st: StudioState, k: int) -> None:
    """Put tracked frame ``k``'s state into the pose (inside the caller's gesture)."""
    s = session(st)
    if s.result is None:
        return
    s.frame = int(np.clip(k, 0, len(s.result.states) - 1))
    r = s.result.states[s.frame]
    st.run("controls.set", values={n: float(r[i]) for i, n in enumerate(fc.NAMES)})
    st.needs_redraw = True


def recorded_controls(res: Tracked) -> list[str]:
    span = np.ptp(res.states, axis=0) / fc.SPAN
    return [n for i, n in enumerate(fc.NAMES) if span[i] > RECORD_MIN_MOTION]


def record(st: StudioState) -> None:
    """The tracked curves as keys from the playhead on (one undo step)."""
    from app.studio.model import Key
    from facecore.motion import Motion, simplify

    s = session(st)
    if s.result is None:
        return
    res = s.result
    names = recorded_controls(res)
    if not names:
        st.say("nothing moved in the tracked clip")
        return
    t0 = st.play.time
    times = res.unit.times
    keys: dict[str, list[Key]] = {}
    for n in names:
        i = fc.INDEX[n]
        one = np.zeros((len(times), fc.N_CONTROLS))
        one[:, i] = res.states[:, i]
        m = simplify(Motion(times, one, "linear"), RECORD_TOLERANCE) if len(times) > 2 else Motion(times, one)
        keys[n] = [Key(float(t0 + t), float(v)) for t, v in zip(m.times, m.values[:, i], strict=True)]
    st.run("keys.replace", keys=keys)
    st.say(f"recorded {len(names)} controls, {sum(len(v) for v in keys.values())} keys from {t0:.2f} s")


def _texture(st: StudioState, s: TrackSession) -> Any:
    """The GL texture of the frame shown (made on first use, rewritten when the frame changes)."""
    if st.gl is None or not s.frames:
        return None
    img = np.ascontiguousarray(s.frames[s.frame])
    h, w = img.shape[:2]
    if s.texture is not None and s.texture.size != (w, h):
        s.texture.release()
        s.texture = None
    if s.texture is None:
        s.texture = st.gl.texture((w, h), 3, img.tobytes())
        s.texture_frame = s.frame
    elif s.texture_frame != s.frame:
        s.texture.write(img.tobytes())
        s.texture_frame = s.frame
    return s.texture


def track_panel(st: StudioState) -> None:
    s = session(st)
    poll(st)
    imgui.set_next_item_width(-90)
    _, s.path_input = imgui.input_text("##track_path", s.path_input)
    if imgui.is_item_hovered():
        imgui.set_tooltip("a video file (MP4, MOV, ...) or a folder of images in name order")
    imgui.same_line()
    imgui.begin_disabled(s.busy)
    if imgui.button("Open##track_open"):
        open_video(st, s.path_input)
    imgui.end_disabled()
    imgui.set_next_item_width(120)
    _, fov = imgui.input_float("camera FOV##track_fov", s.fov_deg, 1.0, 5.0, "%.0f deg")
    s.fov_deg = float(np.clip(fov, 5.0, 150.0))
    if imgui.is_item_hovered():
        imgui.set_tooltip("the camera's vertical field of view (about 50 for a webcam or a phone); the "
                          "perspective it implies is taken out of the points")
    imgui.same_line()
    reason = camera_reason()
    imgui.begin_disabled(reason is not None or s.busy)
    if imgui.button("Webcam##track_webcam"):
        open_camera(st)
    imgui.end_disabled()
    if reason is None and imgui.is_item_hovered(imgui.HoveredFlags_.allow_when_disabled):
        imgui.set_tooltip(f"Record a {CAMERA_TAKE_S:g} s take from camera {CAMERA} and track it (start with a "
                          f"relaxed face, looking into the lens)")
    if reason is not None:
        imgui.same_line()
        imgui.push_text_wrap_pos(0.0)
        imgui.text_disabled(reason)
        imgui.pop_text_wrap_pos()
    if s.busy and (s.source or "").startswith("camera "):
        imgui.text(f"Recording {CAMERA_TAKE_S:g} s from {s.source}, then tracking it ...")
    elif s.busy:
        imgui.text(f"Tracking {Path(s.source or '').name} ... (the detector runs in its own process)")
    if s.message:
        imgui.text_colored(imgui.ImVec4(1.0, 0.55, 0.1, 1.0), s.message)
    res = s.result
    if res is None:
        if not s.busy and not s.message:
            imgui.text_wrapped("Open a face video to track it onto this face (mien track does the same "
                               "from the command line).")
        return
    tex = _texture(st, s)
    if tex is not None:
        w, h = tex.size
        avail = max(64.0, imgui.get_content_region_avail().x)
        zoom = min(1.5, avail / w)
        origin = imgui.get_cursor_screen_pos()
        imgui.image(imgui.ImTextureRef(tex.glo), imgui.ImVec2(w * zoom, h * zoom))
        draw = imgui.get_window_draw_list()
        colour = imgui.get_color_u32(imgui.ImVec4(0.3, 0.9, 0.45, 1.0) if res.found[s.frame]
                                     else imgui.ImVec4(1.0, 0.55, 0.1, 1.0))
        for x, y in res.points_px[s.frame]:
            draw.add_circle_filled(imgui.ImVec2(origin.x + x * s.scale * zoom, origin.y + y * s.scale * zoom),
                                   2.0, colour)
    n = len(res.states)
    imgui.set_next_item_width(-1)
    changed, k = imgui.slider_int("##track_frame", s.frame, 0, n - 1, f"frame %d of {n}")
    if imgui.is_item_activated():
        st.doc.history.begin("track scrub")
    if changed:
        show_frame(st, k)
    if imgui.is_item_deactivated():
        st.doc.history.end()
    if imgui.button("Record##track_record"):
        record(st)
    if imgui.is_item_hovered():
        imgui.set_tooltip("Key the tracked curves on the timeline from the playhead on (one undo step)")
    prov = (res.unit.provenance or {}).get("track", {})
    seen = "" if res.found[s.frame] else "  (no face: bridged)"
    imgui.text(f"t = {res.times[s.frame]:.2f} s{seen}")
    imgui.text_wrapped(f"{n} frames at {prov.get('fps', 0):g} fps, face found in {n - res.bridged}, bridged "
                       f"{res.bridged}; neutral {res.neutral[0]:.2f}..{res.neutral[1]:.2f} s")


def release(st: StudioState) -> None:
    """Free the panel's GL texture (before the context goes)."""
    s = st.track
    if s is not None and s.texture is not None:
        s.texture.release()
        s.texture = None
    if s is not None and s.takes is not None and not s.busy:
        s.takes.cleanup()
        s.takes = None
