"""``mien render``: a motion unit as a picture (one instant) or a movie (the whole unit), with no display.

    mien render UNIT.yaml -o OUT.png|.gif|.mp4 [--size WxH] [--fps N] [--time T]
                [--view front|three_quarter|side] [--face FACE.yaml] [--frame face|head]
                [--overlay muscles ...] [--wireframe] [--no-wrinkles] [--no-secondary]

A PNG shows one instant: the unit's end state, or the state at ``--time`` seconds. A GIF or MP4 shows
the whole unit sampled at ``--fps`` frames per second, with a progress bar on stderr. UNIT may also be a
preset name (``happy``). Rendering runs through EGL; if no OpenGL context can be made, one line says
which packages to install.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from app.commands._options import about, fps, instant
from app.commands.compose import read_unit_arg
from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from app.render.camera import VIEWS
    from app.render.renderer import OVERLAYS

    p = sub.add_parser("render", help="render a motion unit to PNG (one instant), GIF or MP4 (headless)")
    p.add_argument("unit", metavar="UNIT.yaml", help="a mien/unit@1 file or a preset name")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png|.gif|.mp4")
    p.add_argument("--size", default="640x640", metavar="WxH", help="image size in pixels (default 640x640)")
    p.add_argument("--fps", type=fps(120.0, lo=0.1), default=25.0, help="frames per second for GIF/MP4 (default 25)")
    p.add_argument("--time", type=instant, metavar="T", help="PNG: the instant in seconds (default: end state)")
    p.add_argument("--view", choices=list(VIEWS), default="front", help="camera (default front)")
    p.add_argument("--face", metavar="FACE.yaml", help="a face file from mien rig (default: the built-in head)")
    p.add_argument("--frame", choices=["face", "head"], default="face",
                   help="what the view frames: the face, brows to chin (default), or the whole head")
    p.add_argument("--overlay", nargs="+", choices=list(OVERLAYS), default=[], metavar="LAYER",
                   help=f"draw rig overlays: {', '.join(OVERLAYS)}")
    p.add_argument("--wireframe", action="store_true", help="draw the mesh edges")
    p.add_argument("--no-wrinkles", dest="wrinkles", action="store_false",
                   help="leave out the wrinkle shading (forehead lines, crow's feet, folds)")
    p.add_argument("--no-secondary", dest="secondary", action="store_false",
                   help="leave out the skin's secondary motion (cheek bunching, lower lid push, chin boss)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.render.camera import Camera
    from app.render.image import render_image
    from app.render.output import (
        Progress,
        check_frame_memory,
        even_size,
        output_format,
        parse_size,
        resolve_face,
        supersample_for,
        write_gif,
        write_mp4,
        write_png,
    )
    from facecore.motion import uniform_times
    from facecore.yamlio import check_output_path

    fmt = output_format(args.output)
    size = parse_size(args.size)
    check_output_path(args.output)
    if not (np.isfinite(args.fps) and 0 < args.fps <= 120):
        raise MienError(f"--fps {args.fps!r}: expected a number of frames per second in (0, 120]")
    if args.time is not None and fmt != ".png":
        raise MienError("--time picks one instant: it applies to .png output only")
    if args.time is not None and not np.isfinite(args.time):
        raise MienError(f"--time {args.time!r} is not a number of seconds")
    unit = read_unit_arg(args.unit)
    face = resolve_face(args.face)
    if not getattr(args, "secondary", True):
        from facecore.bulges import with_secondary

        face = with_secondary(face, 0.0)
    if fmt == ".mp4":
        size = even_size(size)
    camera = Camera.framed(face, args.view, aspect=size[0] / size[1], region=args.frame)
    options = {"camera": camera, "overlays": tuple(args.overlay), "wireframe": args.wireframe,
               "supersample": supersample_for(size), "wrinkles": getattr(args, "wrinkles", True)}

    if fmt == ".png":
        if args.time is not None and not unit.start <= args.time <= unit.end:
            edge = "end" if args.time > unit.end else "first key"
            print(f"mien: warning: --time {args.time:g} is outside the unit ({unit.start:g} .. {unit.end:g} s): "
                  f"showing its {edge} state", file=sys.stderr)
        r = unit.end_state if args.time is None else unit.sample(float(args.time))
        write_png(args.output, render_image(face, r, size, **options))
        when = "end state" if args.time is None else f"t = {args.time:g} s"
        print(f"wrote {args.output} ({size[0]}x{size[1]}, {when})")
        return 0

    with about(args.unit):
        times = uniform_times(unit.start, unit.end, float(args.fps))
    check_frame_memory(len(times), size, str(args.output))
    states = unit.sample(times).reshape(len(times), -1)
    frames = []
    bar = Progress(len(times), f"rendering {getattr(unit, 'name', 'unit')}")
    for k, r in enumerate(states):
        frames.append(render_image(face, r, size, **options))
        bar.step(k + 1)
    (write_gif if fmt == ".gif" else write_mp4)(args.output, frames, float(args.fps))
    print(f"wrote {args.output} ({len(frames)} frames, {size[0]}x{size[1]}, {args.fps:g} fps)", file=sys.stdout)
    return 0
