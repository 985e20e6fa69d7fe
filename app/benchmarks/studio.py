"""The studio measured running: median frame time while a slider is being dragged, 1280x720, built-in head.

The studio runs in a child process (under ``xvfb-run`` when there is no display) driven by imgui's test
engine: the mouse grabs the ``zygomatic_major_l`` slider and sweeps it back and forth, so every frame changes the
face state (deform by transform feedback, redraw at the interactive resolution, ImGui on top). The frame
time is the wall time between consecutive frames as the app's own ``pre_new_frame`` sees it. A bare
hello_imgui window of the same size is measured in the same run as the floor the GUI itself costs on
this machine (llvmpipe fills and presents every pixel of the window every frame).

Run alone: ``xvfb-run -a python -m app.benchmarks.studio [--quick]`` prints the JSON the rows come from.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from . import BenchContext, Row

SIZE = (1280, 720)
TARGET_MS = 33.0


def rows(ctx: BenchContext) -> list[Row]:
    frames = ctx.repeat(90, 30)
    data = _run_child(frames)
    note = f"target <= {TARGET_MS:g} ms; {data['vertices']} vertices, viewport {data['viewport']}"
    out = [
        Row("studio frame while dragging a slider (built-in head, 1280x720)", data["drag_ms"], "ms", note),
        Row("studio frame while dragging, full-resolution viewport", data["drag_full_ms"], "ms",
            "interactive_scale = 1 (no reduced resolution while dragging)"),
        Row("studio idle frame (nothing changes)", data["idle_ms"], "ms", "idle viewport is not redrawn"),
        Row("bare hello_imgui window frame, 1280x720 (GUI floor)", data["floor_ms"], "ms", "same run"),
    ]
    return out


def _run_child(frames: int) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "app.benchmarks.studio", "--frames", str(frames)]
    if not os.environ.get("DISPLAY"):
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            raise RuntimeError("no display and no xvfb-run: install xvfb xauth (see TECH_NOTES)")
        cmd = [xvfb, "-a", "-s", "-screen 0 1600x1000x24", *cmd]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, MIEN_DATA_DIR=tmp, MIEN_CONFIG_DIR=tmp)
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    for line in proc.stdout.splitlines()[::-1]:
        if line.startswith("{"):
            return dict(json.loads(line))
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
    raise RuntimeError(f"studio benchmark child failed (exit {proc.returncode}): {' | '.join(tail)}")


# ------------------------------------------------------------------------------------------ the child


def _floor(frames: int) -> float:
    """Median frame time of an empty hello_imgui window of the studio's size."""
    from imgui_bundle import hello_imgui, imgui, immapp

    times: list[float] = []
    last = [time.perf_counter()]

    def gui() -> None:
        now = time.perf_counter()
        times.append((now - last[0]) * 1000.0)
        last[0] = now
        imgui.text("floor")
        if len(times) > frames + 10:
            hello_imgui.get_runner_params().app_shall_exit = True

    rp = hello_imgui.RunnerParams()
    rp.callbacks.show_gui = gui
    rp.app_window_params.window_geometry.size = SIZE
    rp.fps_idling.enable_idling = False
    rp.ini_disable = True
    immapp.run(rp)
    return statistics.median(times[10:])


def _studio(frames: int, scale: float) -> dict[str, Any]:
    from imgui_bundle import imgui
    from imgui_bundle.immapp import testing

    from app.studio import app as studio
    from app.studio.document import Document
    from app.studio.state import StudioState, load_face

    face = load_face(None)
    st = StudioState(Document(face, None), screenshot_mode=True)
    st.view.interactive_scale = scale
    out: dict[str, Any] = {}

    def test(ctx: Any) -> None:
        ctx.yield_(20)  # let the layout settle and the library thumbnails render
        ctx.window_focus("//Teach")  # the teach tab in front: no thumbnails rendering during the drag
        ctx.yield_(5)
        info = ctx.item_info("//Controls/zygomatic_major_l")
        rect = info.rect_full
        y = (rect.min.y + rect.max.y) / 2
        x0, x1 = rect.min.x + 4, rect.max.x - 4
        ctx.mouse_move_to_pos(imgui.ImVec2(x0 + 2, y))
        ctx.yield_(2)
        ctx.mouse_down(0)
        n0 = len(st.frame_times)
        d0 = st.deforms
        for i in range(frames):
            u = (i % 20) / 19.0
            u = u if (i // 20) % 2 == 0 else 1.0 - u
            ctx.mouse_move_to_pos(imgui.ImVec2(x0 + u * (x1 - x0), y))
            ctx.yield_()
        ctx.mouse_up(0)
        out["drag"] = list(st.frame_times)[n0:]
        out["deforms"] = st.deforms - d0
        ctx.yield_(5)
        n1 = len(st.frame_times)
        ctx.yield_(20)
        out["idle"] = list(st.frame_times)[n1:]

    rp = studio.make_runner_params(st, size=SIZE, remember_layout=False)
    testing.run(test_function=test, runner_params=rp, add_ons_params=studio.add_ons())
    out["vertices"] = face.n_vertices
    out["viewport"] = "x".join(str(v) for v in st.fb_size)
    return out


def main(argv: list[str]) -> int:
    frames = int(argv[argv.index("--frames") + 1]) if "--frames" in argv else 90
    if "--quick" in argv:
        frames = 30
    floor = _floor(max(30, frames // 2))
    fast = _studio(frames, 0.5)
    full = _studio(max(20, frames // 3), 1.0)
    # Idle frames are paced by hello_imgui's idling (a few per second); what matters is that they redraw
    # nothing, so report the work per idle frame as the drag-free frame time minus the sleep: the median of
    # the shortest half.
    idle = sorted(fast["idle"])[: max(1, len(fast["idle"]) // 2)]
    result = {
        "drag_ms": statistics.median(fast["drag"]),
        "drag_full_ms": statistics.median(full["drag"]),
        "idle_ms": statistics.median(idle),
        "floor_ms": floor,
        "frames": len(fast["drag"]),
        "deforms": fast["deforms"],
        "vertices": fast["vertices"],
        "viewport": fast["viewport"],
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
