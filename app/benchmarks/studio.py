"""The studio measured running: median frame time while a slider is being dragged, 1280x720, built-in head.

The studio runs in child processes (under ``xvfb-run`` when there is no display), one per measurement.
Mouse events go into ImGui before each frame, as the window system would send them: the button goes
down on the ``zygomatic_major_l`` slider and the mouse sweeps it back and forth, one new position per
frame, so every frame of the drag changes the face state (deform by transform feedback, redraw, ImGui on
top). The drag starts once the studio has settled: the library's thumbnails drawn and the interactive
proxy (``facecore.lod``) built. The frame time is the wall time between consecutive frames as the app's
own ``pre_new_frame`` sees it; only frames that deformed count. The same drag is measured with the level
of detail switched off (the full mesh every frame) and at half resolution. Idle frames (nothing changes,
idling off) are reported too: they redraw nothing in the viewport. A bare hello_imgui window of the same
size and window settings is measured as the floor the GUI itself costs on this machine (llvmpipe fills
and presents every pixel of the window every frame).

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
CONTROL = "zygomatic_major_l"


def rows(ctx: BenchContext) -> list[Row]:
    frames = ctx.repeat(90, 30)
    data = _run_child(frames)
    note = f"target <= {TARGET_MS:g} ms; {data['vertices']} vertices, viewport {data['viewport']}"
    proxy = f"proxy of {data['proxy_vertices']} vertices while dragging" if data.get("proxy_vertices") else \
        "no proxy (mesh below the level-of-detail threshold)"
    ratio = data["drag_full_ms"] / data["drag_ms"] if data["drag_ms"] > 0 else float("nan")
    teach = data["teach_ms"]
    out = [
        Row("studio frame during a teach drag of 8.3 (built-in head, 1280x720)", teach, "ms",
            f"target <= {TARGET_MS:g} ms: {'ok' if teach <= TARGET_MS else 'MISSED'}; the solver runs every "
            f"frame ({data['teach_frames']} frames); passes on the {data['passes'].upper()} "
            f"({data['gl_renderer']})"),
        Row("studio frame during the same teach drag, passes as shaders", data["teach_gpu_ms"], "ms",
            f"the transform-feedback passes forced (View passes = gpu): "
            f"{data['teach_gpu_ms'] / teach if teach > 0 else float('nan'):.2f}x the studio's own frame"),
        Row("studio frame while dragging a slider (built-in head, 1280x720)", data["drag_ms"], "ms",
            f"{note}; {proxy}"),
        Row("studio frame while dragging, full mesh (level of detail off)", data["drag_full_ms"], "ms",
            f"same drag, {ratio:.2f}x the proxy's frame"),
        Row("studio frame while dragging, viewport at half resolution", data["drag_half_ms"], "ms",
            "interactive_scale = 0.5 while dragging, with the proxy"),
        Row("studio idle frame (nothing changes)", data["idle_ms"], "ms", "idle viewport is not redrawn"),
        Row("bare hello_imgui window frame, 1280x720 (GUI floor)", data["floor_ms"], "ms",
            "the studio's window settings (no multisampling)"),
        *_pass_rows(data, "", "renderer", "built-in head"),
        Row("studio: renderer draw of the viewport, built-in head", data["draw_ms"], "ms",
            f"viewport {data['viewport']}"),
    ]
    if data.get("proxy_vertices"):
        out += [
            *_pass_rows(data, "proxy_", "proxy", f"{data['proxy_vertices']} of {data['vertices']} vertices"),
            Row("studio: proxy draw of the viewport", data["proxy_draw_ms"], "ms",
                f"{data['proxy_triangles']} triangles, viewport {data['viewport']}"),
        ]
    return out


def _pass_rows(data: dict[str, Any], tag: str, what: str, note: str) -> list[Row]:
    """A renderer's per-change passes (deformation, normals, wrinkle amplitudes) as the studio runs them
    and in the other mode, waited for with finish()."""
    mine = data["passes"]
    other = "gpu" if mine == "cpu" else "cpu"
    label = {"cpu": "on the CPU (compiled deform, normals, wrinkles)", "gpu": "as shaders (transform feedback)"}
    t, o = data[f"{tag}deform_ms"], data[f"{tag}deform_other_ms"]
    return [Row(f"studio: {what} passes {label[mine]}", t, "ms", f"{note}; the studio's choice here"),
            Row(f"studio: {what} passes {label[other]}", o, "ms", f"{note}; {o / t if t > 0 else float('nan'):.1f}x")]


def _run_child(frames: int) -> dict[str, Any]:
    """One child process per measurement (a fresh window each), merged."""
    out: dict[str, Any] = {}
    for mode in ("floor", "lod", "full", "half", "teach", "teach_gpu"):
        out[mode] = _child(["--mode", mode, "--frames", str(frames)])
    lod = out["lod"]
    return {
        "teach_ms": statistics.median(out["teach"]["drag"]) if out["teach"]["drag"] else float("nan"),
        "teach_frames": len(out["teach"]["drag"]),
        "teach_gpu_ms": statistics.median(out["teach_gpu"]["drag"]) if out["teach_gpu"]["drag"] else float("nan"),
        "passes": out["teach"].get("passes", "?"),
        "gl_renderer": out["teach"].get("gl_renderer", "?"),
        "drag_ms": statistics.median(lod["drag"]),
        "drag_full_ms": statistics.median(out["full"]["drag"]),
        "drag_half_ms": statistics.median(out["half"]["drag"]),
        "idle_ms": statistics.median(lod["idle"]),
        "floor_ms": out["floor"]["floor_ms"],
        **{k: lod.get(k, float("nan")) for k in ("deform_ms", "deform_other_ms", "draw_ms", "proxy_deform_ms",
                                                  "proxy_deform_other_ms", "proxy_draw_ms")},
        "frames": len(lod["drag"]),
        "vertices": lod["vertices"],
        "proxy_vertices": lod.get("proxy_vertices", 0),
        "proxy_triangles": lod.get("proxy_triangles", 0),
        "viewport": lod["viewport"],
    }


def _child(args: list[str]) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "app.benchmarks.studio", *args]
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
    """Median frame time of an empty hello_imgui window of the studio's size and window settings."""
    from imgui_bundle import hello_imgui, imgui, immapp

    from app.studio import app as studio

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
    if studio.WINDOW_SAMPLES is not None:
        rp.renderer_backend_options.open_gl_options.anti_aliasing_samples = studio.WINDOW_SAMPLES
    studio.open_window(lambda: immapp.run(rp))
    return statistics.median(times[10:])


#: Frames the studio gets to settle (thumbnails, the proxy) before the drag starts, at least and at most.
SETTLE = (40, 900)


def _settled(st: Any) -> bool:
    lib = st.library
    thumbs = lib is None or all(e.texture is not None or e.error is not None for e in lib.entries)
    lod_pending = (st.view.lod and st.face.n_vertices >= st.view.lod_min_vertices
                   and st.proxy_renderer is None and not st.teach.active)  # teach mode draws no proxy
    return bool(thumbs and not lod_pending and st.renderer is not None and st.camera is not None)


def _studio(frames: int, scale: float, lod: bool = True, teach: str | None = None,
            passes: str = "auto") -> dict[str, Any]:
    """Drag the slider with real mouse events (``io.add_mouse_pos_event`` before each frame, as the
    window system would send them), one new position per frame, and time the frames that deformed.
    ``teach``: drag that feature point's handle in teach mode instead (up and out, then back), so every
    frame runs a solver step."""
    from imgui_bundle import hello_imgui, imgui, immapp

    from app.studio import app as studio
    from app.studio.document import Document
    from app.studio.state import StudioState, load_face

    face = load_face(None)
    st = StudioState(Document(face, None), screenshot_mode=True)
    st.view.interactive_scale = scale
    st.view.lod = lod
    st.view.passes = passes
    st.track_rect = CONTROL if teach is None else f"fdp_{teach}"
    st.teach.active = teach is not None
    st.allow_idling = False  # every frame is a real frame, as while the animator's mouse moves
    rp = studio.make_runner_params(st, size=SIZE, remember_layout=False)
    rp.fps_idling.enable_idling = False
    idle = 20
    log: list[tuple[float, int]] = []  # (frame ms, deforms so far) for every frame
    frame = {"n": 0, "start": -1}
    parts: dict[str, float] = {}
    inner = rp.callbacks.pre_new_frame

    seen: dict[str, Any] = {}  # the renderers, for their draw counts once the window is gone

    def pre_new_frame() -> None:
        inner()
        seen.update({k: fr for k, fr in (("full", st.renderer), ("proxy", st.proxy_renderer)) if fr is not None})
        n = frame["n"]
        frame["n"] += 1
        log.append((st.frame_times[-1] if st.frame_times else 0.0, st.deforms))
        rect = st.item_rects.get(st.track_rect)
        if teach is not None and rect is not None and frame["start"] >= 0:
            rect = frame.setdefault("rect", rect)  # the handle moves with the face: keep where it was grabbed
        io = imgui.get_io()
        if frame["start"] < 0:
            if n >= SETTLE[1] or (n >= SETTLE[0] and rect is not None and _settled(st)):
                frame["start"] = n + 6
                parts.update(_parts(st))
            return
        if rect is None:
            hello_imgui.get_runner_params().app_shall_exit = True
            return
        (x0, y0), (x1, y1) = rect
        k = n - frame["start"]
        if k < 0:
            return
        u = ((k - 2) % 24) / 23.0  # a sweep there and back, one position per frame
        u = u if ((k - 2) // 24) % 2 == 0 else 1.0 - u
        if teach is not None:  # the handle's centre, then up and out by up to 12 px and back
            start = ((x0 + x1) / 2, (y0 + y1) / 2)
            at = (start[0] + 12.0 * u, start[1] - 12.0 * u)
        else:  # along the slider
            start = (x0 + 3, (y0 + y1) / 2)
            at = (x0 + 3 + u * (x1 - x0 - 6), (y0 + y1) / 2)
        if k == 0:
            io.add_mouse_pos_event(*start)
        elif k == 1:
            io.add_mouse_button_event(0, True)
        elif k < frames + 2:
            io.add_mouse_pos_event(*at)
        elif k == frames + 2:
            io.add_mouse_button_event(0, False)
        elif k > frames + 2 + idle:
            hello_imgui.get_runner_params().app_shall_exit = True

    rp.callbacks.pre_new_frame = pre_new_frame
    with studio.window_gl():
        studio.open_window(lambda: immapp.run(rp, studio.add_ons()))
    # A frame's time is measured at the start of the next one: frame i deformed when the count rose
    # between log entries i and i + 1, and its duration is entry i + 1's time.
    first = max(frame["start"], 0)
    drag = [log[i + 1][0] for i in range(first, len(log) - 1) if log[i + 1][1] > log[i][1]]
    tail = [ms for ms, _ in log[-idle:]]
    from app.studio.scene import pass_mode

    out = {"drag": drag, "idle": tail, "vertices": face.n_vertices, "passes": pass_mode(st),
           "gl_renderer": st.gl_renderer,
           "viewport": "x".join(str(v) for v in st.fb_size), "deforms": len(drag), "lod_draws": st.lod_draws,
           "draw_counts": {k: dict(fr.draw_counts) for k, fr in seen.items()},
           **parts}
    return out


def _time_renderer(st: Any, fr: Any, tag: str) -> dict[str, float]:
    """The renderer's per-change passes in the mode the studio gives it (``{tag}deform_ms``), the same
    passes in the other mode (``{tag}deform_other_ms``), and its draw of the viewport."""
    import numpy as np

    gl = st.gl
    mine = fr.passes
    other = "gpu" if mine == "cpu" else "cpu"
    times: dict[str, list[float]] = {"deform": [], "other": [], "draw": []}
    r = np.array(st.current_state())
    for k in range(7):
        for mode, key in ((other, "other"), (mine, "deform")):
            fr.passes = mode
            r[0] = 0.01 * (k + 1) + (0.001 if key == "other" else 0.0)
            t0 = time.perf_counter()
            fr.update(r)
            fr.ensure_deformed()
            gl.finish()
            times[key].append((time.perf_counter() - t0) * 1000.0)
        t1 = time.perf_counter()
        fr.draw(st.camera, st.fb_size)
        gl.finish()
        times["draw"].append((time.perf_counter() - t1) * 1000.0)
    fr.passes = mine
    return {f"{tag}deform_ms": statistics.median(times["deform"][2:]),
            f"{tag}deform_other_ms": statistics.median(times["other"][2:]),
            f"{tag}draw_ms": statistics.median(times["draw"][2:])}


def _parts(st: Any) -> dict[str, float]:
    """The renderers' share of a drag frame, in the studio's own context: deform (transform feedback and
    normals) and draw of the viewport, each waited for with ``finish``, for the full mesh and the proxy."""
    if st.renderer is None or st.camera is None:
        return {}
    out = _time_renderer(st, st.renderer, "")
    if st.proxy_renderer is not None:
        out.update(_time_renderer(st, st.proxy_renderer, "proxy_"))
        out["proxy_vertices"] = st.proxy_renderer.n_vertices
        out["proxy_triangles"] = st.proxy_renderer.n_triangles
        st.proxy_renderer.update(st.current_state())
    st.gl.screen.use()
    st.renderer.update(st.current_state())
    st.needs_redraw = True
    return out


def main(argv: list[str]) -> int:
    frames = int(argv[argv.index("--frames") + 1]) if "--frames" in argv else 90
    if "--quick" in argv:
        frames = 30
    mode = argv[argv.index("--mode") + 1] if "--mode" in argv else None
    if mode is None:  # everything, one child per measurement
        print(json.dumps(_run_child(frames)))
        return 0
    if mode == "floor":
        result: dict[str, Any] = {"floor_ms": _floor(max(30, frames // 2))}
    elif mode == "lod":
        result = _studio(frames, 1.0)
    elif mode == "full":
        result = _studio(frames, 1.0, lod=False)
    elif mode == "half":
        result = _studio(max(20, frames // 2), 0.5)
    elif mode == "teach":
        result = _studio(max(20, frames // 2), 1.0, teach="8.3")
    elif mode == "teach_gpu":
        result = _studio(max(20, frames // 2), 1.0, teach="8.3", passes="gpu")
    else:
        raise SystemExit(f"unknown --mode {mode!r}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
