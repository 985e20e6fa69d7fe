"""The paper's rules (section 2.3 step 2), the comparison solver: the independent parts (head, eyes,
lids, jaw, tongue) inverted from the points each moves, then, with the rigid parts undone, each point's
muscle displacement by the zone rules (one muscle's zone: invert it; several: split over the two nearest,
eq. 3 with lambda = 1; under a sphincter: the direction rule). Its choices are listed in :mod:`facecore.solve`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..controls import HI, LO, N_CONTROLS, clamp, indices
from ..deform import LINEAR_INDEX, LINEAR_NAMES
from .common import F64, I64

if TYPE_CHECKING:
    from .lsq import Solver

__all__ = ["MUSCLE_NAMES_LIN", "PaperTables"]

# A muscle "covers" a point when one unit of contraction would move it more than this fraction of the mouth
# width: the zone edge, where the falloff has reached (almost) zero.
_ZONE_EPS = 1e-4

# The 23 linear muscles' names, in basis column order (the 3 sphincters follow them).
MUSCLE_NAMES_LIN: tuple[str, ...] = LINEAR_NAMES[:23]


class PaperTables:
    """Per-face tables for the paper's solver: which rigid part moves which point, which muscles and
    sphincters cover it, and how near each muscle is."""

    def __init__(self, s: Solver) -> None:
        self.s = s
        kin = s.kin
        k = len(s.ids)
        eps = _ZONE_EPS * s.mouth_width
        strength = np.linalg.norm(s.basis, axis=1)  # (k, 26): metres per unit contraction
        self.strength = strength
        self.covers = strength > eps  # (k, 26)
        n_lin = len(MUSCLE_NAMES_LIN)
        self.muscle_cols = np.arange(n_lin)
        self.sphincter_cols = np.arange(n_lin, len(LINEAR_NAMES))
        # Distance from each point to each muscle's line segment, origin to insertion: "nearest" in eq. 3.
        self.dist = np.full((k, n_lin), np.inf)
        for j, name in enumerate(MUSCLE_NAMES_LIN):
            m = s.face.rig.muscles.get(name)
            if m is None:
                continue
            a, b = m.origin, m.insertion
            t = np.clip(((s.rest - a) @ (b - a)) / float((b - a) @ (b - a)), 0.0, 1.0)
            self.dist[:, j] = np.linalg.norm(s.rest - (a + t[:, None] * (b - a)), axis=1)
        self.sphincter_centre = np.zeros((len(self.sphincter_cols), 3))
        self.sphincter_frame = np.repeat(np.eye(3)[None], len(self.sphincter_cols), axis=0)
        for i, col in enumerate(self.sphincter_cols):
            sp = s.face.rig.sphincters.get(LINEAR_NAMES[col])
            if sp is not None:
                self.sphincter_centre[i] = sp.centre
                self.sphincter_frame[i] = np.asarray(sp.frame, dtype=np.float64)
        # The independent parts and the points each is inverted from (SPEC.md section 5 step 2).
        no_muscle = ~self.covers.any(axis=1)
        stages = {st.name: st for st in kin.stages}
        weight = {name: kin.weights(st) for name, st in stages.items()}  # (k,) per part
        rigid_w = np.zeros(k)
        for name, w in weight.items():
            if name != "head":
                rigid_w = np.maximum(rigid_w, np.abs(w))
        self.parts: list[tuple[str, I64, NDArray[np.bool_]]] = []
        if "head" in weight:
            # The head from the points nothing else moves (skull, ears, nose bridge, eye corners).
            pts = no_muscle & (rigid_w == 0) & (weight["head"] > 0.99)
            self.parts.append(("head", _idx(["head_pitch", "head_yaw", "head_roll"]), pts))
        for kind in ("eye", "eyelid"):
            for name, st in stages.items():
                if name.startswith(kind + "_"):
                    self.parts.append((kind if kind == "eye" else "lid", np.array(st.controls, dtype=np.int64),
                                       weight[name] > 0.5))
        if "jaw" in weight:
            self.parts.append(("jaw", _idx(["jaw_open", "jaw_thrust", "jaw_slide"]), weight["jaw"] > 0.5))
        if "tongue" in weight:
            self.parts.append(("tongue", np.array(stages["tongue"].controls, dtype=np.int64),
                               weight["tongue"] > 0.5))

    def solve(self, sel: I64, y: F64, prev: F64, locked: NDArray[np.bool_], passes: int = 1) -> tuple[F64, int]:
        s = self.s
        r = prev.copy()
        given = np.zeros(len(s.ids), dtype=bool)
        given[sel] = True
        tgt = np.zeros((len(s.ids), 3))
        tgt[sel] = y
        lin_seen = np.zeros(len(LINEAR_NAMES), dtype=bool)
        for _ in range(passes):
            # 1. Independent parts: invert each part's own forward equation from the points it moves
            #    (damped Gauss-Newton over that part's controls only, everything else as it stands),
            #    head first: its points must be undone before the eyes, lids, jaw and tongue can be read.
            for _name, ctrls, pts in self.parts:
                use = pts & given
                free = [int(c) for c in ctrls if not locked[c]]
                if not use.any() or not free:
                    continue
                lock = np.ones(N_CONTROLS, dtype=bool)
                lock[free] = False
                part_sel = np.flatnonzero(use)
                r, _, _ = s._lsq(part_sel, tgt[part_sel], np.ones(len(part_sel)), r, r, lock, 10, s.smooth)
            # 2. Undo the rigid parts at every given point: what is left is the muscles' displacement.
            c, seen = self._muscles(r, sel, y, locked)
            lin_seen |= seen
            r[LINEAR_INDEX] = np.where(seen, c, prev[LINEAR_INDEX])
        return clamp(r), passes

    def _muscles(self, r: F64, sel: I64, y: F64, locked: NDArray[np.bool_]) -> tuple[F64, NDArray[np.bool_]]:
        """The 26 contractions from the pre-rigid displacements of the given points, by the paper's rules.

        Returns (c (26,), seen (26,)): which contractions some point determined.
        """
        s = self.s
        _, a, t = s._affine(r)
        # The rigid map is p = A q + t per point: its inverse takes each target back before the rigid parts.
        pre = np.linalg.solve(a[sel], (y - t[sel])[..., None])[..., 0]
        dp = pre - s.rest[sel]  # (s, 3): each point's muscle displacement, ΔP of eq. 3
        n_lin = len(self.muscle_cols)
        num = np.zeros(len(LINEAR_NAMES))
        den = np.zeros(len(LINEAR_NAMES))
        deferred: list[tuple[int, int, F64]] = []  # (point, sphincter column, ΔP): wait for the muscles
        for row, j in enumerate(sel):
            d = dp[row]
            cov_m = np.flatnonzero(self.covers[j, :n_lin])
            cov_s = self.sphincter_cols[self.covers[j, n_lin:]]
            if cov_s.size:
                sc = int(cov_s[np.argmax(self.strength[j, cov_s])])
                # Toward or away in the sphincter's own plane: its pucker (forward) is neither.
                frame = self.sphincter_frame[sc - n_lin][:2]
                toward = float((frame @ d) @ (frame @ (self.sphincter_centre[sc - n_lin] - s.rest[j]))) > 0.0
                if cov_m.size == 0 or toward:
                    # Moving toward the sphincter (or under it alone): the linear muscles come from the
                    # other points first, the sphincter from what they leave.
                    deferred.append((row, sc, d))
                    continue
                # Moving away from it: only the linear muscles act on this point.
            if cov_m.size == 0:
                continue
            # Eq. 3: the two nearest muscles, the displacement split along their directions, lambda = 1.
            near = cov_m[np.argsort(self.dist[j, cov_m])[:2]]
            fields = s.basis[j][:, near]  # (3, 1 or 2): displacement per unit contraction
            sol, *_ = np.linalg.lstsq(fields, d, rcond=None)
            # Each estimate counts by the muscle's pull at the point, squared (its own least squares).
            for col, cval in zip(near, sol, strict=True):
                wt = float(self.strength[j, col] ** 2)
                num[col] += wt * float(cval)
                den[col] += wt
        seen = den > 0
        c = np.where(seen, num / np.where(seen, den, 1.0), 0.0)
        c = np.clip(c, LO[LINEAR_INDEX], HI[LINEAR_INDEX])
        lin_locked = locked[LINEAR_INDEX]
        c = np.where(lin_locked, r[LINEAR_INDEX], c)
        for row, sc, d in deferred:
            j = int(sel[row])
            rem = d - s.basis[j][:, :n_lin] @ c[:n_lin]
            fld = s.basis[j][:, sc]
            wt = float(fld @ fld)
            num[sc] += float(rem @ fld)
            den[sc] += wt
            seen[sc] = True
        for sc in self.sphincter_cols.tolist():
            if den[sc] > 0 and not lin_locked[sc]:
                c[sc] = float(np.clip(num[sc] / den[sc], LO[LINEAR_INDEX[sc]], HI[LINEAR_INDEX[sc]]))
        return c, seen



def _idx(names: list[str]) -> I64:
    return np.array(indices(names), dtype=np.int64)
