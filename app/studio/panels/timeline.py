"""Timeline: transport (play / pause / loop / speed), a scrub bar with the playhead, a dope sheet of keys
per control, and tracks of clips (saved units with a start and an intensity).

There is no sequencer widget in imgui-bundle's Python bindings, so the sheet is drawn with the window's
draw list; every key is an ``invisible_button`` (``##key_<control>_<i>``, i in time order), every clip
one too (``##clip_<uid>``), the scrub bar ``##scrub``, a control's lane ``##lane_<control>`` and a clip
track ``##track_<n>``: tests and the test engine address them by name.

Keys: click selects (Ctrl-click adds or removes), drag moves the selection in time (snapped to frames,
Shift for free), double-click on a lane adds a key there, right-click a key for its interpolation or to
delete it, Delete removes the selection. Clips: drag to move (up and down changes track), the selected
clip's intensity and hold are edited below the tracks; a unit dragged from the library onto a track is
placed where it is dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from imgui_bundle import imgui

import facecore as fc

from ..model import INTERPOLATIONS, KEY_EPS, Key
from ..state import STEP_FPS, StudioState

Scale = Callable[[float], float]  # seconds -> lane x pixels (x_of), or back (t_of)

NAME_W = 190.0
ROW_H = 20.0
RULER_H = 24.0
KEY_W = 11.0
PAYLOAD = "MIEN_UNIT"

COL_LANE = imgui.IM_COL32(44, 47, 54, 255)
COL_LANE_ALT = imgui.IM_COL32(50, 53, 60, 255)
COL_KEY = imgui.IM_COL32(225, 190, 70, 255)
COL_KEY_MUSCLE = imgui.IM_COL32(110, 200, 120, 255)
COL_KEY_SEL = imgui.IM_COL32(255, 255, 255, 255)
COL_PLAYHEAD = imgui.IM_COL32(240, 80, 60, 255)
COL_CLIP = imgui.IM_COL32(70, 110, 170, 255)
COL_CLIP_SEL = imgui.IM_COL32(110, 160, 230, 255)
COL_TEXT = imgui.IM_COL32(230, 230, 230, 255)
COL_TICK = imgui.IM_COL32(140, 140, 150, 255)


@dataclass
class Drag:
    """A key or clip drag in progress: what moves and how far it has moved so far."""

    refs: list[tuple[str, float]] = field(default_factory=list)
    applied_dt: float = 0.0
    clip: int | None = None
    clip_start: float = 0.0
    clip_track: int = 0




def visible_range(st: StudioState) -> tuple[float, float]:
    return 0.0, max(2.0, st.doc.duration * 1.15 + 0.25)


def snap(t: float, free: bool) -> float:
    return t if free else round(t * STEP_FPS) / STEP_FPS


def rows(st: StudioState) -> list[str]:
    """Controls shown in the sheet: every animated one, then any away from rest (to key by double-click)."""
    doc = st.doc
    animated = doc.animated()
    pose = doc.pose
    extra = [n for i, n in enumerate(fc.NAMES) if n not in doc.keys and pose[i] != 0.0]
    return animated + extra


def delete_selection(st: StudioState) -> None:
    if st.selected_keys:
        refs = sorted(st.selected_keys)
        st.selected_keys.clear()
        st.run("key.delete", refs=refs)
    elif st.selected_clip is not None:
        uid = st.selected_clip
        st.selected_clip = None
        st.run("clip.delete", uids=[uid])


def _valid_selection(st: StudioState) -> None:
    """Drop selected keys that no longer exist (after undo, delete, open)."""
    keep = set()
    for c, t in st.selected_keys:
        if any(abs(k.t - t) <= KEY_EPS for k in st.doc.keys_of(c)):
            keep.add((c, t))
    st.selected_keys = keep
    if st.selected_clip is not None and all(c.uid != st.selected_clip for c in st.doc.clips):
        st.selected_clip = None


def transport(st: StudioState) -> None:
    p = st.play
    if imgui.button(("Pause" if p.playing else "Play") + "##play", imgui.ImVec2(60, 0)):
        st.toggle_play()
    imgui.same_line()
    if imgui.button("|<##start"):
        st.set_time(0.0)
    imgui.same_line()
    if imgui.button("<##step_back"):
        st.step(-1)
    imgui.same_line()
    if imgui.button(">##step_fwd"):
        st.step(1)
    imgui.same_line()
    _, p.loop = imgui.checkbox("Loop", p.loop)
    imgui.same_line()
    imgui.set_next_item_width(90)
    _, p.speed = imgui.slider_float("##speed", p.speed, 0.1, 2.0, "speed %.2fx")
    imgui.same_line()
    imgui.set_next_item_width(90)
    changed, t = imgui.input_float("s##time", p.time, 0.0, 0.0, "%.3f")
    if changed:
        st.set_time(t)
    imgui.same_line()
    # Interpolation of the selected keys (the segment each starts).
    sel = sorted(st.selected_keys)
    modes = {k.interp for c, t0 in sel for k in st.doc.keys_of(c) if abs(k.t - t0) <= KEY_EPS}
    imgui.set_next_item_width(100)
    current = INTERPOLATIONS.index(modes.pop()) if len(modes) == 1 else -1
    imgui.begin_disabled(not sel)
    c, idx = imgui.combo("##interp", max(current, 0) if sel else 0, list(INTERPOLATIONS))
    if c and sel:
        st.run("key.set", refs=sel, interp=INTERPOLATIONS[idx])
    imgui.end_disabled()
    imgui.same_line()
    imgui.text_disabled(f"{len(sel)} keys selected" if sel else "no keys selected")
    imgui.same_line()
    if imgui.button("Key pose##key_pose"):
        names = st.keyable_controls()
        if names:
            st.run("key.add", controls=names, t=p.time)
    imgui.same_line()
    imgui.begin_disabled(not sel and st.selected_clip is None)
    if imgui.button("Delete##delete_selection"):
        delete_selection(st)
    imgui.end_disabled()


def timeline_panel(st: StudioState) -> None:
    _valid_selection(st)
    transport(st)
    io = imgui.get_io()
    doc = st.doc
    t0, t1 = visible_range(st)
    origin = imgui.get_cursor_screen_pos()
    width = max(100.0, imgui.get_content_region_avail().x)
    lane_x = origin.x + NAME_W
    lane_w = max(40.0, width - NAME_W - 8.0)
    pps = lane_w / (t1 - t0)

    def x_of(t: float) -> float:
        return lane_x + (t - t0) * pps

    def t_of(x: float) -> float:
        return t0 + (x - lane_x) / pps

    dl = imgui.get_window_draw_list()
    # 1. Ruler and scrub bar.
    imgui.set_cursor_screen_pos(imgui.ImVec2(lane_x, origin.y))
    imgui.invisible_button("##scrub", imgui.ImVec2(lane_w, RULER_H))
    if imgui.is_item_active():
        st.play.playing = False
        st.set_time(max(0.0, snap(t_of(io.mouse_pos.x), io.key_shift)))
    dl.add_rect_filled(imgui.ImVec2(lane_x, origin.y), imgui.ImVec2(lane_x + lane_w, origin.y + RULER_H),
                       imgui.IM_COL32(34, 36, 41, 255))
    step = _tick_step(pps)
    t = 0.0
    while t <= t1 + 1e-9:
        x = x_of(t)
        dl.add_line(imgui.ImVec2(x, origin.y + RULER_H - 8), imgui.ImVec2(x, origin.y + RULER_H), COL_TICK)
        dl.add_text(imgui.ImVec2(x + 2, origin.y + 2), COL_TICK, f"{t:g}")
        t += step
    dl.add_text(imgui.ImVec2(origin.x + 4, origin.y + 4), COL_TEXT, "control")
    y = origin.y + RULER_H

    # 2. One lane per control with its keys.
    names = rows(st)
    for r_i, name in enumerate(names):
        _lane(st, name, r_i, y, origin.x, lane_x, lane_w, x_of, t_of)
        y += ROW_H
    if not names:
        dl.add_text(imgui.ImVec2(lane_x + 8, y + 3), COL_TICK,
                    "No keys yet: move a slider and press K (or the K button beside it).")
        y += ROW_H

    # 3. Clip tracks.
    y += 6
    n_tracks = max([c.track for c in doc.clips], default=-1) + 2
    for track in range(n_tracks):
        _track(st, track, y, origin.x, lane_x, lane_w, x_of, t_of)
        y += ROW_H + 4

    # 4. The playhead across everything.
    xp = x_of(st.play.time)
    dl.add_line(imgui.ImVec2(xp, origin.y), imgui.ImVec2(xp, y), COL_PLAYHEAD, 2.0)
    dl.add_triangle_filled(imgui.ImVec2(xp - 6, origin.y), imgui.ImVec2(xp + 6, origin.y),
                           imgui.ImVec2(xp, origin.y + 8), COL_PLAYHEAD)
    imgui.set_cursor_screen_pos(imgui.ImVec2(origin.x, y + 4))
    _clip_inspector(st)


def _tick_step(pps: float) -> float:
    for s in (0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 60.0):
        if s * pps >= 60.0:
            return s
    return 120.0


def _lane(st: StudioState, name: str, r_i: int, y: float, x0: float, lane_x: float, lane_w: float,
          x_of: Scale, t_of: Scale) -> None:
    doc = st.doc
    io = imgui.get_io()
    dl = imgui.get_window_draw_list()
    keys = doc.keys_of(name)
    # Name column: click toggles the control in the curves panel.
    imgui.set_cursor_screen_pos(imgui.ImVec2(x0, y))
    shown = name in st.curve_controls
    if imgui.selectable(f"{name}##row_{name}", shown, 0, imgui.ImVec2(NAME_W - 6, ROW_H - 2))[0]:
        if shown:
            st.curve_controls.remove(name)
        else:
            st.curve_controls.append(name)
    # Lane background: click sets the playhead, double-click adds a key there.
    imgui.set_cursor_screen_pos(imgui.ImVec2(lane_x, y))
    imgui.set_next_item_allow_overlap()
    imgui.invisible_button(f"##lane_{name}", imgui.ImVec2(lane_w, ROW_H - 1))
    if imgui.is_item_hovered() and imgui.is_mouse_double_clicked(imgui.MouseButton_.left):
        t = max(0.0, snap(t_of(io.mouse_pos.x), io.key_shift))
        st.run("key.add", controls=[name], t=t, values={name: float(doc.curve(name, np.array([t]))[0])})
    elif imgui.is_item_clicked():
        if not io.key_ctrl:
            st.selected_keys.clear()
        st.play.playing = False
        st.set_time(max(0.0, snap(t_of(io.mouse_pos.x), io.key_shift)))
    dl.add_rect_filled(imgui.ImVec2(lane_x, y), imgui.ImVec2(lane_x + lane_w, y + ROW_H - 1),
                       COL_LANE if r_i % 2 == 0 else COL_LANE_ALT)
    # Segments: a line between keys, green for muscle-profile segments.
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        col = COL_KEY_MUSCLE if a.interp == "muscle" else imgui.IM_COL32(120, 110, 80, 255)
        dl.add_line(imgui.ImVec2(x_of(a.t), y + ROW_H / 2), imgui.ImVec2(x_of(b.t), y + ROW_H / 2), col,
                    2.0 if a.interp == "muscle" else 1.0)
    for i, k in enumerate(keys):
        _key(st, name, i, k, y, x_of, t_of)


def _key(st: StudioState, name: str, i: int, k: Key, y: float, x_of: Scale, t_of: Scale) -> None:
    io = imgui.get_io()
    doc = st.doc
    dl = imgui.get_window_draw_list()
    x = x_of(k.t)
    ref = (name, k.t)
    imgui.set_cursor_screen_pos(imgui.ImVec2(x - KEY_W / 2, y + 2))
    imgui.invisible_button(f"##key_{name}_{i}", imgui.ImVec2(KEY_W, ROW_H - 5))
    wid = imgui.get_item_id()
    if imgui.is_item_activated():
        if io.key_ctrl:
            if ref in st.selected_keys:
                st.selected_keys.discard(ref)
            else:
                st.selected_keys.add(ref)
        elif ref not in st.selected_keys:
            st.selected_keys = {ref}
        if ref in st.selected_keys:
            st.drags[wid] = Drag(refs=sorted(st.selected_keys))
            doc.history.begin("move keys")
    if imgui.is_item_active() and wid in st.drags:
        d = st.drags[wid]
        drag = imgui.get_mouse_drag_delta(imgui.MouseButton_.left, 0.0)
        pps = 1.0 / (t_of(1.0) - t_of(0.0))
        total = snap(drag.x / pps, io.key_shift) if not io.key_shift else drag.x / pps
        delta = total - d.applied_dt
        earliest = min(t for _, t in d.refs)
        delta = max(delta, -earliest)
        if abs(delta) > 1e-9:
            st.run("key.move", refs=d.refs, dt=delta)
            d.refs = [(c, t + delta) for c, t in d.refs]
            d.applied_dt += delta
            st.selected_keys = set(d.refs)
    if imgui.is_item_deactivated() and wid in st.drags:
        del st.drags[wid]
        doc.history.end()
    if imgui.begin_popup_context_item(f"##key_menu_{name}_{i}"):
        targets = sorted(st.selected_keys) if ref in st.selected_keys else [ref]
        imgui.text_disabled(f"{name} at {k.t:.3f} s = {k.value:.4g}")
        for mode in INTERPOLATIONS:
            if imgui.menu_item(f"{mode.capitalize()} after this key", "", k.interp == mode)[0]:
                st.run("key.set", refs=targets, interp=mode)
        if imgui.menu_item("Delete", "Del", False)[0]:
            st.selected_keys -= set(targets)
            st.run("key.delete", refs=targets)
        imgui.end_popup()
    if imgui.is_item_hovered():
        imgui.set_tooltip(f"{name}\nt = {k.t:.3f} s\nvalue = {k.value:.4g}\n{k.interp} to the next key")
    selected = ref in st.selected_keys
    col = COL_KEY_SEL if selected else COL_KEY_MUSCLE if k.interp == "muscle" else COL_KEY
    cy = y + ROW_H / 2
    r = 5.5 if selected else 4.5
    dl.add_quad_filled(imgui.ImVec2(x, cy - r), imgui.ImVec2(x + r, cy), imgui.ImVec2(x, cy + r),
                       imgui.ImVec2(x - r, cy), col)
    dl.add_quad(imgui.ImVec2(x, cy - r), imgui.ImVec2(x + r, cy), imgui.ImVec2(x, cy + r),
                imgui.ImVec2(x - r, cy), imgui.IM_COL32(0, 0, 0, 200))


def _track(st: StudioState, track: int, y: float, x0: float, lane_x: float, lane_w: float, x_of: Scale,
           t_of: Scale) -> None:
    doc = st.doc
    io = imgui.get_io()
    dl = imgui.get_window_draw_list()
    dl.add_text(imgui.ImVec2(x0 + 4, y + 3), COL_TEXT, f"clips, track {track}")
    imgui.set_cursor_screen_pos(imgui.ImVec2(lane_x, y))
    imgui.set_next_item_allow_overlap()
    imgui.invisible_button(f"##track_{track}", imgui.ImVec2(lane_w, ROW_H))
    if imgui.is_item_clicked():
        st.selected_clip = None
    if imgui.begin_drag_drop_target():
        payload = imgui.accept_drag_drop_payload_py_id(PAYLOAD)
        if payload is not None and st.library is not None:
            unit = st.library.unit_by_id(int(payload.data_id))
            if unit is not None:
                start = max(0.0, snap(t_of(io.mouse_pos.x), io.key_shift))
                st.run("clip.add", unit=unit, start=start, track=track)
        imgui.end_drag_drop_target()
    dl.add_rect_filled(imgui.ImVec2(lane_x, y), imgui.ImVec2(lane_x + lane_w, y + ROW_H),
                       imgui.IM_COL32(38, 40, 46, 255))
    for c in doc.clips:
        if c.track != track:
            continue
        xa, xb = x_of(c.start), x_of(max(c.end, c.start + 0.05))
        imgui.set_cursor_screen_pos(imgui.ImVec2(xa, y + 1))
        imgui.invisible_button(f"##clip_{c.uid}", imgui.ImVec2(max(6.0, xb - xa), ROW_H - 2))
        wid = imgui.get_item_id()
        if imgui.is_item_activated():
            st.selected_clip = c.uid
            st.selected_keys.clear()
            st.drags[wid] = Drag(clip=c.uid, clip_start=c.start, clip_track=c.track)
            doc.history.begin(f"move clip {c.name}")
        if imgui.is_item_active() and wid in st.drags:
            d = st.drags[wid]
            drag = imgui.get_mouse_drag_delta(imgui.MouseButton_.left, 0.0)
            pps = 1.0 / (t_of(1.0) - t_of(0.0))
            start = max(0.0, snap(d.clip_start + drag.x / pps, io.key_shift))
            new_track = max(0, d.clip_track + int(round(drag.y / (ROW_H + 4))))
            if abs(start - c.start) > 1e-9 or new_track != c.track:
                st.run("clip.set", uid=c.uid, start=start, track=new_track)
        if imgui.is_item_deactivated() and wid in st.drags:
            del st.drags[wid]
            doc.history.end()
        if imgui.is_item_hovered():
            imgui.set_tooltip(f"{c.name}\nstart {c.start:.2f} s, {c.duration:.2f} s long\n"
                              f"intensity {c.intensity:.2f}, track {c.track}")
        col = COL_CLIP_SEL if st.selected_clip == c.uid else COL_CLIP
        dl.add_rect_filled(imgui.ImVec2(xa, y + 1), imgui.ImVec2(xb, y + ROW_H - 1), col, 4.0)
        dl.add_text(imgui.ImVec2(xa + 4, y + 3), COL_TEXT, f"{c.name} x{c.intensity:.2f}")


def _clip_inspector(st: StudioState) -> None:
    if st.selected_clip is None:
        imgui.text_disabled("Drag a unit from the Library onto a clip track; click a clip to edit it.")
        return
    c = st.doc.clip(st.selected_clip)
    doc = st.doc
    imgui.text(f"Clip '{c.name}'")
    imgui.same_line()
    for label, attr, lo, hi in (("intensity", "intensity", 0.05, 2.0), ("start (s)", "start", 0.0, 30.0),
                                ("hold (s)", "hold", 0.0, 10.0)):
        imgui.same_line()
        imgui.set_next_item_width(120)
        changed, v = imgui.slider_float(f"{label}##clip_{attr}", float(getattr(c, attr)), lo, hi, "%.2f")
        if imgui.is_item_activated():
            doc.history.begin(f"clip {attr}")
        if changed:
            st.run("clip.set", uid=c.uid, **{attr: v})
        if imgui.is_item_deactivated():
            doc.history.end()
    imgui.same_line()
    if imgui.button("Delete clip##clip_delete"):
        st.selected_clip = None
        st.run("clip.delete", uids=[c.uid])
