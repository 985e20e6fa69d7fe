"""Face Mesh's 478 landmarks -> the points tracking uses, as one linear map (m, 478).

Rows, in order: the MPEG-4 feature points of :func:`app.landmarks.mapping.all_rules` (blends of landmarks)
plus the inner mouth corners 2.4 / 2.5 (TECH_NOTES: 308 / 78), then the stable points the expression's
pose is fitted to, then the rest of the upper face the head's rotation is read from, then the lid pairs
whose gaps give the eyelids.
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
#: The points the head's rotation is read from (``head_yaw``, ``head_pitch``, ``head_roll``): the whole
#: upper face, every landmark above the nose tip in a band 1.5 outer eye-corner spans wide, less the
#: lids, the brows and the irises, plus the four eye corners (chosen by that rule once, on the built-in
#: head's rendered frontal neutral; Face Mesh's topology is the same for every face). Its 179 points
#: average out the detector's own errors on each: on the closed loops (tests/test_track_loop.py) the
#: worst yaw 4.63 -> 3.44 degrees on the built-in head and 4.22 -> 3.35 on ICT, pitch 3.70 -> 3.18 and
#: 4.41 -> 3.23. The expression is still read through the pose of :data:`STABLE`: the upper cheeks among
#: these move with a smile, and that pose, taken out of the points, cost the jaw 0.05 of correlation.
HEAD_POSE = (
    3, 5, 6, 8, 9, 10, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 33, 34, 35, 47, 51, 54, 56, 67, 68, 69, 71,
    93, 100, 101, 103, 104, 108, 109, 110, 111, 112, 113, 114, 116, 117, 118, 119, 120, 121, 122, 123, 124,
    126, 127, 128, 130, 131, 133, 134, 137, 139, 142, 143, 151, 156, 162, 168, 174, 188, 189, 190, 193, 195,
    196, 197, 198, 209, 217, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232, 233, 234, 236, 243,
    244, 245, 247, 248, 251, 252, 253, 254, 255, 256, 257, 258, 259, 260, 261, 263, 264, 265, 277, 281, 284,
    286, 297, 298, 299, 301, 323, 329, 330, 332, 333, 337, 338, 339, 340, 341, 342, 343, 345, 346, 347, 348,
    349, 350, 351, 352, 353, 355, 356, 357, 359, 360, 362, 363, 366, 368, 371, 372, 383, 389, 399, 412, 413,
    414, 417, 419, 420, 429, 437, 441, 442, 443, 444, 445, 446, 447, 448, 449, 450, 451, 452, 453, 454, 456,
    463, 464, 465, 467,
)
#: Upper / lower lid landmarks facing each other, per eye (subject's left, right).
LIDS = (((386, 374), (385, 380), (387, 373)), ((159, 145), (158, 153), (160, 144)))
EXTRA_FDPS = {"2.4": ((308, 1.0),), "2.5": ((78, 1.0),)}


@dataclass(frozen=True)
class Layout:
    matrix: F64  # (m, 478)
    fdps: tuple[str, ...]  # the first len(fdps) rows
    stable: NDArray[np.int64]  # rows
    head: NDArray[np.int64]  # rows: the head's rotation (HEAD_POSE)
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

    def one(i: int) -> int:  # a row of landmark i alone; its index
        v = np.zeros(N_LANDMARKS)
        v[i] = 1.0
        rows.append(v)
        return len(rows) - 1

    stable = np.array([one(i) for i in STABLE], dtype=np.int64)
    at = dict(zip(STABLE, stable.tolist(), strict=True))
    head = [at[i] if i in at else one(i) for i in HEAD_POSE]
    lid_rows = [np.array([(one(up), one(low)) for up, low in eye], dtype=np.int64) for eye in LIDS]
    return Layout(np.array(rows), fdps, stable, np.array(head, dtype=np.int64), (lid_rows[0], lid_rows[1]))


def to_points(landmarks: F64, width: int, height: int, lay: Layout) -> F64:
    """(n, 478, 3) Face Mesh landmarks (x, y normalised, y down, z relative depth in image widths) ->
    (n, m, 3) points in pixels, x right, y up, z toward the camera (NaN rows stay NaN)."""
    lm = np.asarray(landmarks, dtype=np.float64)
    px = lm * np.array([width, -height, -width], dtype=np.float64)
    out: F64 = np.einsum("mk,nkc->nmc", lay.matrix, px)
    return out
