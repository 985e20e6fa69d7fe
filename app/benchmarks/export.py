"""glTF export of every preset on the built-in head: time and size, skinned (the default) and baked.

The skinned file should be the character's size whatever the clip (target: every preset within 1.3x the
GLB of the face alone) and within 0.5 mm of Mien's deformation at every frame; the baked one grows with
the clip's rotations. ``--quick`` exports three presets (the longest, one with lids, one still face) and
bakes only the yawn."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from . import BenchContext, Row

SIZE_RATIO = 1.3


def rows(ctx: BenchContext) -> list[Row]:
    from app.commands.export import sample_times
    from app.export.gltf import write_gltf
    from app.export.skinned import MAX_ERROR, skeleton_for, write_skinned
    from facecore.head import default_face
    from facecore.units import read_unit

    face = default_face()
    t0 = time.perf_counter()
    skeleton_for(face)
    out = [Row(f"export: skeleton of the built-in head ({skeleton_for(face).n_joints} joints)",
               time.perf_counter() - t0, "s", "once per face")]
    presets = sorted(Path(__file__).resolve().parents[2].joinpath("presets").glob("*.yaml"))
    if ctx.quick:
        presets = [p for p in presets if p.stem in ("yawn", "blink", "happy")]
    with tempfile.TemporaryDirectory() as d:
        alone = Path(d) / "face.glb"
        write_skinned(alone, face, np.zeros(1), np.zeros((1, 39)), name="face", check=False)
        base = alone.stat().st_size
        out.append(Row("export: the built-in head alone, skinned GLB", base / 1e6, "MB", "the size to stay near"))
        for p in presets:
            unit, _ = read_unit(p)
            t = sample_times(unit.start, unit.end, 30.0, unit.times)
            v = unit.sample(t).reshape(len(t), -1)
            t = t - min(float(t[0]), 0.0)
            glb = Path(d) / f"{p.stem}.glb"
            t0 = time.perf_counter()
            res = write_skinned(glb, face, t, v, name=p.stem)
            dt = time.perf_counter() - t0
            size = glb.stat().st_size
            ok = size <= SIZE_RATIO * base and res.max_error <= MAX_ERROR * face.height
            out.append(Row(f"export: {p.stem} skinned ({len(t)} frames)", size / 1e6, "MB",
                           f"{size / base:.2f}x the face, error {res.max_error * 1e3:.2f} mm, {dt:.1f} s "
                           f"(incl. the check); target <= {SIZE_RATIO}x, <= 0.5 mm: {'ok' if ok else 'MISSED'}"))
            if ctx.quick and p.stem != "yawn":
                continue
            t0 = time.perf_counter()
            write_gltf(glb, face, t, v, name=p.stem)
            dt = time.perf_counter() - t0
            out.append(Row(f"export: {p.stem} baked ({len(t)} frames)", glb.stat().st_size / 1e6, "MB",
                           f"{glb.stat().st_size / base:.2f}x the skinned face, {dt:.1f} s"))
    return out
