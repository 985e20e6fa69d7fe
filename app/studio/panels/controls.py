"""Controls: the 39 sliders grouped FM, FE, FL, FJ, FT, FH with units and ranges.

A filter box narrows the list; each slider has a reset (``R``) and a key (``K``) button, each group a
reset; the mirror toggle moves a ``_l`` control and its ``_r`` partner together. A slider drag is one undo
step: the gesture opens when the slider is activated and closes when it is released, and every
``controls.set`` in between merges into one command.

Widget ids, for tests: the slider of a control is labelled with its name (``//Controls/jaw_open``), its
buttons ``K##key_<name>`` and ``R##reset_<name>``, a group's reset ``Reset group##reset_group_<G>``.
"""

from __future__ import annotations

from imgui_bundle import imgui

import facecore as fc
from facecore.controls import CONTROLS, GROUPS

from ..state import StudioState

GROUP_TITLES = {
    "FM": "linear muscles", "FE": "eyes and lids", "FL": "lips", "FJ": "jaw", "FT": "tongue", "FH": "head",
}
UNIT_SHORT = {"fraction of length": "", "deg": " deg", "closure": "", "contraction": "", "opening": "",
              "mouth widths": " mw", "raise": ""}
KEYED_COLOR = imgui.ImVec4(0.95, 0.75, 0.2, 1.0)
EDITED_COLOR = imgui.ImVec4(1.0, 0.55, 0.3, 1.0)


def partner(name: str) -> str | None:
    """The other side of a ``_l`` / ``_r`` control."""
    if name.endswith("_l"):
        return name[:-2] + "_r"
    if name.endswith("_r"):
        return name[:-2] + "_l"
    return None


def matches(spec: fc.ControlSpec, text: str) -> bool:
    """Filter: every word must appear in the name, group, unit or description."""
    hay = f"{spec.name} {spec.group} {spec.unit} {spec.description}".lower()
    return all(w in hay for w in text.lower().split())


def set_value(st: StudioState, name: str, value: float) -> None:
    values = {name: value}
    other = partner(name)
    if st.mirror and other is not None:
        values[other] = value
    st.run("controls.set", values=values)


def key_controls(st: StudioState, names: list[str]) -> None:
    if st.mirror:
        names = names + [p for p in (partner(n) for n in names) if p is not None and p not in names]
    st.run("key.add", controls=names, t=st.play.time)


def controls_panel(st: StudioState) -> None:
    doc = st.doc
    imgui.set_next_item_width(max(80.0, imgui.get_content_region_avail().x - 210.0))
    _, st.filter_text = imgui.input_text_with_hint("##filter", "filter (e.g. zygomatic, jaw, deg)", st.filter_text)
    imgui.same_line()
    _, st.mirror = imgui.checkbox("Mirror##mirror", st.mirror)
    if imgui.is_item_hovered():
        imgui.set_tooltip("move each _l control and its _r partner together")
    imgui.same_line()
    if imgui.small_button("Reset all##reset_all"):
        st.run("controls.reset")
    pose = doc.pose
    t = st.play.time
    st.hover_control = None
    for group in GROUPS:
        specs = [s for s in CONTROLS if s.group == group and matches(s, st.filter_text)]
        if not specs:
            continue
        if not imgui.collapsing_header(f"{group}  {GROUP_TITLES[group]} ({len(specs)})###group_{group}",
                                       imgui.TreeNodeFlags_.default_open):
            continue
        if imgui.small_button(f"Reset group##reset_group_{group}"):
            st.run("controls.reset", names=[s.name for s in specs])
        imgui.same_line()
        if imgui.small_button(f"Key group##key_group_{group}"):
            key_controls(st, [s.name for s in specs])
        for s in specs:
            _slider_row(st, s, float(pose[s.index]), t)


def _slider_row(st: StudioState, s: fc.ControlSpec, value: float, t: float) -> None:
    doc = st.doc
    keys = doc.keys_of(s.name)
    on_key = any(abs(k.t - t) <= 1e-6 for k in keys)
    # A key button lit when there is a key at the playhead.
    if on_key:
        imgui.push_style_color(imgui.Col_.button, imgui.ImVec4(0.55, 0.42, 0.1, 1.0))
    if imgui.small_button(f"K##key_{s.name}"):
        key_controls(st, [s.name])
    if on_key:
        imgui.pop_style_color()
    if imgui.is_item_hovered():
        imgui.set_tooltip(f"key {s.name} at {t:.2f} s" + (" (replaces the key there)" if on_key else ""))
    imgui.same_line()
    if imgui.small_button(f"R##reset_{s.name}"):
        names = [s.name]
        other = partner(s.name)
        if st.mirror and other is not None:
            names.append(other)
        st.run("controls.reset", names=names)
    imgui.same_line()
    edited = bool(keys) and abs(float(doc.curve(s.name, t)) - value) > 1e-9
    colour = EDITED_COLOR if edited else KEYED_COLOR if keys else None
    if colour is not None:
        imgui.push_style_color(imgui.Col_.text, colour)
    width = max(60.0, imgui.get_content_region_avail().x - 175.0)
    imgui.set_next_item_width(width)
    digits = 1 if s.unit == "deg" else 3
    changed, v = imgui.slider_float(s.name, value, s.lo, s.hi, f"%.{digits}f{UNIT_SHORT.get(s.unit, '')}")
    if colour is not None:
        imgui.pop_style_color()
    if st.track_rect == s.name:
        # The slider's frame (the item rectangle goes on over the label to its right).
        lo_r, hi_r = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        st.item_rects[s.name] = ((lo_r.x, lo_r.y), (lo_r.x + width, hi_r.y))
    # One drag is one undo step: the gesture spans activation to release.
    if imgui.is_item_activated():
        doc.history.begin(f"drag {s.name}")
    if changed:
        set_value(st, s.name, v)
    if imgui.is_item_deactivated():
        doc.history.end()
    if imgui.is_item_hovered():
        st.hover_control = s.name
        extra = " (edited: press K to key)" if edited else " (animated)" if keys else ""
        imgui.set_tooltip(f"{s.name}: {s.description}\nrange {s.lo:g} .. {s.hi:g} {s.unit}{extra}")
