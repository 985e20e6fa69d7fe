"""``mien studio [FILE] [--face FACE.yaml] [--screenshot OUT.png --frames N]``: the desktop studio.

``mien`` alone opens it on the built-in head. With ``--screenshot`` it renders N frames, saves a PNG of
the window and exits (docs and smoke tests). FILE may be a studio document (``mien/studio@1``) or a unit
(``mien/unit@1``, whose frames become keys); a bad FILE is a message in the studio, not a crash.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from app.commands._options import count, instant
from facecore.errors import MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("studio", help="open the animation studio (the default command)")
    p.add_argument("file", nargs="?", metavar="FILE", help="a studio document or a unit to open")
    p.add_argument("--face", metavar="FACE.yaml", help="a rigged face (default: the built-in head)")
    p.add_argument("--screenshot", metavar="OUT.png", help="render --frames frames, save the window, exit")
    p.add_argument("--frames", type=count(1, 100_000), default=12, metavar="N", help="frames before --screenshot (12)")
    p.add_argument("--size", default="1600x1000", metavar="WxH", help="window size (1600x1000)")
    p.add_argument("--time", type=instant, default=None, metavar="T",
                   help="with --screenshot: put the playhead at T seconds (or 'end' of FILE with --time -1)")
    p.set_defaults(func=run)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise MienError(f"--size: expected WxH such as 1280x720, got {text!r}") from None
    if not (200 <= w <= 8192 and 200 <= h <= 8192):
        raise MienError(f"--size: {w}x{h} is outside 200..8192")
    return w, h


def run(args: argparse.Namespace) -> int:
    size = _size(args.size)
    if args.frames < 1:
        raise MienError(f"--frames must be at least 1, got {args.frames}")
    try:
        from app.studio import app as studio
        from app.studio.actions import check_file
    except ImportError as e:
        raise MienError(f"the studio cannot start: {e} (reinstall mien with its GUI dependencies)") from None
    if args.file:
        check_file(Path(args.file))  # a bad document is one line before any window or display question
    try:
        if args.screenshot:
            studio.screenshot(args.screenshot, args.file, args.face, frames=args.frames, size=size,
                              at_time=args.time)
            print(f"wrote {args.screenshot}")
            return 0
        return studio.run(args.file, args.face, size=size)
    except RuntimeError as e:
        # hello_imgui raises a plain RuntimeError when no window can be opened (no display).
        text = str(e).strip().splitlines()[0] if str(e).strip() else e.__class__.__name__
        raise MienError(f"cannot open a window ({text}); is a display available? "
                        "(for headless use: xvfb-run -a mien studio ...)") from None
