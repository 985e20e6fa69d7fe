"""The studio's Track panel in a real window (Xvfb), driven by imgui's test engine: open a rendered video,
scrub it (the character follows, one undo step), Record (keys on the timeline, one undo step). Needs a
display, EGL and the detector; skipped with the reason otherwise."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = [
    pytest.mark.usefixtures("user_dirs"),  # tests/conftest.py: config and data folders in tmp
    pytest.mark.gui, pytest.mark.gl, pytest.mark.slow,
    pytest.mark.skipif(not os.environ.get("DISPLAY"),
                       reason="GUI tests need a display: run under xvfb-run -a -s '-screen 0 1600x1000x24' "
                              "(make test does)"),
]

imgui_bundle = pytest.importorskip("imgui_bundle")
from imgui_bundle.immapp import testing  # noqa: E402

import facecore as fc  # noqa: E402
from app.studio import app as studio  # noqa: E402
from app.studio.document import Document  # noqa: E402
from app.studio.state import StudioState  # noqa: E402


def _clip(path: Path) -> None:
    """A short clip: rest, then the jaw opens and stays open."""
    from app.track.clips import render_clip

    unit = fc.Unit([0.0, 0.3, 0.6, 0.8], np.array([fc.zeros(), fc.zeros(), fc.from_mapping({"jaw_open": 0.6}),
                                                  fc.from_mapping({"jaw_open": 0.6})]), "linear", name="jaw")
    render_clip(fc.default_face(), unit, path, (320, 240), 20.0)


def test_track_panel_open_scrub_record_undo(tmp_path: Path) -> None:
    from app.landmarks.detect import DetectorMissing, backend

    try:
        backend()
    except DetectorMissing as e:
        pytest.skip(f"no landmark detector: {e}")
    video = tmp_path / "jaw.mp4"
    _clip(video)  # headless EGL, before the window exists (app.studio.app.window_gl says why)
    st = StudioState(Document(fc.default_face(), None), screenshot_mode=True)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.yield_(8)
        ctx.window_focus("//Track")
        ctx.yield_(2)
        ctx.item_input_value("//Track/##track_path", str(video))
        ctx.item_input_value("//Track/camera FOV##track_fov", 25.0)  # the render camera's
        ctx.item_click("//Track/Open##track_open")
        for _ in range(3000):  # frames, not seconds: the background track finishes in a few seconds
            ctx.yield_()
            if st.track is not None and not st.track.busy:
                break
        out["message"] = st.track.message
        out["frames"] = 0 if st.track.result is None else len(st.track.result.states)
        out["before"] = st.doc.snapshot()
        ctx.item_input_value("//Track/##track_frame", 15)
        ctx.yield_(3)
        out["jaw_at_15"] = st.doc.value("jaw_open")
        out["tracked_jaw_at_15"] = float(st.track.result.states[15, fc.INDEX["jaw_open"]])
        out["fov"] = st.track.fov_deg
        out["scrub_steps"] = len(st.doc.history.undo_stack)
        ctx.item_click("//Track/Record##track_record")
        ctx.yield_(2)
        out["keyed"] = "jaw_open" in st.doc.keys
        out["record_steps"] = len(st.doc.history.undo_stack)
        testing.capture(ctx, str(tmp_path / "track_panel.png"))
        st.doc.undo()
        out["unkeyed"] = "jaw_open" not in st.doc.keys
        st.doc.undo()
        out["after_undo"] = st.doc.snapshot()

    rp = studio.make_runner_params(st, size=(1400, 900), remember_layout=False)
    with studio.window_gl():
        studio.open_window(lambda: testing.run(test_function=test, runner_params=rp, add_ons_params=studio.add_ons()))
    assert out["message"] == "" and out["frames"] == 17
    # Scrubbing puts the tracked frame's state into the pose (how close that state is to the rendered one
    # is the closed loop's business, tests/test_track_loop.py): the jaw of an open-jaw frame, clearly open.
    assert out["fov"] == 25.0
    assert out["jaw_at_15"] == pytest.approx(out["tracked_jaw_at_15"]) and out["jaw_at_15"] > 0.15
    assert out["scrub_steps"] == 1 and out["record_steps"] == 2
    assert out["keyed"] and out["unkeyed"]
    assert out["after_undo"] == out["before"]
