"""The region factors muscle windows are made of: (V,) arrays in [0, 1] over the mesh.

``upper`` / ``lower`` (which side of the lip parting line), ``brow`` (fading to nothing at the upper lid
margin), ``half`` / ``side`` (the subject's left or right half; ``side`` strictly one side), the brow's
``inner`` / ``outer`` partition, ``top`` (a fade over the upper forehead), ``orbit`` (around the eyes, eased
off at the lid margins) and ``skin``. :data:`.muscles.SIDED_FACTORS` come as ``_l`` and ``_r``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..rig import Hinge
from .fitter import Fitter, smoothstep

F64 = NDArray[np.float64]


def lip_line(fit: Fitter) -> tuple[float, float, float, float]:
    """The lip parting curve in frame units, y = y0 + k x^2, least squares through the inner lip points
    (2.2/2.3 midpoint, 2.6/2.8 and 2.7/2.9 midpoints, the inner corners 2.4/2.5, when given; the outer
    corners 8.3/8.4 otherwise). Returns (y0, k, corner |x| [es], rest gap between the lips [m])."""
    fr = fit.frame
    p = fit.p
    pts = [0.5 * (p["2.2"] + p["2.3"])]
    for a, b in (("2.6", "2.8"), ("2.7", "2.9")):
        if a in p and b in p:
            pts.append(0.5 * (p[a] + p[b]))
    corners = [p[k] for k in ("2.4", "2.5") if k in p] or [p["8.3"], p["8.4"]]
    loc = fr.local(np.array(pts + corners))
    design = np.stack([np.ones(len(loc)), loc[:, 0] ** 2], axis=1)
    y0, k = np.linalg.lstsq(design, loc[:, 1], rcond=None)[0]
    xc = float(np.mean(np.abs(fr.local(np.array([p["8.3"], p["8.4"]]))[:, 0])))
    gap = float(abs((p["2.2"] - p["2.3"]) @ fr.ey))
    return float(y0), float(k), xc, gap


def upper_side(fit: Fitter) -> F64:
    """(V,) 1 above the lip parting line, 0 below.

    Between the lips the two sides are told apart by their normals: the underside of the upper lip faces
    down, the top of the lower lip up, however close together the lips are at rest; a height threshold
    alone would split a closed mouth's 0.3 mm gap only if the parting line were known that exactly.
    Elsewhere the height above the parting line decides, with a step that widens past the corners into
    the cheeks so the skin there follows both lips.
    """
    y0, k, xc, gap = lip_line(fit)
    x, y = fit.loc[:, 0], fit.loc[:, 1]
    sep = (y - (y0 + k * np.minimum(x * x, xc * xc))) * fit.frame.eh
    beyond = np.maximum(np.abs(x) - 0.85 * xc, 0.0) * fit.frame.es
    width = max(0.5 * gap, 0.0005) + 0.9 * beyond
    out: F64 = smoothstep(-width, width, sep)
    ny = fit.normals @ fit.frame.ey
    slit = (np.abs(sep) < 0.04 * fit.frame.es) & (np.abs(x) < xc) & (np.abs(ny) > 0.35)
    out[slit] = (ny[slit] < 0).astype(np.float64)
    return out


def regions(fit: Fitter, upper: F64) -> dict[str, F64]:
    """(V,) factors in [0, 1] the muscles' windows are made of, by name (``"half_l"``, ``"brow"``, ...).

    The brow's lateral factors are a partition of unity (inner + outer = 1 across the brow, left + right = 1
    at the midline), so both frontalis bellies of both sides together lift the forehead as one smooth sheet
    and a single one fades out over a finger's width, with no seam where two zones meet. ``orbit`` needs
    the eyelids and is added by :func:`orbit_mask`.
    """
    x, y = fit.loc[:, 0], fit.loc[:, 1]
    ones = np.ones(fit.n)
    y_brow = float(np.mean([fit.frame.local(fit.P(k))[1] for k in ("4.3", "4.4")]))
    reg: dict[str, F64] = {"skin": ones, "upper": upper, "lower": 1.0 - upper, "brow": brow(fit)}
    for side, s in (("_l", 1.0), ("_r", -1.0)):
        xs = s * x
        half = smoothstep(-0.08, 0.08, xs)
        # The brow's inner / outer partition, measured along this brow from its inner end (4.1 / 4.2) to
        # its outer end (4.5 / 4.6): brows differ in length and set from head to head more than the eye
        # separation says.
        inner_x, outer_x = (abs(float(fit.frame.local(fit.P(k))[0])) for k in (
            ("4.1", "4.5") if s > 0 else ("4.2", "4.6")))
        u = (xs - inner_x) / (outer_x - inner_x)
        medial = 1.0 - smoothstep(0.08, 0.75, u)
        reg[f"half{side}"] = half
        # Strictly this side (0 from the midline across): windows of the two sides then never overlap and
        # share a mask slot; for muscles that do not reach the midline anyway.
        reg[f"side{side}"] = smoothstep(0.02, 0.15, xs)
        reg[f"inner{side}"] = half * medial
        reg[f"outer{side}"] = half * (1.0 - medial) * (1.0 - smoothstep(1.25, 1.68, u))
    # The forehead above the brows: the frontalis lifts the brows and the skin just above them; higher up
    # its pull fades out (the galea does not slide), so the skin gathers over a broad band, not at a point.
    reg["top"] = 1.0 - smoothstep(y_brow + 0.12, y_brow + 0.42, y)
    return reg


def brow(fit: Fitter) -> F64:
    """(V,) 1 over the forehead and brows, fading to 0 at the upper lid margin and below the eyes."""
    y = fit.loc[:, 1] * fit.frame.eh
    ym = 0.5 * (fit.frame.local(fit.P("3.1"))[1] + fit.frame.local(fit.P("3.2"))[1]) * fit.frame.eh
    yb = 0.5 * (fit.frame.local(fit.P("4.3"))[1] + fit.frame.local(fit.P("4.4"))[1]) * fit.frame.eh
    out: F64 = smoothstep(ym + 0.05 * (yb - ym), ym + 0.6 * (yb - ym), y)
    return out


def orbit_mask(fit: Fitter, eyelids: Mapping[str, Hinge]) -> F64:
    """(V,) where orbicularis oculi may pull: the skin around the eyes, eased off right at the lid margins
    so a squint narrows the eye without pushing the margins into the eyeball, and off altogether on the skin
    that lines the eye pocket inside the lids (it lies a hair from the eyeball)."""
    w = np.ones(fit.n)
    fr = fit.frame
    for side, h in eyelids.items():
        up = fit.P("3.1" if side == "l" else "3.2")
        r_lid = float(np.linalg.norm(up - h.pivot))
        d = np.linalg.norm(fit.rest - h.pivot, axis=1)
        w = w * (0.35 * smoothstep(r_lid - 0.03 * fr.es, r_lid, d)
                 + 0.65 * smoothstep(r_lid - 0.005 * fr.es, r_lid + 0.08 * fr.es, d))
    return w


def window_region(reg: Mapping[str, F64], skin: F64, factors: tuple[str, ...]) -> F64:
    """(V,) the skin times the named factors, multiplied in the order given."""
    out = skin.copy()
    for factor in factors:
        out = out * reg[factor]
    return out
