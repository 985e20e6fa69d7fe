"""Curves: the chosen controls over time in ImPlot, keys draggable in time and value, the playhead as a
draggable line, and the muscle velocity profile (SPEC.md eq. 1) with its parameters editable and plotted.

Values are plotted as a fraction of each control's range (0 = its low end, 1 = its high end) so that
degrees and contractions share one axis; the legend names each control with its range. A key keeps its
order while dragged (its time stays between its neighbours), so one drag is one ``key.set`` gesture.
"""

from __future__ import annotations

import numpy as np
from imgui_bundle import imgui, implot

import facecore as fc
from facecore.motion import muscle_ease, velocity_profile

from ..state import StudioState
from .timeline import visible_range

SIDE_W = 250.0
PLAYHEAD_ID = 1_000_000
COLORS = [(0.95, 0.75, 0.25), (0.35, 0.75, 0.95), (0.55, 0.9, 0.45), (0.95, 0.45, 0.55), (0.75, 0.55, 0.95),
          (0.95, 0.6, 0.3)]


def shown_controls(st: StudioState) -> list[str]:
    """What the plot shows: the controls picked in the timeline or here, else every animated control."""
    picked = [n for n in st.curve_controls if n in fc.INDEX]
    return picked or st.doc.animated()[:6]


def curves_panel(st: StudioState) -> None:
    imgui.begin_group()
    _side(st)
    imgui.end_group()
    imgui.same_line()
    _plot(st)


def _side(st: StudioState) -> None:
    doc = st.doc
    imgui.begin_child("##curves_side", imgui.ImVec2(SIDE_W, 0))
    imgui.text("Controls shown")
    animated = doc.animated()
    for name in animated:
        on = name in st.curve_controls
        c, v = imgui.checkbox(f"{name}##curve_{name}", on)
        if c:
            if v:
                st.curve_controls.append(name)
            else:
                st.curve_controls.remove(name)
    if not animated:
        imgui.text_disabled("(no animated controls yet)")
    imgui.separator()
    imgui.text("Muscle profile (eq. 1)")
    p = doc.profile
    for label, attr, lo, hi in (("peak at", "epsilon", 0.05, 0.95), ("rise width", "sigma1", 0.05, 1.0),
                                ("settle width", "sigma2", 0.05, 1.0)):
        imgui.set_next_item_width(SIDE_W - 110)
        changed, x = imgui.slider_float(f"{label}##profile_{attr}", float(getattr(p, attr)), lo, hi, "%.3f")
        if imgui.is_item_activated():
            doc.history.begin(f"profile {attr}")
        if changed:
            st.run("profile.set", **{attr: x})
        if imgui.is_item_deactivated():
            doc.history.end()
    u = np.linspace(0.0, 1.0, 121)
    vel = np.asarray(velocity_profile(u, 1.0, 1.0, doc.profile))
    ease = np.asarray(muscle_ease(u, doc.profile))
    if implot.begin_plot("##profile_plot", imgui.ImVec2(SIDE_W - 8, 150), implot.Flags_.no_menus):
        implot.setup_axes("u = t / T", "", implot.AxisFlags_.no_label, 0)
        implot.setup_axes_limits(0.0, 1.0, 0.0, max(1.05, float(vel.max()) * 1.05), implot.Cond_.always)
        implot.plot_line("velocity", u, vel)
        implot.plot_line("position", u, ease)
        implot.plot_line("linear", np.array([0.0, 1.0]), np.array([0.0, 1.0]))
        implot.end_plot()
    imgui.end_child()


def _plot(st: StudioState) -> None:
    doc = st.doc
    names = shown_controls(st)
    t0, t1 = visible_range(st)
    avail = imgui.get_content_region_avail()
    if not implot.begin_plot("##curves_plot", imgui.ImVec2(max(100.0, avail.x), max(100.0, avail.y))):
        return
    implot.setup_axes("time (s)", "fraction of range", 0, 0)
    implot.setup_axes_limits(t0, t1, -0.05, 1.05, implot.Cond_.once)
    ts = np.linspace(t0, t1, 400)
    held_any = False
    for ci, name in enumerate(names):
        i = fc.INDEX[name]
        lo, span = float(fc.LO[i]), float(fc.SPAN[i])
        col = COLORS[ci % len(COLORS)]
        spec = implot.Spec()
        spec.line_color = imgui.ImVec4(*col, 1.0)
        implot.plot_line(f"{name} [{lo:g}, {lo + span:g}]", ts, (doc.curve(name, ts) - lo) / span, spec)
        keys = doc.keys_of(name)
        for k_i, k in enumerate(keys):
            pid = i * 1000 + k_i
            changed, x, y, _clicked, _hovered, held = implot.drag_point(
                pid, k.t, (k.value - lo) / span, imgui.ImVec4(*col, 1.0), 5.0, 0, False, False, False)
            if held:
                held_any = True
                if st.drags.get(-1) != pid:
                    if st.drags.get(-1) is not None:
                        doc.history.end()
                    st.drags[-1] = pid
                    doc.history.begin(f"drag key {name}")
            if changed:
                # Keep the key between its neighbours so its index (and this drag) stays the same.
                lo_t = keys[k_i - 1].t + 1e-3 if k_i > 0 else 0.0
                hi_t = keys[k_i + 1].t - 1e-3 if k_i + 1 < len(keys) else float("inf")
                new_t = float(np.clip(x, lo_t, hi_t))
                new_v = lo + float(np.clip(y, 0.0, 1.0)) * span
                st.run("key.set", refs=[(name, k.t)], value=new_v, t=new_t if abs(new_t - k.t) > 1e-9 else None)
    # The playhead.
    changed, x, _c, _h, held = implot.drag_line_x(PLAYHEAD_ID, st.play.time, imgui.ImVec4(0.95, 0.3, 0.25, 1.0),
                                                  2.0, 0, False, False, False)
    if changed:
        st.play.playing = False
        st.set_time(max(0.0, x))
    implot.end_plot()
    if not held_any and st.drags.get(-1) is not None and not imgui.is_mouse_down(imgui.MouseButton_.left):
        st.drags.pop(-1)
        doc.history.end()
    if not names:
        imgui.text_disabled("Key some controls to see their curves.")
