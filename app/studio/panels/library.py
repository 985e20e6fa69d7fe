"""Library: the presets and the user's units, with thumbnails; open one, drop one onto the timeline,
save the current motion as a unit, and make new units with ADD and MUL (SPEC.md section 4).

Thumbnails are the unit's most expressive frame (largest range-scaled change from rest) drawn by the
viewport's renderer into a small texture of the library's own, one per frame so opening the panel never
stalls. New units go to the user's data folder (``paths.units_dir()``) as ``mien/unit@1`` files.

Widget ids, for tests: a unit's tile ``##unit_<source>_<name>`` (source ``preset`` or ``user``), the ADD
operands ``##add_a`` / ``##add_b`` (combos listing unit names), ``ADD##add_go``, ``MUL##mul_go``, the
factor ``##mul_lambda``, the unit name field ``##unit_name`` and ``Save as unit##save_unit``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from imgui_bundle import imgui

import facecore as fc
from facecore.errors import MienError

from .. import paths
from ..actions import guard_unsaved
from ..files import to_unit
from ..state import StudioState

if TYPE_CHECKING:
    import moderngl

    from facecore.motion import Motion
    from facecore.units import Unit

THUMB = 88
PAYLOAD = "MIEN_UNIT"


@dataclass
class Entry:
    uid: int
    name: str
    path: Path
    source: str  # "preset" or "user"
    unit: Unit | None = None
    error: str | None = None
    texture: moderngl.Texture | None = None
    fbo: moderngl.Framebuffer | None = None


class Library:
    """The units on disk and their thumbnails."""

    def __init__(self) -> None:
        self.entries: list[Entry] = []
        self._next = 1
        self._by_path: dict[Path, Entry] = {}
        self.selected: int | None = None
        self.add_a = 0
        self.add_b = 1
        self.mul_source = 0
        self.mul_lambda = 0.5
        self.resample = False
        self.new_name = "my_unit"
        self.refresh()

    # 1. Files.
    def refresh(self) -> None:
        """Rescan the presets folder and the user's units folder (entries keep their ids and thumbnails)."""
        found: list[tuple[Path, str]] = []
        try:
            from app.resources import presets_dir

            found += [(p, "preset") for p in sorted(presets_dir().glob("*.yaml"))]
        except FileNotFoundError:
            pass
        udir = paths.units_dir()
        if udir.is_dir():
            found += [(p, "user") for p in sorted(udir.glob("*.yaml"))]
        entries = []
        for p, source in found:
            e = self._by_path.get(p)
            if e is None:
                e = Entry(self._next, p.stem, p, source)
                self._next += 1
                self._by_path[p] = e
            entries.append(e)
        self.entries = entries

    def load(self, e: Entry) -> Unit | None:
        """The entry's unit, read on first use; a bad file is remembered as the entry's error."""
        if e.unit is None and e.error is None:
            from facecore.units import load_unit

            try:
                e.unit = load_unit(e.path, warn=lambda _msg: None)
                e.name = e.unit.name or e.path.stem
            except MienError as err:
                e.error = str(err)
        return e.unit

    def unit_by_id(self, uid: int) -> Unit | None:
        for e in self.entries:
            if e.uid == uid:
                return self.load(e)
        return None

    def entry_named(self, name: str) -> Entry | None:
        for e in self.entries:
            if e.name == name or e.path.stem == name:
                return e
        return None

    def save_new(self, unit: Unit) -> Entry:
        """Write ``unit`` to the user's units folder (a free file name from its name) and list it."""
        from facecore.units import save_unit

        udir = paths.units_dir()
        udir.mkdir(parents=True, exist_ok=True)
        stem = re.sub(r"[^A-Za-z0-9_.+-]+", "_", unit.name).strip("_") or "unit"
        path = udir / f"{stem}.yaml"
        n = 2
        while path.exists():
            path = udir / f"{stem}_{n}.yaml"
            n += 1
        save_unit(unit, path)
        self.refresh()
        e = self._by_path[path]
        e.unit = unit
        self.selected = e.uid
        return e

    # 2. Thumbnails.
    def invalidate(self) -> None:
        self.release()

    def release(self) -> None:
        for e in self.entries:
            for o in (e.fbo, e.texture):
                if o is not None:
                    o.release()
            e.fbo = e.texture = None

    def render_one_thumbnail(self, st: StudioState) -> None:
        """Draw the next missing thumbnail (at most one per frame)."""
        if st.renderer is None or st.gl is None:
            return
        for e in self.entries:
            if e.texture is not None or e.error is not None:
                continue
            unit = self.load(e)
            if unit is None:
                return
            from app.render import Camera

            values = np.asarray(unit.values)
            frame = values[int(np.argmax(np.abs(values / fc.SPAN).sum(axis=1)))]
            e.texture = st.gl.texture((THUMB, THUMB), 4)
            depth = st.gl.depth_renderbuffer((THUMB, THUMB))
            e.fbo = st.gl.framebuffer([e.texture], depth)
            cam = Camera.framed(st.face, "front", 1.0, margin=1.02)
            st.renderer.update(frame)
            st.renderer.draw(cam, (THUMB, THUMB), framebuffer=e.fbo, background=((0.3, 0.32, 0.36), (0.2, 0.21, 0.24)))
            # Give the renderer back the viewport's state (it deforms again lazily, before the next read).
            st.renderer.update(st.current_state())
            st.gl.screen.use()
            return


def library_panel(st: StudioState) -> None:
    if st.library is None:
        st.library = Library()
    lib: Library = st.library
    lib.render_one_thumbnail(st)
    if imgui.small_button("Refresh##lib_refresh"):
        lib.refresh()
    imgui.same_line()
    imgui.text_disabled(f"{len(lib.entries)} units")
    _actions(st, lib)
    imgui.separator()
    _compose(st, lib)
    imgui.separator()
    for source, title in (("preset", "Presets"), ("user", "My units")):
        items = [e for e in lib.entries if e.source == source]
        if not imgui.collapsing_header(f"{title} ({len(items)})###lib_{source}", imgui.TreeNodeFlags_.default_open):
            continue
        if not items:
            imgui.text_disabled("Save a motion as a unit, or make one with ADD / MUL.")
        _grid(st, lib, items)


def _grid(st: StudioState, lib: Library, items: list[Entry]) -> None:
    avail = imgui.get_content_region_avail().x
    per_row = max(1, int(avail // (THUMB + 12)))
    for i, e in enumerate(items):
        if i % per_row:
            imgui.same_line()
        imgui.begin_group()
        selected = lib.selected == e.uid
        if selected:
            imgui.push_style_color(imgui.Col_.button, imgui.ImVec4(0.35, 0.5, 0.8, 1.0))
        clicked = False
        if e.texture is not None:
            clicked = imgui.image_button(f"##unit_{e.source}_{e.path.stem}", imgui.ImTextureRef(e.texture.glo),
                                         imgui.ImVec2(THUMB, THUMB), imgui.ImVec2(0, 1), imgui.ImVec2(1, 0))
        else:
            clicked = imgui.button(f"{'!' if e.error else '...'}##unit_{e.source}_{e.path.stem}",
                                   imgui.ImVec2(THUMB + 8, THUMB + 6))
        if selected:
            imgui.pop_style_color()
        if clicked:
            lib.selected = e.uid
        if imgui.is_item_hovered() and imgui.is_mouse_double_clicked(imgui.MouseButton_.left):
            _open(st, lib, e)
        if imgui.begin_drag_drop_source():
            imgui.set_drag_drop_payload_py_id(PAYLOAD, e.uid)
            imgui.text(f"{e.name}: drop on a clip track")
            imgui.end_drag_drop_source()
        if imgui.is_item_hovered() and not imgui.is_mouse_dragging(imgui.MouseButton_.left):
            u = e.unit
            desc = e.error or (f"{getattr(u, 'description', '')}\n{u.duration:.2f} s, {u.n_keys} keys"
                               if u is not None else "")
            imgui.set_tooltip(f"{e.name}\n{desc}\ndouble-click to open, drag onto the timeline")
        label = e.name if len(e.name) <= 13 else e.name[:12] + "."
        imgui.text(label)
        imgui.end_group()


def _open(st: StudioState, lib: Library, e: Entry) -> None:
    if lib.load(e) is None:
        st.error(e.error or f"{e.path}: cannot read")
        return
    guard_unsaved(st, f"open:{e.path}")


def add_clip(st: StudioState, unit: Motion, start: float | None = None) -> None:
    """Place ``unit`` at the playhead on the first track where it overlaps nothing."""
    t = st.play.time if start is None else start
    end = t + float(unit.duration)
    track = 0
    while any(c.track == track and c.start < end and t < c.end for c in st.doc.clips):
        track += 1
    st.run("clip.add", unit=unit, start=t, track=track)


def _actions(st: StudioState, lib: Library) -> None:
    e = next((x for x in lib.entries if x.uid == lib.selected), None)
    imgui.begin_disabled(e is None)
    if imgui.button("Open##lib_open") and e is not None:
        _open(st, lib, e)
    imgui.same_line()
    if imgui.button("Add to timeline##lib_add_clip") and e is not None:
        u = lib.load(e)
        if u is not None:
            add_clip(st, u)
        else:
            st.error(e.error or "cannot read")
    imgui.same_line()
    if imgui.button("Apply pose##lib_apply") and e is not None:
        u = lib.load(e)
        if u is not None:
            st.run("controls.set", values=dict(zip(fc.NAMES, (float(v) for v in u.end_state), strict=True)))
    imgui.end_disabled()
    imgui.set_next_item_width(150)
    _, lib.new_name = imgui.input_text("##unit_name", lib.new_name)
    imgui.same_line()
    if imgui.button("Save as unit##save_unit"):
        save_current_as_unit(st, lib, lib.new_name)


def save_current_as_unit(st: StudioState, lib: Library, name: str) -> Entry | None:
    name = name.strip() or st.doc.name
    try:
        unit = to_unit(st.doc, name=name)
        e = lib.save_new(unit)
    except (MienError, OSError) as err:
        st.error(f"save as unit: {err}")
        return None
    st.say(f"saved unit {name} to {e.path}")
    return e


def _compose(st: StudioState, lib: Library) -> None:
    names = [e.name for e in lib.entries]
    if len(names) < 1:
        return
    lib.add_a = min(lib.add_a, len(names) - 1)
    lib.add_b = min(lib.add_b, len(names) - 1)
    lib.mul_source = min(lib.mul_source, len(names) - 1)
    w = max(70.0, (imgui.get_content_region_avail().x - 90.0) / 2.0)
    imgui.set_next_item_width(w)
    _, lib.add_a = imgui.combo("##add_a", lib.add_a, names)
    imgui.same_line()
    imgui.text("+")
    imgui.same_line()
    imgui.set_next_item_width(w)
    _, lib.add_b = imgui.combo("##add_b", lib.add_b, names)
    imgui.same_line()
    if imgui.button("ADD##add_go"):
        a, b = lib.load(lib.entries[lib.add_a]), lib.load(lib.entries[lib.add_b])
        _make(st, lib, lambda: fc.add(a, b, resample=lib.resample), a, b)
    _, lib.resample = imgui.checkbox("resample onto common times##add_resample", lib.resample)
    if imgui.is_item_hovered():
        imgui.set_tooltip("ADD needs equal time sequences (the paper); tick to resample both onto a common one")
    imgui.set_next_item_width(60)
    _, lib.mul_lambda = imgui.input_float("##mul_lambda", lib.mul_lambda, 0.0, 0.0, "%.2f")
    imgui.same_line()
    imgui.text("x")
    imgui.same_line()
    imgui.set_next_item_width(w)
    _, lib.mul_source = imgui.combo("##mul_source", lib.mul_source, names)
    imgui.same_line()
    if imgui.button("MUL##mul_go"):
        a = lib.load(lib.entries[lib.mul_source])
        _make(st, lib, lambda: fc.mul(float(lib.mul_lambda), a), a)


def _make(st: StudioState, lib: Library, build: Any, *inputs: Any) -> Entry | None:
    if any(u is None for u in inputs):
        st.error("one of the units cannot be read")
        return None
    try:
        unit = build()
        e = lib.save_new(unit)
    except (MienError, OSError) as err:
        st.error(str(err))
        return None
    st.say(f"made {unit.name} -> {e.path}")
    return e
