"""Face Mesh's 478 landmarks -> the points tracking uses, as one linear map (m, 478).

Rows, in order: the MPEG-4 feature points of :func:`app.landmarks.mapping.all_rules` (blends of landmarks)
plus the inner mouth corners 2.4 / 2.5 (TECH_NOTES: 308 / 78), then the stable points the head pose is
fitted to, then the lid pairs whose gaps give the eyelids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facecore.face import fdp_sort_key

F64 = NDArray[np.float64]
N_LANDMARKS = 478

#: Points that no expression moves much: the eye corners, the nose bridge down to the tip and the upper
#: forehead (brows and the glabella move with frontalis and corrugator, the cheeks and mouth with
#: everything).
STABLE = (33, 133, 362, 263, 168, 6, 197, 195, 5, 4, 10, 151)
#: Upper / lower lid landmarks facing each other, per eye (subject's left, right).
LIDS = (((386, 374), (385, 380), (387, 373)), ((159, 145), (158, 153), (160, 144)))
EXTRA_FDPS = {"2.4": ((308, 1.0),), "2.5": ((78, 1.0),)}


@dataclass(frozen=True)
class Layout:
    matrix: F64  # (m, 478)
    fdps: tuple[str, ...]  # the first len(fdps) rows
    stable: NDArray[np.int64]  # rows
    lids: tuple[NDArray[np.int64], NDArray[np.int64]]  # per eye (pairs, 2) rows (upper, lower)

    def row(self, fdp: str) -> int:
        return self.fdps.index(fdp)


def layout() -> Layout:
    from app.landmarks.mapping import all_rules

    rules = {k: r.blend for k, r in all_rules().items()}
    rules.update(EXTRA_FDPS)
    fdps = tuple(sorted(rules, key=fdp_sort_key))
    rows: list[F64] = []
    for k in fdps:
        v = np.zeros(N_LANDMARKS)
        for i, w in rules[k]:
            v[i] += w
        rows.append(v / v.sum())
    for i in STABLE:
        v = np.zeros(N_LANDMARKS)
        v[i] = 1.0
        rows.append(v)
    stable = np.arange(len(fdps), len(fdps) + len(STABLE))
    lid_rows = []
    for eye in LIDS:
        pairs = []
        for up, low in eye:
            for i in (up, low):
                v = np.zeros(N_LANDMARKS)
                v[i] = 1.0
                rows.append(v)
            pairs.append((len(rows) - 2, len(rows) - 1))
        lid_rows.append(np.array(pairs, dtype=np.int64))
    return Layout(np.array(rows), fdps, stable, (lid_rows[0], lid_rows[1]))


def to_points(landmarks: F64, width: int, height: int, lay: Layout) -> F64:
    """(n, 478, 3) Face Mesh landmarks (x, y normalised, y down, z relative depth in image widths) ->
    (n, m, 3) points in pixels, x right, y up, z toward the camera (NaN rows stay NaN)."""
    lm = np.asarray(landmarks, dtype=np.float64)
    px = lm * np.array([width, -height, -width], dtype=np.float64)
    out: F64 = np.einsum("mk,nkc->nmc", lay.matrix, px)
    return out
