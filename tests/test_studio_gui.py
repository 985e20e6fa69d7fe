"""The studio in a real window (Xvfb), driven by imgui's test engine.

Each test builds the app state, runs the real runner params with a test function, and checks the
document, the deformed mesh (read back from the renderer's GPU buffer on the GUI thread) and files.
Run under ``xvfb-run -a -s "-screen 0 1600x1000x24"`` (``make test`` does); without a display they skip.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = [
    pytest.mark.usefixtures("user_dirs"),  # tests/conftest.py: config and data folders in tmp
    pytest.mark.gui,
    pytest.mark.skipif(not os.environ.get("DISPLAY"),
                       reason="GUI tests need a display: run under xvfb-run -a -s '-screen 0 1600x1000x24' "
                              "(make test does)"),
]

imgui_bundle = pytest.importorskip("imgui_bundle")
from imgui_bundle import hello_imgui, imgui  # noqa: E402
from imgui_bundle.immapp import testing  # noqa: E402

import facecore as fc  # noqa: E402
from app.studio import app as studio  # noqa: E402
from app.studio import scene  # noqa: E402
from app.studio.document import Document, load_studio  # noqa: E402
from app.studio.state import StudioState  # noqa: E402

ZM_L = "zygomatic_major_l"
SIZE = (1200, 800)



@pytest.fixture(scope="module")
def face() -> fc.Face:
    return fc.synthetic_face()


def new_state(face: fc.Face) -> StudioState:
    st = StudioState(Document(face, None), screenshot_mode=True)
    return st


def run_app(st: StudioState, test: Callable[[Any], None], size: tuple[int, int] = SIZE,
            remember_layout: bool = False) -> None:
    def settled(ctx: Any) -> None:
        # A few frames for the docking layout and the window to settle before the first mouse move.
        ctx.yield_(8)
        test(ctx)

    rp = studio.make_runner_params(st, size=size, remember_layout=remember_layout)
    with studio.window_gl():  # other tests in this process may hold a headless EGL context
        # Xvfb now and then refuses the display right after the previous window closed: open it again.
        studio.open_window(lambda: testing.run(test_function=settled, runner_params=rp,
                                               add_ons_params=studio.add_ons()))


def on_gui(ctx: Any, st: StudioState, fn: Callable[[], Any]) -> Any:
    """Run ``fn`` on the GUI thread (GL calls) and return its result."""
    box = st.on_gui(fn)
    for _ in range(20):
        ctx.yield_()
        if "result" in box or "error" in box:
            break
    if "error" in box:
        raise box["error"]
    assert "result" in box, "the GUI thread did not run the call"
    return box["result"]


def gpu_positions(ctx: Any, st: StudioState) -> np.ndarray:
    return np.asarray(on_gui(ctx, st, lambda: st.renderer.positions().copy()))


# ----------------------------------------------------------------------------------------------- tests


@pytest.mark.parametrize("passes", ["auto", "gpu"])
def test_slider_drag_changes_mesh_one_undo_step_and_undo_restores(face: fc.Face, passes: str) -> None:
    """Under Xvfb "auto" runs the renderer's passes on the CPU (llvmpipe); "gpu" runs the shaders in the
    studio's own window context."""
    st = new_state(face)
    st.view.passes = passes
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.set_ref("//Controls")
        ctx.yield_(2)
        out["before"] = st.doc.snapshot()
        out["p0"] = gpu_positions(ctx, st)
        out["mode"] = on_gui(ctx, st, lambda: st.renderer.passes)
        ctx.item_drag_with_delta(ZM_L, imgui.ImVec2(80, 0))
        ctx.yield_(2)
        out["value"] = st.doc.value(ZM_L)
        out["steps"] = len(st.doc.history.undo_stack)
        out["p1"] = gpu_positions(ctx, st)
        out["cpu1"] = fc.deform(face, st.current_state())
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.z)
        ctx.yield_(2)
        out["after_undo"] = st.doc.snapshot()
        out["p2"] = gpu_positions(ctx, st)
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.mod_shift | imgui.Key.z)
        ctx.yield_(2)
        out["redo_value"] = st.doc.value(ZM_L)

    run_app(st, test)
    from app.render.cpu_passes import auto_passes

    assert out["mode"] == ("gpu" if passes == "gpu" else auto_passes(st.gl_renderer))
    assert out["value"] > 0.02
    assert out["steps"] == 1, "one drag must be one undo step"
    moved = np.abs(out["p1"] - out["p0"]).max()
    assert moved > 1e-4 * face.height
    # what the GPU drew is the CPU reference deformation (float32 precision)
    np.testing.assert_allclose(out["p1"], out["cpu1"], atol=1e-5 * face.height)
    assert out["after_undo"] == out["before"]
    np.testing.assert_array_equal(out["p2"], out["p0"])
    assert out["redo_value"] == pytest.approx(out["value"])


def test_two_keys_play_back_the_midpoint(face: fc.Face) -> None:
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.item_input_value("//Controls/jaw_open", 0.2)
        ctx.item_click("//Controls/K##key_jaw_open")
        ctx.item_input_value("//Timeline/s##time", 1.0)
        ctx.item_input_value("//Controls/jaw_open", 0.8)
        ctx.item_click("//Controls/K##key_jaw_open")
        ctx.item_input_value("//Timeline/s##time", 0.5)
        ctx.yield_(2)
        out["mid"] = st.doc.value("jaw_open")
        out["gpu"] = gpu_positions(ctx, st)
        out["cpu"] = fc.deform(face, st.current_state())
        out["keys"] = st.doc.keys_of("jaw_open")
        # playback: from 0, play until past the midpoint, pause, compare with the curve there
        ctx.item_click("//Timeline/|<##start")
        ctx.item_click("//Timeline/Play##play")
        for _ in range(400):
            ctx.yield_()
            if st.play.time > 0.3:
                break
        ctx.key_press(imgui.Key.space)
        ctx.yield_()
        out["play_t"] = st.play.time
        out["play_v"] = st.doc.value("jaw_open")
        out["curve_v"] = float(st.doc.curve("jaw_open", np.array([st.play.time]))[0])

    run_app(st, test)
    k0, k1 = out["keys"]
    assert (k0.t, k1.t) == (0.0, 1.0)
    assert (k0.value, k1.value) == (pytest.approx(0.2), pytest.approx(0.8))  # slider values are float32
    assert out["mid"] == pytest.approx((k0.value + k1.value) / 2, abs=1e-12)
    np.testing.assert_allclose(out["gpu"], out["cpu"], atol=1e-5 * face.height)
    assert out["play_t"] > 0.3
    assert out["play_v"] == pytest.approx(out["curve_v"], abs=1e-12)
    assert out["play_v"] == pytest.approx(k0.value + (k1.value - k0.value) * out["play_t"], abs=1e-12)


def test_dragging_point_8_3_up_raises_zygomatic_major_l(face: fc.Face) -> None:
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.item_click("//Viewport/Teach")
        ctx.yield_(3)
        out["before"] = st.doc.snapshot()
        ctx.item_drag_with_delta("//Viewport/##fdp_8.3", imgui.ImVec2(0, -25))
        ctx.yield_(2)
        out["zm"] = st.doc.value(ZM_L)
        out["zm_r"] = st.doc.value("zygomatic_major_r")
        out["steps"] = len(st.doc.history.undo_stack)
        out["residual"] = dict(st.teach.residual)
        ctx.window_focus("//Teach")
        ctx.item_click("//Teach/Record keys##teach_record")
        out["keyed"] = ZM_L in st.doc.keys
        st.doc.undo()
        st.doc.undo()
        out["after_undo"] = st.doc.snapshot()

    run_app(st, test)
    assert out["zm"] > 0.01, "dragging the left mouth corner up must contract zygomatic_major_l"
    assert out["zm"] > out["zm_r"]
    assert out["steps"] == 1, "one point drag must be one undo step"
    assert out["residual"]
    assert out["keyed"]
    assert out["after_undo"] == out["before"]


def test_save_reopen_compare(face: fc.Face, tmp_path: Path) -> None:
    st = new_state(face)
    path = tmp_path / "scene.mien.yaml"
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.item_input_value("//Controls/head_yaw", 20.0)
        ctx.item_input_value("//Controls/jaw_open", 0.4)
        ctx.item_click("//Controls/K##key_jaw_open")
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.s)  # no path yet: asks for one
        ctx.yield_(2)
        ctx.item_input_value("//###mien_popup/##popup_path", str(path))  # Enter saves
        ctx.yield_(2)
        out["saved"] = st.doc.snapshot()
        out["dirty"] = st.doc.dirty
        ctx.item_input_value("//Controls/head_yaw", -30.0)  # an unsaved change, then reopen
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.o)
        ctx.yield_(2)
        ctx.item_click("//###mien_popup/Discard##popup_discard")
        ctx.yield_(2)
        ctx.item_input_value("//###mien_popup/##popup_path", str(path))  # Enter opens
        ctx.yield_(2)
        out["reopened"] = st.doc.snapshot()
        out["path"] = st.doc.path

    run_app(st, test)
    assert path.exists() and not out["dirty"]
    assert out["reopened"] == out["saved"]
    assert Path(out["path"]) == path
    assert load_studio(path).snapshot() == out["saved"]


def test_library_add_equals_facecore_add(face: fc.Face, user_dirs: Path) -> None:
    from app.resources import presets_dir
    from facecore.units import load_unit

    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.set_ref("//Library")
        ctx.yield_(2)
        ctx.combo_click("##add_a/happy")
        ctx.combo_click("##add_b/vowel_o")
        ctx.item_click("ADD##add_go")
        ctx.yield_(2)
        out["files"] = sorted((user_dirs / "data" / "units").glob("*.yaml"))
        ctx.item_input_value("##mul_lambda", 0.5)
        ctx.combo_click("##mul_source/happy")
        ctx.item_click("MUL##mul_go")
        ctx.yield_(2)
        out["files2"] = sorted((user_dirs / "data" / "units").glob("*.yaml"))
        out["popups"] = [p.text for p in st.popups]

    run_app(st, test)
    assert out["popups"] == []
    assert len(out["files"]) == 1
    made = load_unit(out["files"][0])
    ref = fc.add(load_unit(presets_dir() / "happy.yaml"), load_unit(presets_dir() / "vowel_o.yaml"))
    np.testing.assert_array_equal(made.times, ref.times)
    np.testing.assert_array_equal(made.values, ref.values)
    assert made.interpolation == ref.interpolation
    mul = [p for p in out["files2"] if p not in out["files"]]
    assert len(mul) == 1
    np.testing.assert_array_equal(load_unit(mul[0]).values,
                                  fc.mul(0.5, load_unit(presets_dir() / "happy.yaml")).values)


def test_unit_dropped_on_the_timeline_becomes_a_clip(face: fc.Face) -> None:
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.yield_(3)
        ctx.item_drag_and_drop("//Library/##unit_preset_happy", "//Timeline/##track_0")
        ctx.yield_(2)
        out["clips"] = [(c.name, c.track) for c in st.doc.clips]
        out["state"] = st.doc.evaluate(st.doc.clips[0].end) if st.doc.clips else None
        if st.doc.clips:
            uid = st.doc.clips[0].uid
            start = st.doc.clips[0].start
            n = len(st.doc.history.undo_stack)
            ctx.item_drag_with_delta(f"//Timeline/##clip_{uid}", imgui.ImVec2(50, 24))  # later, next track
            ctx.yield_(2)
            c = st.doc.clip(uid)
            out["moved"] = (c.start - start, c.track, len(st.doc.history.undo_stack) - n)
            ctx.set_ref("//Timeline")
            ctx.item_input_value("intensity##clip_intensity", 0.5)
            out["intensity"] = st.doc.clip(uid).intensity

    run_app(st, test)
    assert out["clips"] == [("happy", 0)]
    assert out["state"][fc.INDEX[ZM_L]] > 0.0
    dt, track, steps = out["moved"]
    assert dt > 0.05 and track == 1 and steps == 1
    assert out["intensity"] == pytest.approx(0.5)


def test_panel_screenshots_are_not_blank(face: fc.Face, tmp_path: Path) -> None:
    from PIL import Image

    st = new_state(face)
    st.doc.run("key.add", controls=["jaw_open"], t=0.0, values={"jaw_open": 0.1})
    st.doc.run("key.add", controls=["jaw_open"], t=1.0, values={"jaw_open": 0.6})
    st.curve_controls.append("jaw_open")
    shots: dict[str, Path] = {}

    def test(ctx: Any) -> None:
        ctx.yield_(5)
        for panel in ("Viewport", "Controls", "Timeline", "Curves", "Library", "Teach"):
            ctx.window_focus(f"//{panel}")
            ctx.yield_(4)  # library thumbnails render one per frame
            p = tmp_path / f"{panel}.png"
            testing.capture(ctx, str(p), window=panel)
            shots[panel] = p
        # File > Export > Viewport picture writes the viewport as drawn
        assert on_gui(ctx, st, lambda: studio.export(st, tmp_path / "export.png"))
        shots["export"] = tmp_path / "export.png"

    run_app(st, test)
    for panel, p in shots.items():
        img = np.asarray(Image.open(p).convert("RGB"), dtype=np.float64)
        assert img.shape[0] > 50 and img.shape[1] > 50, panel
        # not one flat colour: a real panel has text, widgets or the face in it
        assert img.std() > 8.0, f"{panel} screenshot looks blank (std {img.std():.1f})"
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20, panel


def test_bad_file_is_a_message_not_a_crash(face: fc.Face, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema: mien/studio@1\nkeys: {jaw_open: [[0, nope]]}\n")
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        studio.open_path(st, bad)
        ctx.yield_(3)
        out["popup"] = [p.text for p in st.popups]
        ctx.item_click("//###mien_popup/OK##popup_ok")
        ctx.yield_(2)
        out["after"] = list(st.popups)

    run_app(st, test)
    assert len(out["popup"]) == 1 and "keys.jaw_open[0].value" in out["popup"][0] and str(bad) in out["popup"][0]
    assert out["after"] == []


def test_idle_viewport_does_not_redraw(face: fc.Face) -> None:
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.yield_(5)
        d0, f0 = st.draws, st.deforms
        ctx.yield_(10)
        out["idle"] = (st.draws - d0, st.deforms - f0)
        ctx.item_input_value("//Controls/jaw_open", 0.5)
        ctx.yield_(2)
        out["changed"] = (st.draws - d0, st.deforms - f0)

    run_app(st, test)
    assert out["idle"] == (0, 0)
    assert out["changed"][0] >= 1 and out["changed"][1] >= 1


def test_layout_is_remembered_in_the_config_folder(face: fc.Face, user_dirs: Path) -> None:
    from app.studio import paths

    st = new_state(face)

    def test(ctx: Any) -> None:
        ctx.yield_(3)

    run_app(st, test, remember_layout=True)
    ini = paths.layout_path()
    assert ini.parent == user_dirs / "config"
    assert ini.exists() and "[Window][Viewport]" in ini.read_text()


def test_dope_sheet_move_select_delete_and_interpolation(face: fc.Face) -> None:
    st = new_state(face)
    for t, v in ((0.0, 0.1), (1.0, 0.6), (1.5, 0.2)):
        st.doc.run("key.add", controls=["jaw_open"], t=t, values={"jaw_open": v})
    st.doc.history.clear()
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.set_ref("//Timeline")
        ctx.item_drag_with_delta("##key_jaw_open_1", imgui.ImVec2(60, 0))
        ctx.yield_(2)
        out["moved"] = [k.t for k in st.doc.keys_of("jaw_open")]
        out["steps"] = len(st.doc.history.undo_stack)
        ctx.item_click("##key_jaw_open_0")
        ctx.key_down(imgui.Key.mod_ctrl)
        ctx.item_click("##key_jaw_open_2")
        ctx.key_up(imgui.Key.mod_ctrl)
        out["selected"] = sorted(st.selected_keys)
        ctx.combo_click("##interp/muscle")
        out["interp"] = [k.interp for k in st.doc.keys_of("jaw_open")]
        ctx.key_press(imgui.Key.delete)
        ctx.yield_(2)
        out["left"] = [k.t for k in st.doc.keys_of("jaw_open")]
        ctx.item_double_click("##lane_jaw_open")
        ctx.yield_(2)
        out["added"] = len(st.doc.keys_of("jaw_open"))

    run_app(st, test)
    t0, t1, t2 = out["moved"]
    assert t0 == 0.0 and t2 == 1.5 and 1.05 < t1 < 1.5  # moved right, snapped to a frame
    assert abs(t1 * 30 - round(t1 * 30)) < 1e-9
    assert out["steps"] == 1
    assert [c for c, _ in out["selected"]] == ["jaw_open", "jaw_open"] and len(out["selected"]) == 2
    assert out["interp"][0] == "muscle" and out["interp"][1] == "linear"
    assert out["left"] == [t1]
    assert out["added"] == 2


def test_a_drag_draws_the_proxy_and_its_end_the_full_mesh(face: fc.Face) -> None:
    """Level of detail: while the slider is held the viewport deforms and draws the proxy (a subset of
    the mesh's vertices, deformed exactly like them); on release it draws the full mesh once, then an
    idle viewport draws nothing."""
    st = new_state(face)
    st.view.lod_min_vertices = 0  # the synthetic face is small: make it use a proxy anyway
    st.view.lod_vertices = 1200
    st.track_rect = ZM_L
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        for _ in range(200):  # the proxy is built off the GUI thread
            if st.proxy_renderer is not None:
                break
            ctx.yield_()
        out["ready"] = st.proxy_renderer is not None
        if not out["ready"]:
            return
        for _ in range(300):  # the library's thumbnails, drawn one a frame with the viewport's renderer
            if st.library is None or all(e.texture is not None or e.error is not None for e in st.library.entries):
                break
            ctx.yield_()
        ctx.yield_(2)
        out["idle_by"] = st.drawn_by
        d0 = dict(st.lod_draws)
        ctx.set_ref("//Controls")
        ctx.mouse_move(ZM_L)
        ctx.mouse_down(0)
        (x0, y0), (x1, y1) = st.item_rects[ZM_L]
        for u in (0.6, 0.7, 0.8, 0.9):
            ctx.mouse_move_to_pos(imgui.ImVec2(x0 + u * (x1 - x0), 0.5 * (y0 + y1)))
            ctx.yield_(2)
        out["during_by"] = st.drawn_by
        out["during"] = {k: st.lod_draws[k] - d0[k] for k in d0}
        out["held_state"] = st.current_state().copy()
        out["proxy_pos"] = np.asarray(on_gui(ctx, st, lambda: st.proxy_renderer.positions().copy()))
        out["kept"] = scene.proxy_of(st).vertices.copy()
        # With the CPU passes (a software rasteriser) the proxy repaints only what moved: its picture, held
        # still, equals one it draws whole.
        out["mode"] = scene.pass_mode(st)
        out["proxy_counts"] = dict(st.proxy_renderer.draw_counts)
        out["shown"] = on_gui(ctx, st, lambda: (st.proxy_renderer.read_image().copy(), st.proxy_renderer.last_draw))
        on_gui(ctx, st, lambda: (setattr(st.proxy_renderer, "partial", False), st.proxy_renderer.invalidate(),
                                 setattr(st, "needs_redraw", True)))
        ctx.yield_(3)
        out["redrawn"] = on_gui(ctx, st, lambda: (st.proxy_renderer.read_image().copy(),
                                                  st.proxy_renderer.last_draw))
        on_gui(ctx, st, lambda: setattr(st.proxy_renderer, "partial", True))
        ctx.mouse_up(0)
        ctx.yield_(3)
        out["after_by"] = st.drawn_by
        out["after"] = {k: st.lod_draws[k] - d0[k] for k in d0}
        d1 = dict(st.lod_draws)
        ctx.yield_(6)
        out["idle_after"] = {k: st.lod_draws[k] - d1[k] for k in d1}
        out["full_pos"] = gpu_positions(ctx, st)
        out["state"] = st.current_state().copy()
        # Playback is a gesture too: the proxy while playing, the full mesh once paused.
        on_gui(ctx, st, lambda: st.run("key.add", controls=[ZM_L], t=0.0, values={ZM_L: 0.0}))
        on_gui(ctx, st, lambda: st.run("key.add", controls=[ZM_L], t=1.0, values={ZM_L: 0.3}))
        ctx.item_click("//Timeline/Play##play")
        ctx.yield_(4)
        out["playing_by"] = st.drawn_by
        ctx.item_click("//Timeline/Pause##play")
        ctx.yield_(3)
        out["paused_by"] = st.drawn_by

    run_app(st, test)
    assert out["ready"], "the proxy renderer was never built"
    assert out["playing_by"] == "proxy" and out["paused_by"] == "full"
    assert out["idle_by"] == "full"
    assert out["during_by"] == "proxy"
    assert out["during"]["proxy"] >= 3 and out["during"]["full"] == 0, out["during"]
    # the proxy on the GPU is the full deformation at the kept vertices (float32 precision)
    cpu = fc.deform(face, out["held_state"])[out["kept"]]
    np.testing.assert_allclose(out["proxy_pos"], cpu, atol=1e-5 * face.height)
    assert out["after_by"] == "full"
    assert out["after"]["full"] == 1, "one full-quality frame when the gesture ends"
    assert out["idle_after"] == {"full": 0, "proxy": 0}
    np.testing.assert_allclose(out["full_pos"], fc.deform(face, out["state"]), atol=1e-5 * face.height)
    if out["mode"] == "cpu":
        assert out["proxy_counts"]["partial"] >= 2 and out["shown"][1] == "partial", out["proxy_counts"]
    assert out["redrawn"][1] == "full" and out["shown"][0].std() > 5
    np.testing.assert_array_equal(out["shown"][0], out["redrawn"][0])


def test_teach_drag_of_8_3_on_the_built_in_head_moves_only_its_own_muscles(tmp_path: Path) -> None:
    """Issue 17: drag the left mouth corner up and out in the studio on the built-in head. The controls
    that change are the left side's mouth muscles, nothing of the right side, the eyes, lids or head; the
    drag is one undo step and K keys the pose. Then a pinned point and a target out of reach: the pin holds
    and the marker shows the gap (the capture is kept when MIEN_GUI_SHOTS names a folder)."""
    import shutil

    head = fc.default_face()
    st = new_state(head)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.item_click("//Viewport/Teach")
        ctx.yield_(3)
        out["before"] = st.current_state().copy()
        ctx.item_drag_with_delta("//Viewport/##fdp_8.3", imgui.ImVec2(14, -14))
        ctx.yield_(2)
        out["after"] = st.current_state().copy()
        out["steps"] = len(st.doc.history.undo_stack)
        out["moved"] = st.teach.moved_controls
        ctx.key_press(imgui.Key.k)
        ctx.yield_(2)
        out["keyed"] = sorted(st.doc.keys)
        st.doc.undo()
        st.doc.undo()
        out["after_undo"] = st.current_state().copy()
        # A pin and a target out of reach (the brow pulled far down): the pin holds, the gap is shown.
        st.teach.pins = {"4.5"}
        p0 = np.asarray(on_gui(ctx, st, lambda: st.positions()[head.landmarks["4.5"]].copy()))
        ctx.item_drag_with_delta("//Viewport/##fdp_4.3", imgui.ImVec2(0, 60))
        ctx.yield_(3)
        out["pin_moved"] = float(np.linalg.norm(
            np.asarray(on_gui(ctx, st, lambda: st.positions()[head.landmarks["4.5"]].copy())) - p0))
        out["gap"] = st.teach.gap[3] if st.teach.gap is not None else 0.0
        out["gap_shown"] = on_gui(ctx, st, lambda: teach_gap(st))
        testing.capture(ctx, str(tmp_path / "teach.png"), window="Viewport")

    from app.studio.panels.teach import gap_shown as teach_gap

    run_app(st, test)
    if os.environ.get("MIEN_GUI_SHOTS"):
        shutil.copy(tmp_path / "teach.png", Path(os.environ["MIEN_GUI_SHOTS"]) / "teach.png")
    before, after = out["before"], out["after"]
    changed = {fc.NAMES[i] for i in np.flatnonzero(np.abs(after - before) > 0.005 * fc.SPAN)}
    assert after[fc.INDEX[ZM_L]] > 0.01, changed
    assert changed <= {ZM_L, "risorius_l", "levator_labii_l", "depressor_anguli_l", "orbicularis_oris",
                       "levator_labii_nasi_l"}, changed
    assert 1 <= len(changed) <= 3, changed
    assert set(out["moved"]) >= changed
    assert out["steps"] == 1, "one point drag must be one undo step"
    assert ZM_L in out["keyed"]
    np.testing.assert_array_equal(out["after_undo"], before)
    assert out["pin_moved"] < 1e-4
    assert out["gap"] > 0.3e-3 and out["gap_shown"] is not None


def test_rig_mode_open_mesh_move_a_point_save_reopen_and_a_slider_moves_it(face: fc.Face, tmp_path: Path) -> None:
    """Issue 12 item 3: File > Open mesh on the built-in head written as a PLY with its own feature points in
    a landmarks file (no detector needed), drag the left mouth corner's marker along the surface (one undo
    step, the rig refitted), save the face and its landmarks, reopen the face: a slider moves it, and the
    landmarks file rigs the mesh again as ``mien rig --landmarks`` would (the capture of the Rig mode is kept
    when MIEN_GUI_SHOTS names a folder)."""
    import shutil

    import trimesh

    from app.studio.actions import replace_document
    from facecore import lod, meshio
    from facecore.face import load_face
    from facecore.yamlio import dump_yaml

    # The built-in head's level-of-detail proxy: the same head and feature points in 20k vertices, so the
    # refits and the face file of this test take a quarter of the full head's time.
    head = lod.build_proxy(fc.default_face(), 20000).face
    mesh = tmp_path / "head.ply"
    trimesh.Trimesh(vertices=head.rest, faces=head.faces, process=False).export(mesh)
    landmarks = tmp_path / "head.landmarks.yaml"
    landmarks.write_text(dump_yaml({"schema": "mien/landmarks@1", "units": "m",
                                    "points": {k: int(v) for k, v in head.landmarks.items()}}))
    saved = tmp_path / "out" / "head.face.yaml"
    saved.parent.mkdir()
    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        # Refits and face files take seconds: give this test more than the engine's 60 s, which a loaded
        # machine can take. (How long a refit takes is for `mien bench`, not for this test.)
        imgui.test_engine.get_io(hello_imgui.get_imgui_test_engine()).config_watchdog_kill_test = 600.0
        ctx.window_focus("//Rig")
        ctx.yield_(2)
        ctx.item_click("//Rig/Open mesh...##rig_open")
        ctx.yield_(2)
        ctx.item_input_value("//###mien_popup/##popup_landmarks", str(landmarks))
        ctx.item_input_value("//###mien_popup/##popup_path", str(mesh))  # Enter opens
        ctx.yield_(4)
        out["opened"] = (st.face.n_vertices, dict(st.face.landmarks), st.rig.message, [p.text for p in st.popups])
        ctx.yield_(4)
        v0 = st.face.landmarks["8.3"]
        ctx.item_drag_with_delta("//Viewport/##rig_8.3", imgui.ImVec2(10, -12))
        ctx.yield_(4)
        out["moved"] = (v0, st.face.landmarks["8.3"], len(st.doc.history.undo_stack), st.rig.refit_ms)
        out["renderer_face"] = st.renderer is not None and st.renderer.face is st.face
        out["muscles"] = len(st.face.rig.muscles)
        testing.capture(ctx, str(tmp_path / "rig.png"), window="Viewport")
        testing.capture(ctx, str(tmp_path / "rig_panel.png"), window="Rig")
        st.doc.undo()
        ctx.yield_(2)
        out["undone"] = (st.face.landmarks["8.3"], st.renderer is not None and st.renderer.face is st.face)
        st.doc.redo()
        ctx.yield_(2)
        out["moved_face"] = st.face
        ctx.window_focus("//Rig")
        ctx.item_click("//Rig/Save face...##rig_save")
        ctx.yield_(2)
        ctx.item_input_value("//###mien_popup/##popup_path", str(saved))  # Enter saves
        ctx.yield_(2)
        out["popups"] = [p.text for p in st.popups]
        # Reopen the saved face and try it out with a slider.
        reopened = load_face(saved)
        on_gui(ctx, st, lambda: replace_document(st, Document(reopened, str(saved))))
        ctx.yield_(3)
        out["reopened"] = st.face is reopened
        p0 = gpu_positions(ctx, st)
        ctx.window_focus("//Controls")
        ctx.item_drag_with_delta("//Controls/" + ZM_L, imgui.ImVec2(80, 0))
        ctx.yield_(3)
        out["slider"] = (st.doc.value(ZM_L), float(np.abs(gpu_positions(ctx, st) - p0).max()))

    run_app(st, test)
    if os.environ.get("MIEN_GUI_SHOTS"):
        for name in ("rig.png", "rig_panel.png"):
            shutil.copy(tmp_path / name, Path(os.environ["MIEN_GUI_SHOTS"]) / name)
    n, points, message, popups = out["opened"]
    assert (n, message, popups) == (head.n_vertices, "", [])
    assert points == head.landmarks
    v0, v1, steps, _refit_ms = out["moved"]
    assert v1 != v0, "the marker drag did not move 8.3"
    assert steps == 1, "one marker drag must be one undo step"
    assert out["renderer_face"] and out["muscles"] == len(head.rig.muscles)
    # the marker moved up and out on the surface: the vertex it snapped to is left of and above the old one
    assert head.rest[v1][0] > head.rest[v0][0] and head.rest[v1][1] > head.rest[v0][1]
    assert out["undone"] == (v0, True)
    assert out["popups"] == []
    assert saved.exists()
    lm_saved = saved.with_name("head.landmarks.yaml")
    assert lm_saved.exists()
    assert out["reopened"]
    assert load_face(saved).landmarks == out["moved_face"].landmarks
    assert load_face(saved).landmarks["8.3"] == v1
    # the saved landmarks rig the mesh again from the command line's code path, to the same points
    assert meshio.rig_mesh(str(mesh), str(lm_saved)).landmarks == out["moved_face"].landmarks
    value, moved = out["slider"]
    assert value > 0.02 and moved > 1e-4 * head.height


def test_on_a_software_renderer_the_viewport_deforms_on_the_cpu_and_shows_the_same_face(face: fc.Face) -> None:
    """View > Deform on > Auto: the window's llvmpipe context (Xvfb) gets the CPU passes; choosing GPU
    shaders in that menu changes nothing the animator sees."""
    from app.render.cpu_passes import software_renderer

    st = new_state(face)
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.item_input_value(f"//Controls/{ZM_L}", 0.25)
        ctx.yield_(3)
        out["mode"] = scene.pass_mode(st)
        out["renderer_mode"] = on_gui(ctx, st, lambda: st.renderer.passes)
        out["positions"] = gpu_positions(ctx, st)
        out["cpu_image"] = on_gui(ctx, st, lambda: scene.viewport_image(st))
        ctx.set_ref("##MainMenuBar")
        ctx.menu_click("View/Deform on/GPU shaders")
        ctx.yield_(3)
        out["gpu_mode"] = on_gui(ctx, st, lambda: st.renderer.passes)
        out["gpu_image"] = on_gui(ctx, st, lambda: scene.viewport_image(st))

    run_app(st, test)
    want = "cpu" if software_renderer(st.gl_renderer) else "gpu"
    assert st.gl_renderer and out["mode"] == want and out["renderer_mode"] == want
    assert out["gpu_mode"] == "gpu" and st.view.passes == "gpu"  # set from the View menu
    r = st.current_state()
    assert r[fc.INDEX[ZM_L]] == pytest.approx(0.25)
    np.testing.assert_allclose(out["positions"], fc.deform(face, r), atol=1e-5 * face.height)
    a, b = out["cpu_image"].astype(np.int16), out["gpu_image"].astype(np.int16)
    assert a.shape == b.shape and a.std() > 5
    assert (np.abs(a - b) > 2).mean() < 2e-4


def test_a_window_run_gives_the_signals_back(tmp_path: Path) -> None:
    """imgui's test engine installs a crash handler for SIGPIPE (and SIGSEGV, SIGABRT ...) that crashes
    once the engine is gone. After a studio window driven by it, a write to a closed pipe (what the
    dataset's pool does to a worker that has just exited) must raise BrokenPipeError, not kill the
    process: in a fresh interpreter, so a regression fails this test instead of the whole run."""
    import subprocess
    import sys

    script = tmp_path / "after_window.py"
    script.write_text(
        "import os\n"
        "from imgui_bundle import imgui\n"
        "from imgui_bundle.immapp import testing\n"
        "from app.studio import app as studio\n"
        "studio.open_window(lambda: testing.run(lambda: imgui.text('x'), test_function=lambda ctx: ctx.yield_()))\n"
        "r, w = os.pipe()\n"
        "os.close(r)\n"
        "try:\n"
        "    os.write(w, b'12345678')\n"
        "except BrokenPipeError:\n"
        "    print('EPIPE')\n")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(script)], cwd=root, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(root)})
    assert out.returncode == 0 and out.stdout.strip().endswith("EPIPE"), (out.returncode, out.stdout[-300:],
                                                                         out.stderr[-300:])
