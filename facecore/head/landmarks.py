"""The built-in head's MPEG-4 feature points (SPEC.md section 3), found on the generated skin.

Each point is picked by a geometric rule on the mesh (the front-most vertex at a height, the end of the lip
parting line, ...), not by a fixed vertex number, so the points stay right when the generator changes.
Points on the midline are picked among the seam vertices (x = 0 exactly); each right-side point is the
mirror image of its left-side point, so the feature points are exactly symmetric too.

Conventions where MPEG-4 leaves room (documented in docs/head.md):
  3.9 / 3.10  the lower edge of the lower lid below 3.3 / 3.4; 3.13 / 3.14 the upper lid crease
  7.1         the top of the spine lies inside the neck; the landmark is the nape vertex at its height on
              the midline, and the template moves it forward into the neck (``template.estimate_head_pivot``)
  10.1-10.10  ear top, back, lobe bottom, upper attachment, lower attachment (left odd, right even)
  11.1-11.6   hairline middle, right / left hairline border (11.2 right, 11.3 left), top of the skull,
              hair over the top (no hair: the same vertex as 11.4), back of the skull
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..face import PARTS
from ..template import mirror_fdp as _mirror
from . import design as D
from .generate import skin_shapes

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def skin_landmarks(pos: F64, lab: NDArray[np.int16], mirror: I64) -> dict[str, int]:
    """FDP id -> skin vertex index for every skin feature point (not the pupils 3.5 / 3.6)."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    seam = x == 0.0
    lips = np.isin(lab, [PARTS.index("lips"), PARTS.index("mouth")])
    lids = lab == PARTS.index("lids")
    outer = lab != PARTS.index("mouth")
    yc = D.STOMION_Y - 0.0012 * (x / D.MOUTH_HALF_WIDTH) ** 2

    def best(mask: NDArray[np.bool_], score: F64, what: str) -> int:
        idx = np.flatnonzero(mask)
        assert idx.size, f"no candidate vertex for feature point {what}"
        return int(idx[np.argmax(score[idx])])

    def front_at(x0: float, y0: float, what: str, cand: NDArray[np.bool_] | None = None, tol: float = 0.001
                 ) -> int:
        c = outer if cand is None else cand
        near = c & (np.abs(x - x0) < tol) & (np.abs(y - y0) < tol)
        return best(near, z, what)

    def nearest(p: object, cand: NDArray[np.bool_], what: str) -> int:
        d = np.linalg.norm(pos - np.asarray(p), axis=1)
        return best(cand, -d, what)

    lm: dict[str, int] = {}
    c = D.EYE_CENTRE
    # Chin, lips (inner then outer), nose: midline points on the seam.
    lm["2.1"] = best(seam & (z > 0.055) & (y < -0.09), -y, "2.1")
    lm["2.10"] = best(seam & (y > -0.108) & (y < -0.088), z, "2.10")
    lm["2.2"] = best(seam & lips & (y > yc) & (y - yc < 0.0005), z, "2.2")
    lm["2.3"] = best(seam & lips & (y < yc) & (yc - y < 0.0005), z, "2.3")
    lm["8.1"] = best(seam & (y > yc + 0.002) & (y < yc + 0.013), z, "8.1")
    lm["8.2"] = best(seam & (y < yc - 0.002) & (y > yc - 0.015), z, "8.2")
    lm["9.3"] = best(seam & (y > -0.045) & (y < 0.0), z, "9.3")
    lm["9.15"] = best(seam & (y > -0.049) & (y < -0.039) & (z > 0.08), -z, "9.15")
    # Left side, then mirrored.
    slit = lips & (np.abs(y - yc) < 0.0012) & (z > 0.072)
    lm["2.4"] = best(slit & (x > 0), x, "2.4")
    x24 = float(x[lm["2.4"]])
    band = np.abs(x - 0.5 * x24) < 0.0009
    lm["2.6"] = best(lips & band & (y > yc) & (y - yc < 0.0006), z, "2.6")
    lm["2.8"] = best(lips & band & (y < yc) & (yc - y < 0.0006), z, "2.8")
    corner = (lab == PARTS.index("lips")) & (np.abs(y - yc) < 0.0025) & (z > 0.07) & (x > 0)
    lm["8.3"] = best(corner, x, "8.3")
    x83 = float(x[lm["8.3"]])
    band = np.abs(x - 0.5 * x83) < 0.0009
    lm["8.5"] = best(band & (y > yc + 0.002) & (y < yc + 0.013) & outer, z, "8.5")
    lm["8.7"] = best(band & (y < yc - 0.002) & (y > yc - 0.015) & outer, z, "8.7")
    # Eyes: lid margins above and below the pupil, corners of the fissure.
    # The margins at mid-thickness of the lid, so closing the upper lid lands it on the lower one.
    r_mid = D.EYE_RADIUS + D.LID_GAP + 0.5 * D.LID_THICKNESS
    rr = np.linalg.norm(pos - c, axis=1)
    el = np.arctan2(y - c[1], z - c[2])
    col = lids & (np.abs(x - c[0]) < 0.0012) & (z > c[2] + 0.006) & (np.abs(rr - r_mid) < 0.0007)
    # 3.1 and 3.3 as a pair on the two margins (each within a degree and a half of its margin's extreme
    # elevation in the column) that share x and the distance from the eye centre as nearly as the mesh allows:
    # the closing lid turns 3.1 about the eye centre, and lands it on 3.3.
    up_c = np.flatnonzero(col & (y > c[1]))
    lo_c = np.flatnonzero(col & (y < c[1]))
    assert up_c.size and lo_c.size, "no candidate vertex for feature points 3.1 / 3.3"
    up_c = up_c[el[up_c] < el[up_c].min() + 1.5]
    lo_c = lo_c[el[lo_c] > el[lo_c].max() - 1.5]
    cost = (x[up_c][:, None] - x[lo_c][None, :]) ** 2 + (rr[up_c][:, None] - rr[lo_c][None, :]) ** 2
    i_up, i_lo = np.unravel_index(int(np.argmin(cost)), cost.shape)
    lm["3.1"], lm["3.3"] = int(up_c[i_up]), int(lo_c[i_lo])
    for fdp, xc, rise in (("3.7", D.EYE_OUTER_X, D.OUTER_CANTHUS_RISE), ("3.11", D.EYE_INNER_X, -0.0005)):
        dx = xc - c[0]
        dz = np.sqrt(max(r_mid ** 2 - dx ** 2, 0.0))
        lm[fdp] = nearest([xc, c[1] + rise, c[2] + dz], lids, fdp)
    lm["3.9"] = front_at(c[0], c[1] - 0.0105, "3.9")
    lm["3.13"] = front_at(c[0] - 0.001, c[1] + 0.0095, "3.13")
    # Brows along the brow ridge, cheeks, cheekbones, nostrils.
    lm["4.1"] = front_at(0.017, 0.0215, "4.1")
    lm["4.3"] = front_at(0.032, 0.0265, "4.3")
    lm["4.5"] = front_at(0.047, 0.0225, "4.5")
    lm["5.1"] = front_at(0.040, -0.036, "5.1")
    lm["5.3"] = front_at(0.049, -0.013, "5.3")
    nose_side = outer & (np.abs(y + 0.0385) < 0.001) & (z > 0.086) & (x > 0) & (x < 0.024)
    lm["9.1"] = best(nose_side, x, "9.1")
    # Ears.
    ear = (skin_shapes()["ear"].at(pos) < 0.0012) & (x > 0.06)
    lm["10.1"] = best(ear, y, "10.1")
    lm["10.3"] = best(ear & (x > 0.07), -z, "10.3")
    lm["10.5"] = best(ear, -y, "10.5")
    lm["10.7"] = nearest([0.066, 0.012, -0.002], ear, "10.7")
    lm["10.9"] = nearest([0.066, -0.028, 0.004], ear, "10.9")
    # Skull and hairline.
    lm["11.1"] = front_at(0.0, 0.075, "11.1", cand=seam, tol=0.002)
    lm["11.3"] = front_at(0.042, 0.066, "11.3", tol=0.0015)
    lm["11.4"] = best(seam, y, "11.4")
    lm["11.5"] = lm["11.4"]
    lm["11.6"] = best(seam & (y > 0.0) & (y < 0.06), -z, "11.6")
    # 7.1: the nape vertex at the height of the top of the spine (see the module docstring).
    lm["7.1"] = best(seam & (np.abs(y - D.HEAD_PIVOT[1]) < 0.003), -z, "7.1")
    for k in list(lm):
        m = _mirror(k)
        if m != k:
            lm[m] = int(mirror[lm[k]])
    return lm
