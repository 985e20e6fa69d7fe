"""The studio's Wrinkles checkbox (viewport toolbar) turns the renderer's wrinkle shading off and on, in a
real window (Xvfb) driven by imgui's test engine, as tests/test_studio_gui.py drives the rest."""

from __future__ import annotations

from typing import Any

import pytest

import facecore as fc

gui = pytest.importorskip("test_studio_gui")  # its runner and markers (skips without a display)
pytestmark = gui.pytestmark



def test_the_wrinkles_checkbox_toggles_the_renderer() -> None:
    st = gui.new_state(fc.synthetic_face())
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        out["default"] = st.view.wrinkles
        out["drawn_on"] = gui.on_gui(ctx, st, lambda: st.renderer.wrinkles)
        ctx.item_click("//Viewport/Wrinkles")
        ctx.yield_(3)
        out["off"] = st.view.wrinkles
        out["drawn_off"] = gui.on_gui(ctx, st, lambda: st.renderer.wrinkles)
        ctx.item_click("//Viewport/Wrinkles")
        ctx.yield_(3)
        out["on"] = st.view.wrinkles

    gui.run_app(st, test)
    assert out["default"] and out["drawn_on"]
    assert not out["off"] and not out["drawn_off"], "unchecked, the viewport draws without wrinkles"
    assert out["on"]
