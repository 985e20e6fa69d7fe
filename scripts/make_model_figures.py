#!/usr/bin/env python3
"""The figures of docs/model.md, drawn with numpy and Pillow from facecore's own functions (no GL).

    python scripts/make_model_figures.py [DIR]      # default docs/; `make docs` runs it

- ``model_muscle.png``: one Waters muscle (``facecore.deform.muscle_field``) in its plane: the displacement
  length per unit contraction as brightness, arrows for its direction, the zone wedge and the Rs / Rf arcs.
- ``model_profile.png``: the eq. 1 velocity profile (``facecore.velocity_profile``) and the position it
  integrates to (``facecore.muscle_ease``), for contraction and its mirror, relaxation, against linear.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

INK = (40, 40, 48)
GRID = (225, 225, 230)
BLUE = (40, 90, 200)
ORANGE = (220, 110, 20)
GREY = (150, 150, 160)


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    for name in ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    return ImageFont.load_default()


def muscle_figure(path: Path) -> None:
    from facecore.deform import muscle_field

    origin, insertion = np.zeros(3), np.array([0.04, 0.0, 0.0])
    zone, rs, rf = 35.0, 0.03, 0.055
    w, h, scale = 560, 420, 8000.0  # pixels per metre
    ox, oy = 70, h // 2
    xs = (np.arange(w) - ox) / scale
    ys = (oy - np.arange(h)) / scale
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    d = muscle_field(pts, origin, insertion, zone, rs, rf)
    mag = np.linalg.norm(d, axis=1).reshape(h, w)
    t = mag / mag.max()
    rgb = np.stack([255 - 120 * t, 255 - 80 * t, 255 - 10 * t], axis=-1).astype(np.uint8)
    img = Image.fromarray(rgb, "RGB")
    dr = ImageDraw.Draw(img)
    f, fs = _font(15), _font(13)
    # zone wedge and falloff arcs
    for sgn in (-1, 1):
        a = math.radians(zone) * sgn
        dr.line([(ox, oy), (ox + rf * scale * 1.08 * math.cos(a), oy - rf * scale * 1.08 * math.sin(a))],
                fill=GREY, width=1)
    for r, label in ((rs, "Rs"), (rf, "Rf")):
        box = [ox - r * scale, oy - r * scale, ox + r * scale, oy + r * scale]
        dr.arc(box, -zone, zone, fill=ORANGE, width=2)
        dr.text((ox + r * scale + 5, oy - 40), label, fill=ORANGE, font=f)
    # arrows: displacement direction (toward the origin), length proportional to |d|
    for px in range(ox + 40, w - 20, 34):
        for py in range(30, h - 20, 34):
            k = py * w + px
            if t.ravel()[k] < 0.05:
                continue
            dx, dy = d[k, 0] * scale * 0.6, -d[k, 1] * scale * 0.6
            x1, y1 = px + dx * 0.5, py + dy * 0.5
            dr.line([(px, py), (x1, y1)], fill=INK, width=1)
            dr.ellipse([x1 - 1.5, y1 - 1.5, x1 + 1.5, y1 + 1.5], fill=INK)
    ix = ox + insertion[0] * scale
    dr.line([(ox, oy), (ix, oy)], fill=BLUE, width=3)
    dr.ellipse([ox - 5, oy - 5, ox + 5, oy + 5], fill=BLUE)
    dr.ellipse([ix - 5, oy - 5, ix + 5, oy + 5], outline=BLUE, width=2, fill=(255, 255, 255))
    dr.text((ox - 60, oy + 8), "origin V1", fill=BLUE, font=fs)
    dr.text((ix - 20, oy + 10), "insertion V2", fill=BLUE, font=fs)
    dr.text((ox + 110, oy + 150), f"zone angle Ω = {zone:g}°", fill=INK, font=fs)
    dr.text((10, 6), "|displacement| per unit contraction: darker = more;", fill=INK, font=fs)
    dr.text((10, 22), "each stroke ends at the dot, the way the skin moves", fill=INK, font=fs)
    img.save(path, optimize=True)


def _plot(dr: ImageDraw.ImageDraw, box: tuple[int, int, int, int], xr: tuple[float, float],
          yr: tuple[float, float], series: list[tuple[np.ndarray, np.ndarray, tuple[int, int, int], int]],
          title: str, xlabel: str, f: ImageFont.ImageFont | ImageFont.FreeTypeFont) -> None:
    x0, y0, x1, y1 = box

    def px(x: np.ndarray, y: np.ndarray) -> list[tuple[float, float]]:
        u = x0 + (x - xr[0]) / (xr[1] - xr[0]) * (x1 - x0)
        v = y1 - (y - yr[0]) / (yr[1] - yr[0]) * (y1 - y0)
        return list(zip(u.tolist(), v.tolist(), strict=True))

    for g in np.linspace(0, 1, 5):
        gx = x0 + g * (x1 - x0)
        gy = y1 - g * (y1 - y0)
        dr.line([(gx, y0), (gx, y1)], fill=GRID)
        dr.line([(x0, gy), (x1, gy)], fill=GRID)
        dr.text((gx - 8, y1 + 4), f"{xr[0] + g * (xr[1] - xr[0]):.2g}", fill=INK, font=f)
        dr.text((x0 - 34, gy - 7), f"{yr[0] + g * (yr[1] - yr[0]):.2g}", fill=INK, font=f)
    dr.rectangle(box, outline=INK)
    for xs, ys, colour, width in series:
        dr.line(px(xs, ys), fill=colour, width=width)
    dr.text((x0, y0 - 20), title, fill=INK, font=f)
    dr.text(((x0 + x1) // 2 - 30, y1 + 20), xlabel, fill=INK, font=f)


def profile_figure(path: Path) -> None:
    import facecore as fc
    from facecore.motion import MuscleProfile, relax_ease

    p = MuscleProfile()
    u = np.linspace(0.0, 1.0, 400)
    v = fc.velocity_profile(u, 1.0, 1.0, p)
    vr = fc.velocity_profile(u, 1.0, 1.0, p.mirrored())
    e, er = fc.muscle_ease(u, p), relax_ease(u, p)
    img = Image.new("RGB", (760, 350), (255, 255, 255))
    dr = ImageDraw.Draw(img)
    f = _font(13)
    top = 2.0
    _plot(dr, (60, 40, 350, 280), (0, 1), (0, top),
          [(u, np.ones_like(u), GREY, 1), (u, vr, ORANGE, 2), (u, v, BLUE, 2)],
          "velocity v(t) (eq. 1), change 1 over T = 1", "t / T", f)
    _plot(dr, (440, 40, 730, 280), (0, 1), (0, 1),
          [(u, u, GREY, 1), (u, er, ORANGE, 2), (u, e, BLUE, 2)], "position: the ease E(u) = ∫v", "u = t / T", f)
    dr.text((60, 325), f"blue: contraction (ε = {p.epsilon:g}, σ1 = {p.sigma1:g}, σ2 = {p.sigma2:g}); "
            "orange: relaxation, its mirror image in time; grey: linear", fill=INK, font=f)
    img.save(path, optimize=True)


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else ROOT / "docs"
    muscle_figure(out / "model_muscle.png")
    profile_figure(out / "model_profile.png")
    print(f"wrote {out / 'model_muscle.png'}, {out / 'model_profile.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
