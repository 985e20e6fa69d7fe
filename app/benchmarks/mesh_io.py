"""Big files stay fast (issue 12 item 1): reading a 100k-vertex OBJ and rigging it. The OBJ is the built-in
head with its back half subdivided (each triangle 1-to-4 at shared edge midpoints, new vertices appended so
the feature points keep their indices), written with UVs and a material, as an artist's file would be."""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from . import BenchContext, Row

READ_S = 3.0
RIG_S = 10.0
TARGET_VERTICES = 100_000


def _big_obj(path: str) -> tuple[int, dict[str, int]]:
    """Write the benchmark OBJ; (vertex count, the head's landmarks)."""
    from facecore.head import default_face

    face = default_face()
    v, f = face.rest.copy(), face.faces.copy()
    need = TARGET_VERTICES - len(v)
    order = np.argsort(v[f].mean(axis=1)[:, 2])  # back of the head first
    take = order[: int(need * 0.7)]
    while True:
        sub = f[take]
        edges = np.sort(np.concatenate([sub[:, [0, 1]], sub[:, [1, 2]], sub[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        if len(uniq) >= need or len(take) == len(f):
            break
        take = order[: int(len(take) * 1.1) + 1]
    mid = len(v) + inv.reshape(3, -1).T  # (n, 3): midpoints of edges 01, 12, 20
    v = np.vstack([v, 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])])
    a, b, c = sub.T
    ab, bc, ca = mid.T
    new = np.concatenate([np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    keep = np.ones(len(f), dtype=bool)
    keep[take] = False
    f = np.vstack([f[keep], new])
    uv = (v[:, :2] - v[:, :2].min(axis=0)) / np.ptp(v[:, :2], axis=0)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("o head\n")
        np.savetxt(fh, v * 100.0, fmt="v %.6f %.6f %.6f")  # centimetres, as artists' heads often are
        np.savetxt(fh, uv, fmt="vt %.6f %.6f")
        fh.write("usemtl M_Face\n")
        np.savetxt(fh, np.repeat(f + 1, 2, axis=1), fmt="f %d/%d %d/%d %d/%d")
    return len(v), dict(face.landmarks)


def _naive_read(path: str) -> int:
    """A per-line Python reader (split every line, float() every number): what the numpy reader replaces."""
    verts, faces = [], []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                idx = [int(p.split("/")[0]) - 1 for p in parts[1:]]
                faces.extend([idx[0], idx[i], idx[i + 1]] for i in range(1, len(idx) - 1))
    return len(verts)


def rows(ctx: BenchContext) -> list[Row]:
    from facecore.meshio import read_obj, rig_arrays

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "big.obj")
        n, lm = _big_obj(path)
        mb = os.path.getsize(path) / 1e6
        t0 = time.perf_counter()
        data = read_obj(path)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        _naive_read(path)
        t_naive = time.perf_counter() - t0
        t0 = time.perf_counter()
        rig_arrays(data.positions, data.triangles, {k: int(i) for k, i in lm.items()}, units="cm",
                   surface=data.surface)
        t_rig = time.perf_counter() - t0
    return [
        Row(f"read a {n:,}-vertex OBJ ({mb:.0f} MB, UVs, quads as triangles)", t_read, "s",
            f"target < {READ_S:g} s: {'ok' if t_read < READ_S else 'MISSED'}; a per-line Python reader "
            f"{t_naive:.2f} s ({t_naive / t_read:.1f}x)"),
        Row(f"rig the {n:,}-vertex OBJ (feature points given)", t_rig, "s",
            f"target < {RIG_S:g} s: {'ok' if t_rig < RIG_S else 'MISSED'}"),
    ]
