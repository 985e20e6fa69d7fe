"""Writing rendered frames (PNG, GIF, MP4), sizes from the command line, progress, and which face to use.

Shared by ``mien render``, ``mien sheet`` and ``mien docs-images``. Every write is atomic: a half-written
picture never replaces a good one.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError, OutputError
from facecore.face import Face
from facecore.yamlio import atomic_write_bytes, file_mode_for

U8 = NDArray[np.uint8]
FORMATS = (".png", ".gif", ".mp4")


def parse_size(text: str, option: str = "--size") -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); one clear error naming ``option`` otherwise."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise MienError(f"{option} {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    if not (8 <= w <= 8192 and 8 <= h <= 8192):
        raise MienError(f"{option} {text!r}: width and height must be between 8 and 8192 pixels")
    return w, h


# A GIF or MP4 keeps its frames in memory until it is written (a GIF needs them all for its one palette):
# beyond this many bytes of frames the command refuses before rendering rather than running out of memory.
FRAME_BUDGET = 4 << 30
# Above this many pixels a picture is drawn without 2x supersampling: the 2x framebuffer and its float
# average would take over 13 GB at 8192x8192, and an image that large needs no anti-aliasing from it.
SUPERSAMPLE_MAX_PIXELS = 4096 * 4096


def supersample_for(size: tuple[int, int]) -> int:
    """2 (the renderer's anti-aliasing) for ordinary sizes, 1 for very large pictures."""
    return 2 if size[0] * size[1] <= SUPERSAMPLE_MAX_PIXELS else 1


def check_frame_memory(n_frames: int, size: tuple[int, int], what: str) -> None:
    """One line when ``n_frames`` frames of ``size`` would not fit :data:`FRAME_BUDGET`."""
    need = n_frames * size[0] * size[1] * 3
    if need > FRAME_BUDGET:
        raise MienError(f"{what}: {n_frames} frames of {size[0]}x{size[1]} need {need / 2**30:.1f} GiB of memory "
                        f"(at most {FRAME_BUDGET / 2**30:.0f} GiB); lower --size or --fps")


# The largest picture Mien writes in one PNG (a sheet of many cells): the sheet, its copy in Pillow and the
# cells it is made of are all in memory at once, and PNG-encoding a picture this large takes minutes.
MAX_PICTURE_PIXELS = 16384 * 16384


def check_sheet_memory(n_cells: int, cell: tuple[int, int], sheet: tuple[int, int], what: str) -> None:
    """One line, before rendering, when a sheet of ``n_cells`` cells of ``cell`` pixels, ``sheet`` pixels in
    all, would be too large: beyond :data:`MAX_PICTURE_PIXELS`, or needing more than :data:`FRAME_BUDGET`
    bytes for the cells plus two copies of the sheet."""
    px = sheet[0] * sheet[1]
    need = (n_cells * cell[0] * cell[1] + 2 * px) * 3
    if px > MAX_PICTURE_PIXELS or need > FRAME_BUDGET:
        raise MienError(f"{what}: a sheet of {n_cells} cells of {cell[0]}x{cell[1]} is {sheet[0]}x{sheet[1]} "
                        f"pixels and needs {need / 2**30:.1f} GiB of memory (at most {MAX_PICTURE_PIXELS / 2**20:.0f} "
                        f"megapixels and {FRAME_BUDGET / 2**30:.0f} GiB); lower --size or give fewer units")


def output_format(path: str | os.PathLike[str]) -> str:
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise MienError(f"{path}: unknown output type {ext or '(none)'!r}; use .png, .gif or .mp4")
    return ext


def resolve_face(path: str | os.PathLike[str] | None) -> Face:
    """The face ``--face`` names, or the built-in head: :func:`app.faces.resolve_face`, the one rule every
    command and the studio share."""
    from app.faces import resolve_face

    return resolve_face(None if path is None else str(path))


def encode_png(img: U8) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def write_png(path: str | os.PathLike[str], img: U8) -> None:
    atomic_write_bytes(path, encode_png(img))


def write_gif(path: str | os.PathLike[str], frames: Sequence[U8], fps: float) -> None:
    """An endlessly looping GIF. One palette shared by all frames (taken from the middle frame, where the
    motion is), so the skin does not flicker between frames."""
    from PIL import Image

    if not frames:
        raise MienError(f"{path}: no frames to write")
    pal_src = Image.fromarray(frames[len(frames) // 2]).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=pal_src, dither=Image.Dither.FLOYDSTEINBERG) for f in frames]
    buf = io.BytesIO()
    duration = max(int(round(1000.0 / fps)), 20)  # browsers treat < 20 ms as 100 ms
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0,
                   optimize=False, disposal=1)
    atomic_write_bytes(path, buf.getvalue())


def write_mp4(path: str | os.PathLike[str], frames: Sequence[U8], fps: float) -> None:
    """H.264 MP4 through imageio-ffmpeg's bundled ffmpeg (works offline). Frames must have even sizes."""
    import imageio.v2 as iio

    from facecore.yamlio import check_regular_output

    target = Path(path)
    if target.is_dir():
        raise OutputError(target, "is a folder; give a file name")
    check_regular_output(target)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".mp4", dir=folder)
    except OSError as e:
        raise OutputError(target, f"cannot create files in folder {str(folder)!r} ({e.strerror or e})") from None
    os.close(fd)
    try:
        writer = iio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=8,
                                pixelformat="yuv420p", macro_block_size=2, ffmpeg_log_level="error")
        try:
            for f in frames:
                writer.append_data(f)
        finally:
            writer.close()
        with contextlib.suppress(OSError):  # mkstemp made it 0600
            os.chmod(tmp, file_mode_for(target))
        os.replace(tmp, target)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            raise OutputError(target, f"cannot write ({e.strerror or e})") from None
        raise


def even_size(size: tuple[int, int]) -> tuple[int, int]:
    """H.264 in yuv420p needs even width and height: round up."""
    return size[0] + size[0] % 2, size[1] + size[1] % 2


class Progress:
    """A one-line text progress bar on stderr (redrawn in place on a terminal, a few lines otherwise)."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None, width: int = 30,
                 unit: str = "frames", rate: bool = False, start: int = 0) -> None:
        self.total = max(total, 1)
        self.label = label
        self.unit = unit
        self.rate = rate  # also the rate and the time left
        self.start = start  # items already done before this run (a resumed dataset): not in the rate
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last_decile = -1

    def step(self, done: int) -> None:
        frac = min(done / self.total, 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.perf_counter() - self.t0
        line = f"{self.label} [{bar}] {done}/{self.total} {self.unit}, {elapsed:.1f} s"
        if self.rate and done > self.start and elapsed > 0:
            per_s = (done - self.start) / elapsed
            line += f", {per_s:.2f} {self.unit}/s, {max(self.total - done, 0) / per_s:.0f} s left"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done >= self.total else ""))
            self.stream.flush()
        else:
            decile = int(frac * 10)
            if decile != self._last_decile or done >= self.total:
                self._last_decile = decile
                self.stream.write(line + "\n")
                self.stream.flush()
