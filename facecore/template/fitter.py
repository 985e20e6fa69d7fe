"""Geometry queries on the mesh being rigged: its skin, normals and face frame, snapping to the skin and
sinking points toward the bone; and the smoothstep every window and weight is made of."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..deform import vertex_normals
from ..face import PARTS
from .frame import face_frame

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# Parts that are skin for the muscles (everything the muscles may pull); the rest are rigid parts.
# (The hair of the built-in head is its scalp: the muscles and the head turn it as skin.)
SKIN_PARTS: tuple[str, ...] = tuple(p for p in ("skin", "lids", "lips", "mouth", "brows", "hair") if p in PARTS)
EYE_PARTS: tuple[str, ...] = tuple(p for p in ("eye_l", "eye_r", "sclera", "iris", "pupil") if p in PARTS)


def smoothstep(e0: float | F64, e1: float | F64, x: F64) -> F64:
    """(same shape as x) 0 below ``e0``, 1 above ``e1``, 3t^2 - 2t^3 between: zero slope at both ends."""
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: F64 = t * t * (3.0 - 2.0 * t)
    return out


class Fitter:
    """One mesh being rigged: rest positions (V, 3), triangles (F, 3), part labels (V,) and feature points.

    ``p`` maps FDP ids to positions (the optional ones filled in by ``fit_rig``), ``frame`` is the face
    frame, ``loc`` every vertex in frame units (V, 3), ``skin`` (V,) bool the vertices muscles may pull.
    """

    def __init__(self, rest: F64, faces: I64, labels: NDArray[np.int16], landmarks: Mapping[str, int]) -> None:
        self.rest = rest
        self.faces = faces
        self.labels = labels
        self.n = len(rest)
        skin_ids = [PARTS.index(p) for p in SKIN_PARTS]
        self.skin = np.isin(labels, skin_ids)
        if not self.skin.any():
            self.skin = np.ones(self.n, dtype=bool)
        self.normals = vertex_normals(rest, faces)
        self.p = {k: rest[v] for k, v in landmarks.items()}
        self.frame = face_frame(self.p)
        from scipy.spatial import cKDTree

        # The outer skin only (not the inside of the mouth or the eye pockets) for snapping muscle ends;
        # not the hair either: a muscle ends on the skin, and a hair cap stands a centimetre off the skull.
        outer = self.skin & ~np.isin(labels, [PARTS.index("mouth"), PARTS.index("hair")])
        self.outer_idx = np.flatnonzero(outer)
        self.tree = cKDTree(rest[self.outer_idx])
        self.loc = self.frame.local(rest)

    def P(self, k: str) -> F64:  # noqa: N802 - FDP ids read as names
        """The position (3,) of feature point ``k``."""
        out: F64 = self.p[k]
        return out

    def snap(self, q: F64) -> tuple[F64, F64]:
        """The outer-skin vertex nearest to ``q`` and its normal."""
        _, i = self.tree.query(q)
        v = int(self.outer_idx[int(i)])
        return self.rest[v].copy(), self.normals[v].copy()

    def point(self, anchor: F64, offset: tuple[float, float, float], depth: float = 0.0) -> F64:
        """``anchor`` plus a frame offset, snapped to the skin, then ``depth`` es under it (bone)."""
        q = anchor + self.frame.world_offset(offset)
        s, nrm = self.snap(q)
        out: F64 = s - nrm * depth * self.frame.es
        return out
