"""docs/dataset_sheet.png: the images of docs/dataset_example.yaml with a few of their labels, and their
feature points drawn from the label table (what a user of the dataset sees).

    python scripts/make_dataset_sheet.py [docs]       # make docs runs it
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    import pyarrow.parquet as pq
    from PIL import Image, ImageDraw

    from app.cli import main as mien
    from app.commands.sheet import contact_sheet
    from app.render.output import write_png

    docs = Path(argv[0]) if argv else ROOT / "docs"
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "faces"
        assert mien(["dataset", str(ROOT / "docs" / "dataset_example.yaml"), "-o", str(out)]) == 0
        t = pq.read_table(out / "labels.parquet").to_pydict()
        pts = sorted({c[5:-2] for c in t if c.startswith("fp2d_") and c.endswith("_x")})
        cells, labels = [], []
        for i in range(min(16, len(t["file"]))):
            im = Image.open(out / t["file"][i]).convert("RGB")
            draw = ImageDraw.Draw(im)
            for p in pts:  # points on every fourth image only, so the faces themselves show too
                x, y = t[f"fp2d_{p}_x"][i], t[f"fp2d_{p}_y"][i]
                if i % 4 == 3 and np.isfinite(x):
                    draw.ellipse([x - 1.5, y - 1.5, x + 1.5, y + 1.5], fill=(90, 230, 120))
            cells.append(np.asarray(im))
            what = t["source"][i].split(":", 1)[1]
            labels.append(f"{what}{' (m)' if t['mirrored'][i] else ''} {t['head_yaw'][i]:+.0f}°")
        write_png(docs / "dataset_sheet.png", contact_sheet(cells, labels, columns=4))
    print(f"wrote {docs / 'dataset_sheet.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
