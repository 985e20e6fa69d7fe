"""``mien docs-images DIR``: remake every picture in the docs from the built-in head and the presets.

    mien docs-images docs            # what `make docs` runs

Writes, into DIR: the head at rest from three views (``head_front.png``, ``head_three_quarter.png``,
``head_side.png``), the paper's experiments as end states (``happy.png``, ``sad.png``, ``vowel_o.png``,
``happy_o.png``, ``sad_o.png``, ``bittersweet.png``, like its figures 4 to 10) and all six in one sheet
(``experiments.png``), the yawn as ``yawn.gif``, and the rig overlays and wireframe (``rig_overlay.png``,
``head_wireframe.png``) for docs/rendering.md, and the 52 ARKit blendshapes of ``mien export --arkit`` in
one labelled sheet (``arkit_sheet.png``) for docs/arkit.md, and the wrinkle shading off and on for the
muscles that fold the skin (``wrinkles.png``, docs/rendering.md), and the skin's secondary motion as
geometry off and on (``secondary.png``, docs/rendering.md). Every file is rewritten atomically.
"""

from __future__ import annotations

import argparse

import numpy as np

from app.commands._options import fps
from facecore.errors import MienError
from facecore.yamlio import OutputSet

EXPERIMENTS: tuple[str, ...] = ("happy", "sad", "vowel_o", "happy_o", "sad_o", "bittersweet")
VIEW_FILES: dict[str, str] = {"front": "head_front.png", "three_quarter": "head_three_quarter.png",
                              "side": "head_side.png"}


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("docs-images", help="remake every picture of the docs (make docs)")
    p.add_argument("dir", metavar="DIR", help="where to write them (the repository's docs/)")
    p.add_argument("--size", default="512x512", metavar="WxH", help="still size (default 512x512)")
    p.add_argument("--gif-size", default="320x320", metavar="WxH", help="yawn GIF size (default 320x320)")
    p.add_argument("--fps", type=fps(120.0, lo=0.1), default=20.0, help="yawn GIF frame rate (default 20)")
    p.add_argument("--face", metavar="FACE.yaml", help="a face file from mien rig (default: the built-in head)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.render.output import parse_size
    from facecore.yamlio import check_output_folder

    size = parse_size(args.size)
    gif_size = parse_size(args.gif_size, "--gif-size")
    if not (np.isfinite(args.fps) and 0 < args.fps <= 120):
        raise MienError(f"--fps {args.fps!r}: expected a number of frames per second in (0, 120]")
    out = check_output_folder(args.dir)
    names = [*VIEW_FILES.values(), "head_wireframe.png", "rig_overlay.png", *(f"{u}.png" for u in EXPERIMENTS),
             "experiments.png", "yawn.gif", "arkit_sheet.png", "wrinkles.png", "secondary.png"]
    # Every target is checked first; the pictures are written into a temporary folder and moved into place
    # together at the end, so a failure halfway leaves DIR as it was.
    with OutputSet(out, names) as files:
        written = _make(args, files, size, gif_size)
    print(f"wrote {len(written)} pictures to {out}: {', '.join(written)}")
    return 0


def _make(args: argparse.Namespace, files: OutputSet, size: tuple[int, int], gif_size: tuple[int, int]
          ) -> list[str]:
    import facecore as fc
    from app.commands.compose import read_unit_arg
    from app.commands.sheet import contact_sheet
    from app.render.camera import Camera
    from app.render.image import render_image
    from app.render.output import Progress, resolve_face, write_gif, write_png
    from facecore.motion import uniform_times

    face = resolve_face(args.face)
    rest = fc.zeros()
    written: list[str] = []

    def save(name: str, img) -> None:  # type: ignore[no-untyped-def]
        write_png(files.path(name), img)
        written.append(name)

    # 1. The head at rest from the three standard views.
    for view, name in VIEW_FILES.items():
        save(name, render_image(face, rest, size, view))
    # The mesh close up, between the left eye and the left mouth corner, where the rig is densest.
    wire_cam = Camera.framed(face, "three_quarter", aspect=size[0] / size[1], region="face")
    near = [face.rest[face.landmarks[k]] for k in ("3.5", "8.3") if k in face.landmarks]
    if near:
        wire_cam.target = np.mean(near, axis=0)
        wire_cam = wire_cam.zoom(0.45)
    save("head_wireframe.png", render_image(face, rest, size, camera=wire_cam, wireframe=True))
    save("rig_overlay.png", render_image(face, rest, size, "three_quarter", region="face",
                                         overlays=("muscles", "sphincters", "points")))

    # 2. The paper's experiments (section 6 of SPEC.md), end states, front view.
    camera = Camera.framed(face, "front", aspect=size[0] / size[1], region="face")
    cells = []
    for unit_name in EXPERIMENTS:
        unit = read_unit_arg(unit_name)
        img = render_image(face, unit.end_state, size, camera=camera)
        save(f"{unit_name}.png", img)
        cells.append(img)
    small = [c[::2, ::2] for c in cells]
    save("experiments.png", contact_sheet(small, list(EXPERIMENTS), columns=3))

    # 3. The yawn, the paper's taught motion, as a GIF.
    yawn = read_unit_arg("yawn")
    times = uniform_times(yawn.start, yawn.end, float(args.fps))
    cam3 = Camera.framed(face, "three_quarter", aspect=gif_size[0] / gif_size[1], region="face")
    bar = Progress(len(times), "yawn.gif")
    frames = []
    for k, r in enumerate(yawn.sample(times)):
        frames.append(render_image(face, r, gif_size, camera=cam3))
        bar.step(k + 1)
    write_gif(files.path("yawn.gif"), frames, float(args.fps))
    written.append("yawn.gif")

    # 4. The ARKit pack, each shape at full weight, 52 cells of 0.43 the still size (220 at the default 512).
    cell = (max(16, round(size[0] * ARKIT_SCALE)), max(16, round(size[1] * ARKIT_SCALE)))
    save("arkit_sheet.png", arkit_sheet(face, cell))

    # 5. Wrinkles: each folding muscle group at its maximum, without and with the wrinkle shading.
    cell = (max(16, round(size[0] * WRINKLE_SCALE)), max(16, round(size[1] * WRINKLE_SCALE)))
    save("wrinkles.png", wrinkle_sheet(face, cell))

    # 6. The skin's secondary motion as geometry: the same muscles without and with it (no wrinkle shading,
    # so what changes is the mesh).
    save("secondary.png", secondary_sheet(face, cell))
    return written


ARKIT_SCALE = 0.43
ARKIT_CELL = (220, 220)
WRINKLE_SCALE = 0.6
#: The muscle groups of ``wrinkles.png``, each at its maximum: label -> controls.
WRINKLE_POSES: dict[str, tuple[str, ...]] = {
    "frontalis": ("frontalis_inner_l", "frontalis_inner_r", "frontalis_outer_l", "frontalis_outer_r"),
    "corrugator + procerus": ("corrugator_l", "corrugator_r", "procerus"),
    "orbicularis oculi": ("orbicularis_oculi_l", "orbicularis_oculi_r"),
    "zygomatic major": ("zygomatic_major_l", "zygomatic_major_r"),
    "mentalis": ("mentalis_l", "mentalis_r"),
}


def wrinkle_sheet(face, cell: tuple[int, int] = (307, 307)):  # type: ignore[no-untyped-def]
    """:data:`WRINKLE_POSES` on ``face``, front view of the face: a row without the wrinkle shading over a
    row with it, labelled: (H, W, 3)."""
    from app.commands.sheet import contact_sheet
    from app.render.camera import Camera
    from app.render.image import render_image
    from facecore.controls import HI, INDEX, from_mapping

    camera = Camera.framed(face, "front", aspect=cell[0] / cell[1], region="face")
    cells, labels = [], []
    for on in (False, True):
        for label, names in WRINKLE_POSES.items():
            r = from_mapping({n: HI[INDEX[n]] for n in names})
            cells.append(render_image(face, r, cell, camera=camera, wrinkles=on))
            labels.append(f"{label}{', wrinkles' if on else ''}")
    return contact_sheet(cells, labels, columns=len(WRINKLE_POSES))


#: The cells of ``secondary.png``: label -> (controls at their maximum, view).
SECONDARY_POSES: dict[str, tuple[tuple[str, ...], str]] = {
    "AU12 zygomatic": (("zygomatic_major_l", "zygomatic_major_r"), "front"),
    "AU12, 3/4": (("zygomatic_major_l", "zygomatic_major_r"), "three_quarter"),
    "AU6 orb. oculi": (("orbicularis_oculi_l", "orbicularis_oculi_r"), "front"),
    "AU17 mentalis, 3/4": (("mentalis_l", "mentalis_r"), "three_quarter"),
    "AU4 corrugator": (("corrugator_l", "corrugator_r"), "front"),
}


def secondary_sheet(face, cell: tuple[int, int] = (307, 307)):  # type: ignore[no-untyped-def]
    """:data:`SECONDARY_POSES` on ``face``: a row without the secondary motion (facecore.bulges; the
    muscles alone) over a row with it, no wrinkle shading, labelled: (H, W, 3)."""
    from app.commands.sheet import contact_sheet
    from app.render.camera import Camera
    from app.render.image import render_image
    from facecore.bulges import with_secondary
    from facecore.controls import HI, INDEX, from_mapping

    off = with_secondary(face, 0.0)
    cells, labels = [], []
    for which, f in (("", off), (" + bulges", face)):
        for label, (names, view) in SECONDARY_POSES.items():
            camera = Camera.framed(face, view, aspect=cell[0] / cell[1], region="face")
            r = from_mapping({n: HI[INDEX[n]] for n in names})
            cells.append(render_image(f, r, cell, camera=camera, wrinkles=False))
            labels.append(f"{label}{which}")
    return contact_sheet(cells, labels, columns=len(SECONDARY_POSES))


def arkit_sheet(face, cell: tuple[int, int] = ARKIT_CELL, columns: int = 8):  # type: ignore[no-untyped-def]
    """The 52 ARKit shapes of :mod:`facecore.arkit` on ``face``, front view of the face, labelled: (H, W, 3)."""
    from app.commands.sheet import contact_sheet
    from app.render.camera import Camera
    from app.render.image import render_image
    from app.render.output import Progress
    from facecore.arkit import ARKIT_NAMES, TABLE

    camera = Camera.framed(face, "front", aspect=cell[0] / cell[1], region="face")
    bar = Progress(len(TABLE), "arkit_sheet.png")
    cells = []
    for k, r in enumerate(TABLE):
        cells.append(render_image(face, r, cell, camera=camera))
        bar.step(k + 1)
    return contact_sheet(cells, list(ARKIT_NAMES), columns=columns)
