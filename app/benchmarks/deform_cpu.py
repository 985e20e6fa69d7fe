"""CPU deformation (issue 11): one frame of the forward model against the memory floor (a plain copy of
the positions) and against recomputing every muscle each frame, and a batch of states against as many
single calls. Every ratio is from the same run, so a loaded machine moves both sides together."""

from __future__ import annotations

import numpy as np

import facecore as fc
from facecore import compiled
from facecore.deform import evaluate
from facecore.face import Face

from . import BenchContext, Row, median_ms

# Targets of issue 11, printed beside the rows.
FRAME_MS = 1.0
VS_RECOMPUTE = 100.0
BATCH = 64
BATCH_GAIN = 3.0


def _faces(ctx: BenchContext) -> list[tuple[str, Face]]:
    from facecore.head import default_face

    out: list[tuple[str, Face]] = [("built-in head", default_face())]
    if not ctx.quick:
        # A ~50k-vertex synthetic face: another mesh of the size the built-in head aims at.
        out.append(("synthetic 50k", fc.synthetic_face(n_lat=200, n_lon=256)))
    return out


def _verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def rows(ctx: BenchContext) -> list[Row]:
    result: list[Row] = []
    rng = np.random.default_rng(1)
    for label, face in _faces(ctx):
        r = rng.uniform(fc.LO, fc.HI)  # all 39 controls active
        batch = rng.uniform(fc.LO, fc.HI, size=(BATCH, fc.N_CONTROLS))
        _ = face.model  # built once per face, as in use
        n = ctx.repeat(60, 15)
        t_copy = median_ms(lambda f=face: f.rest.copy(), n)
        t_frame = median_ms(lambda f=face, r=r: fc.deform(f, r), n)
        # the same model on numpy alone (what runs without numba, and the compiled loops' reference)
        t_numpy = median_ms(lambda f=face, r=r: evaluate(f.model, r, jit=False), max(5, n // 4), warmup=1)
        t_direct = median_ms(lambda f=face, r=r: fc.deform_direct(f, r), max(3, n // 10), warmup=1)
        t_batch = median_ms(lambda f=face, b=batch: fc.deform(f, b), max(3, n // 10), warmup=1) / BATCH
        # The same in float32 (dtype=np.float32: the loops in float32, half the memory).
        t_frame32 = median_ms(lambda f=face, r=r: fc.deform(f, r, dtype=np.float32), n)
        t_batch32 = median_ms(lambda f=face, b=batch: fc.deform(f, b, dtype=np.float32), max(3, n // 10),
                              warmup=1) / BATCH
        # What a batch must pay whatever it computes: writing its 64 frames into fresh memory (single calls
        # reuse one frame's worth, which stays in cache).
        t_fill = median_ms(lambda f=face: np.empty((BATCH, f.n_vertices, 3)).fill(1.0), max(3, n // 10),
                           warmup=1) / BATCH
        v = f"{face.n_vertices} vertices"
        result += [
            Row(f"deform cpu copy of the positions, memory floor ({label})", t_copy, "ms", v),
            Row(f"deform cpu frame, all 39 controls ({label})", t_frame, "ms",
                f"target <= {FRAME_MS:g} ms: {_verdict(t_frame <= FRAME_MS)}; {t_frame / t_copy:.1f}x the copy"),
            Row(f"deform cpu frame on numpy alone ({label})", t_numpy, "ms",
                f"compiled loops {'on' if compiled.available() else 'OFF (numba missing or MIEN_NO_JIT)'}: "
                f"{t_numpy / t_frame:.1f}x"),
            Row(f"deform cpu recompute every muscle ({label})", t_direct, "ms", v),
            Row(f"deform cpu speed-up frame vs recompute ({label})", t_direct / t_frame, "x",
                f"target >= {VS_RECOMPUTE:g}x: {_verdict(t_direct / t_frame >= VS_RECOMPUTE)}"),
            Row(f"deform cpu batch of {BATCH}, per state ({label})", t_batch, "ms", v),
            Row(f"deform cpu batch of {BATCH}, writing fresh frames alone, per state ({label})", t_fill, "ms",
                f"the batch's memory floor: {t_fill / t_frame:.2f}x a single frame"),
            Row(f"deform cpu batch gain per state vs single calls ({label})", t_frame / t_batch, "x",
                f"target >= {BATCH_GAIN:g}x: {_verdict(t_frame / t_batch >= BATCH_GAIN)}"),
            Row(f"deform cpu frame in float32 ({label})", t_frame32, "ms",
                f"dtype=np.float32: {t_frame / t_frame32:.2f}x the float64 frame"),
            Row(f"deform cpu batch of {BATCH} in float32, per state ({label})", t_batch32, "ms",
                f"{t_frame / t_batch32:.2f}x cheaper than float64 single calls (target {BATCH_GAIN:g}x: "
                f"{_verdict(t_frame / t_batch32 >= BATCH_GAIN)}), {t_frame32 / t_batch32:.2f}x float32 ones"),
        ]
    return result
