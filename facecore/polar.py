"""Triangles for meshes laid out as rings between two poles (UV spheres, eyeballs).

Vertex layout: index 0 is the first pole, then ``n_rings`` rings of ``n_lon`` vertices each, then the
second pole. Used by the synthetic test face and the built-in head's eyeballs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def polar_faces(pos: F64, n_rings: int, n_lon: int, centre: F64) -> NDArray[np.int64]:
    """(F, 3) triangles joining the poles and rings of ``pos`` (laid out as above), wound so their normals
    point away from ``centre`` (the parametrisation's handedness would otherwise decide it)."""

    def idx(i: int, j: int) -> int:
        return 1 + i * n_lon + (j % n_lon)

    last = len(pos) - 1
    f: list[tuple[int, int, int]] = []
    for j in range(n_lon):
        f.append((0, idx(0, j), idx(0, j + 1)))
        f.append((last, idx(n_rings - 1, j + 1), idx(n_rings - 1, j)))
    for i in range(n_rings - 1):
        for j in range(n_lon):
            a, b, c, d = idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1)
            f.append((a, c, b))
            f.append((b, c, d))
    faces = np.array(f, dtype=np.int64)
    v0, v1, v2 = pos[faces[:, 0]], pos[faces[:, 1]], pos[faces[:, 2]]
    outward = np.einsum("ij,ij->i", np.cross(v1 - v0, v2 - v0), (v0 + v1 + v2) / 3 - centre) > 0
    faces[~outward] = faces[~outward][:, ::-1]
    return faces
