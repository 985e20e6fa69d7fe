"""``mien sheet``: a labelled grid of the end states of several units, to compare presets at a glance.

    mien sheet UNIT.yaml [UNIT.yaml ...] -o SHEET.png [--size WxH] [--columns N] [--view VIEW] [--face F]
               [--no-wrinkles] [--no-secondary]

Each cell is one unit's end state rendered at ``--size`` (default 320x320) with the unit's name under it.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from app.commands._options import count
from app.commands.compose import read_unit_arg
from facecore.errors import MienError

U8 = NDArray[np.uint8]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from app.render.camera import VIEWS

    p = sub.add_parser("sheet", help="a labelled grid of units' end states in one PNG")
    p.add_argument("units", nargs="+", metavar="UNIT.yaml", help="mien/unit@1 files or preset names")
    p.add_argument("-o", "--output", required=True, metavar="SHEET.png")
    p.add_argument("--size", default="320x320", metavar="WxH", help="size of each cell (default 320x320)")
    p.add_argument("--columns", type=count(1, 1000), help="cells per row (default: a near-square grid)")
    p.add_argument("--view", choices=list(VIEWS), default="front")
    p.add_argument("--face", metavar="FACE.yaml", help="a face file from mien rig (default: the built-in head)")
    p.add_argument("--frame", choices=["face", "head"], default="face",
                   help="what the view frames: the face, brows to chin (default), or the whole head")
    p.add_argument("--no-wrinkles", dest="wrinkles", action="store_false",
                   help="leave out the wrinkle shading (forehead lines, crow's feet, folds)")
    p.add_argument("--no-secondary", dest="secondary", action="store_false",
                   help="leave out the skin's secondary motion (cheek bunching, lower lid push, chin boss)")
    p.set_defaults(func=run)


def label_font(px: int):  # type: ignore[no-untyped-def]
    """Pillow's built-in scalable font at ``px`` pixels (a bitmap font on very old Pillow)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # pragma: no cover - Pillow < 10.1
        return ImageFont.load_default()


def sheet_layout(n: int, size: tuple[int, int], columns: int | None = None) -> tuple[int, int, int, int, int, int]:
    """(columns, rows, label strip height, padding, width, height) of a sheet of ``n`` cells of ``size``
    (w, h) pixels: what :func:`contact_sheet` draws, known before anything is rendered."""
    w, h = size
    cols = max(1, min(columns or math.ceil(math.sqrt(n)), n))
    rows = math.ceil(n / cols)
    strip = max(18, h // 9)
    pad = max(4, w // 40)
    return cols, rows, strip, pad, cols * w + (cols + 1) * pad, rows * (h + strip) + (rows + 1) * pad


def contact_sheet(cells: Sequence[U8], labels: Sequence[str], columns: int | None = None,
                  background: tuple[int, int, int] = (28, 29, 33)) -> U8:
    """Cells (all (h, w, 3)) in a grid, each with its label in a strip underneath; (H, W, 3) uint8."""
    from PIL import Image, ImageDraw

    if not cells:
        raise MienError("a sheet needs at least one unit")
    h, w = cells[0].shape[:2]
    cols, _, strip, pad, width, height = sheet_layout(len(cells), (w, h), columns)
    sheet = Image.new("RGB", (width, height), background)
    draw = ImageDraw.Draw(sheet)
    font = label_font(int(strip * 0.62))
    for k, (cell, label) in enumerate(zip(cells, labels, strict=True)):
        x0 = pad + (k % cols) * (w + pad)
        y0 = pad + (k // cols) * (h + strip + pad)
        sheet.paste(Image.fromarray(cell), (x0, y0))
        box = draw.textbbox((0, 0), label, font=font)
        tw = box[2] - box[0]
        draw.text((x0 + (w - tw) // 2, y0 + h + (strip - (box[3] - box[1])) // 2 - box[1]), label,
                  fill=(225, 225, 230), font=font)
    return np.asarray(sheet, dtype=np.uint8)


def run(args: argparse.Namespace) -> int:
    from app.render.camera import Camera
    from app.render.image import render_image
    from app.render.output import Progress, check_sheet_memory, parse_size, resolve_face, supersample_for, write_png

    if not str(args.output).lower().endswith(".png"):
        raise MienError(f"{args.output}: a sheet is written as .png")
    from facecore.yamlio import check_output_path

    size = parse_size(args.size)
    check_output_path(args.output)
    *_, width, height = sheet_layout(len(args.units), size, args.columns)
    check_sheet_memory(len(args.units), size, (width, height), str(args.output))
    units = [read_unit_arg(u) for u in args.units]
    face = resolve_face(args.face)
    if not getattr(args, "secondary", True):
        from facecore.bulges import with_secondary

        face = with_secondary(face, 0.0)
    camera = Camera.framed(face, args.view, aspect=size[0] / size[1], region=args.frame)
    cells = []
    bar = Progress(len(units), "sheet") if len(units) > 1 else None
    for k, unit in enumerate(units):
        cells.append(render_image(face, unit.end_state, size, camera=camera, supersample=supersample_for(size),
                                  wrinkles=getattr(args, "wrinkles", True)))
        if bar is not None:
            bar.step(k + 1)
    labels = [getattr(u, "name", None) or str(a) for u, a in zip(units, args.units, strict=True)]
    write_png(args.output, contact_sheet(cells, labels, args.columns))
    print(f"wrote {args.output} ({len(cells)} units)")
    return 0
