"""CPU deformation: the sparse displacement basis against recomputing every muscle each frame."""

from __future__ import annotations

import numpy as np

import facecore as fc
from facecore.face import Face

from . import BenchContext, Row, median_ms


def _faces(ctx: BenchContext) -> list[tuple[str, Face]]:
    from facecore.head import default_face

    out: list[tuple[str, Face]] = [("built-in head", default_face())]
    if not ctx.quick:
        # A ~50k-vertex synthetic face: the size the built-in head aims at.
        out.append(("synthetic 50k", fc.synthetic_face(n_lat=200, n_lon=256)))
    return out


def rows(ctx: BenchContext) -> list[Row]:
    result: list[Row] = []
    rng = np.random.default_rng(1)
    for label, face in _faces(ctx):
        r = rng.uniform(fc.LO, fc.HI)  # all 39 controls active
        _ = face.basis
        n = ctx.repeat(30, 8)
        t_basis = median_ms(lambda f=face, r=r: fc.deform(f, r), n)
        t_direct = median_ms(lambda f=face, r=r: fc.deform_direct(f, r), max(3, n // 3), warmup=1)
        v = f"{face.n_vertices} vertices"
        result += [
            Row(f"deform cpu basis ({label})", t_basis, "ms", v),
            Row(f"deform cpu recompute ({label})", t_direct, "ms", v),
            Row(f"deform cpu speed-up basis vs recompute ({label})", t_direct / t_basis, "x", "same run"),
        ]
    return result
