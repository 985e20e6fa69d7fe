"""The rigid parts' rigs: eyeballs, upper lids, jaw, tongue and head, from the feature points and the mesh."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..face import PARTS
from ..rig import Hinge
from .fitter import Fitter, smoothstep
from .frame import FaceFrame
from .regions import lip_line

F64 = NDArray[np.float64]

# Fractions of es / eh, tuned on the built-in head and then fixed.
EYEBALL_DEPTH = 0.19  # eye centre behind the pupil, in es (12 mm for ES0 = 64 mm)
JAW_OPEN_DEG = 16.0  # jaw_open = 1 (SPEC.md: "1 = full opening"); incisors ~ 27 mm apart
LID_CLOSE_OVERSHOOT = 1.0  # the lid angle at closure 1 is exactly the rest opening


def eye_centre(fit: Fitter, eye_vertices: NDArray[np.bool_], pupil: F64) -> F64:
    """The eyeball's centre: a least-squares sphere through its sclera (or all its) vertices when the mesh
    has an eyeball, else EYEBALL_DEPTH behind the pupil."""
    fr = fit.frame
    if eye_vertices.sum() >= 10:
        sel = eye_vertices
        if "sclera" in PARTS:
            scl = eye_vertices & (fit.labels == PARTS.index("sclera"))
            if scl.sum() >= 10:
                sel = scl
        pts = fit.rest[sel]
        a = np.hstack([2 * pts, np.ones((len(pts), 1))])
        b = (pts ** 2).sum(axis=1)
        sol = np.linalg.lstsq(a, b, rcond=None)[0]
        c: F64 = sol[:3]
        return c
    out: F64 = pupil - fr.ez * EYEBALL_DEPTH * fr.es
    return out


def _elev(fit: Fitter, centre: F64) -> tuple[F64, F64, F64]:
    """Per vertex, relative to an eye centre in the face frame: elevation about x (deg, + up, 0 straight
    ahead), the angle from the forward axis (deg) and the frame-x offset (m)."""
    fr = fit.frame
    v = (fit.rest - centre) @ fr.rot.T
    el = np.degrees(np.arctan2(v[:, 1], v[:, 2]))
    fwd = np.degrees(np.arctan2(np.hypot(v[:, 0], v[:, 1]), v[:, 2]))
    return el, fwd, v[:, 0]


def eyelid(fit: Fitter, side: str, centre: F64) -> Hinge:
    """The upper lid: a hinge about the eye's horizontal axis through its centre, turning by the rest
    opening angle (3.1 to 3.3 seen from the centre) at closure 1.

    Rotating about the eyeball's own centre keeps every lid vertex at its distance from the centre, so a
    lid shaped around the eyeball cannot enter it. Across the fissure the weight is the opening there over
    the opening in the middle (0 at the corners), so the whole margin meets the lower lid, not just 3.1.
    """
    fr = fit.frame
    up, lo = ("3.1", "3.3") if side == "l" else ("3.2", "3.4")
    outer_c, inner_c = (fit.P("3.7"), fit.P("3.11")) if side == "l" else (fit.P("3.8"), fit.P("3.12"))
    el, fwd, xo = _elev(fit, centre)
    e_up = float(_elev_point(fr, centre, fit.P(up)))
    e_lo = float(_elev_point(fr, centre, fit.P(lo)))
    angle = (e_up - e_lo) * LID_CLOSE_OVERSHOOT
    xi = float((inner_c - centre) @ fr.ex)
    xe = float((outer_c - centre) @ fr.ex)
    x_mid = float((fit.P(up) - centre) @ fr.ex)
    dist = np.linalg.norm(fit.rest - centre, axis=1)
    r_lid = float(np.linalg.norm(fit.P(up) - centre))
    yo = (fit.rest - centre) @ fr.ey
    heights = (float((inner_c - centre) @ fr.ey), float((fit.P(up) - centre) @ fr.ey),
               float((fit.P(lo) - centre) @ fr.ey), float((outer_c - centre) @ fr.ey))
    across, along = _lid_profile(fit, el, fwd, xo, yo, dist, r_lid, (xi, x_mid, xe), heights, (e_up, e_lo))
    along = along * (1.0 - smoothstep(e_up + 24.0, e_up + 44.0, el))  # fading to 0 toward the brow
    near = 1.0 - smoothstep(r_lid + 0.03 * fr.es, r_lid + 0.09 * fr.es, dist)
    front = 1.0 - smoothstep(70.0, 95.0, fwd)  # the back of the eye pocket stays put
    w = across * along * near * front * fit.skin
    axis = fr.ex.copy()
    return Hinge(centre.copy(), axis, w, angle)


def _lid_profile(fit: Fitter, el: F64, fwd: F64, xo: F64, yo: F64, dist: F64, r_lid: float,
                 xs: tuple[float, float, float], hs: tuple[float, float, float, float],
                 es: tuple[float, float]) -> tuple[F64, F64]:
    """Per vertex: ``across``, the lid angle it needs over the angle at 3.1, and ``along``, 1 on the upper
    lid and 0 on the lower one, from the margins measured column by column across the fissure.

    Measured on the mesh where the lid opening is a hole: per column across the eye, the lowest elevation of
    the upper lid's edge (``m_up``) and the highest of the lower lid's (``m_lo``), told apart by their height
    against the line through the corners and the middle of the fissure (heights, not elevations: near the
    corners the eye centre is nearly level with the skin and elevations there are meaningless).
    ``across`` = (m_up - m_lo) / (opening at 3.1), so the whole margin lands on the lower lid, corners
    included; ``along`` switches between the two margins of the same column (a fixed elevation would leave
    the upper margin behind near the corners, where it is low, and tear it). A mesh with no hole there (the
    eye skinned over) gets an almond profile instead.
    """
    xi, x_mid, xe = xs
    h_in, h_up, h_lo, h_out = hs
    e_up, e_lo = es
    lo_x, hi_x = min(xi, xe), max(xi, xe)
    ring = fit.skin & (np.abs(dist - r_lid) < 0.05 * fit.frame.es) & (fwd < 65.0)
    # The fissure's middle line: through the corners and midway between 3.1 and 3.3 (height vs frame-x).
    xk = np.array([xi, x_mid, xe])
    hk = np.array([h_in, 0.5 * (h_up + h_lo), h_out])
    order = np.argsort(xk)

    def mid_at(xq: F64) -> F64:
        out: F64 = np.interp(xq, xk[order], hk[order])
        return out

    nb = 28
    edges = np.linspace(lo_x, hi_x, nb + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    m_up = np.full(nb, np.nan)
    m_lo = np.full(nb, np.nan)
    mid_v = mid_at(xo)
    half_w = 0.03 * fit.frame.es  # overlapping columns, each wider than the mesh spacing
    for b in range(nb):
        col = ring & (np.abs(xo - centres[b]) < half_w) & (xo > lo_x) & (xo < hi_x)
        upv, lov = el[col & (yo > mid_v)], el[col & (yo <= mid_v)]
        if upv.size and lov.size:
            m_up[b], m_lo[b] = upv.min(), lov.max()
    ok = np.isfinite(m_up) & (m_up > m_lo)
    angle = e_up - e_lo
    at_mid = float(np.interp(x_mid, centres[ok], (m_up - m_lo)[ok])) if ok.sum() >= 5 else 0.0
    if at_mid > 0.5 * angle:
        # Smooth the measured margins (a 3-bin running mean): one jagged vertex must not crease the lid.
        def smooth(v: F64) -> F64:
            vv = v[ok]
            pad = np.concatenate([vv[:1], vv, vv[-1:]])
            out: F64 = (pad[:-2] + pad[1:-1] + pad[2:]) / 3.0
            return out

        cu, up_s, lo_s = centres[ok], smooth(m_up), smooth(m_lo)
        # Beyond the outermost measured columns the opening closes to the corners.
        cu = np.concatenate([[lo_x], cu, [hi_x]])
        ends = [0.5 * (up_s[0] + lo_s[0]), 0.5 * (up_s[-1] + lo_s[-1])]
        up_s = np.concatenate([[ends[0]], up_s, [ends[1]]])
        lo_s = np.concatenate([[ends[0]], lo_s, [ends[1]]])
        mu = np.interp(xo, cu, up_s)
        ml = np.interp(xo, cu, lo_s)
        gap = np.maximum(mu - ml, 0.0)
        # Normalised by the smoothed opening at 3.1's column: that column turns by exactly the hinge angle.
        ref = float(np.interp(x_mid, cu, up_s) - np.interp(x_mid, cu, lo_s))
        inside = (xo > lo_x) & (xo < hi_x)
        across: F64 = np.where(inside, np.clip(gap / max(ref, 1e-6), 0.0, 1.1), 0.0)
        g = np.maximum(gap, 2.0)
        along: F64 = smoothstep(ml + 0.3 * g, mu - 0.05 * g, el)
        return across, along
    u = np.where((xo - x_mid) * (xi - x_mid) > 0, (xo - xi) / (x_mid - xi), (xe - xo) / (xe - x_mid))
    prof: F64 = np.clip(np.sin(0.5 * np.pi * np.clip(u, 0.0, 1.0)) ** 0.6, 0.0, 1.1)
    return prof, smoothstep(e_up - 6.0, e_up - 2.0, el)


def _elev_point(fr: FaceFrame, centre: F64, p: F64) -> float:
    v = fr.rot @ (p - centre)
    return float(np.degrees(np.arctan2(v[1], v[2])))


def jaw_weights(fit: Fitter, hinge: F64, upper: F64) -> F64:
    """(V,) the jaw weight: 1 on the lower lip, chin, lower teeth and gums and the tongue, 0 on the upper
    face, smooth over the cheeks and down the throat.

    In the side view, the skin below the line from the hinge to the mouth corner rides with the jaw; near
    the lips the lip parting line decides sharply (``upper``), farther out the blend widens to ~15 degrees.
    """
    fr = fit.frame
    rel = (fit.rest - hinge) @ fr.rot.T
    ang = np.degrees(np.arctan2(rel[:, 1], rel[:, 2]))
    c = fr.rot @ (0.5 * (fit.P("8.3") + fit.P("8.4")) - hinge)
    corner = float(np.degrees(np.arctan2(c[1], c[2]))) - 1.5
    below = 1.0 - smoothstep(corner - 14.0, corner + 12.0, ang)
    # The neck below the chin and the nape follow the head, not the jaw.
    throat = smoothstep(-118.0, -68.0, ang)
    behind = smoothstep(-0.15 * fr.es, 0.35 * fr.es, rel[:, 2])
    far = below * throat * behind
    # Blend from the sharp lip rule (around the mouth) to the wide one (cheeks).
    _, _, xc, _ = lip_line(fit)
    x, z = fit.loc[:, 0], fit.loc[:, 2]
    zc = float(fit.frame.local(fit.P("8.3"))[2])
    near_mouth = (1.0 - smoothstep(0.9 * xc, 1.6 * xc, np.abs(x))) * smoothstep(zc - 0.55, zc - 0.25, z)
    near_mouth = near_mouth * smoothstep(-1.05, -0.85, fit.loc[:, 1] - float(fit.frame.local(fit.P("2.1"))[1]))
    # Toward the corners the two lips share the jaw's motion: the lower lip's weight falls and the upper
    # lip's (near the parting line) rises to meet at a half at the commissure, so the open mouth is an oval
    # with pinched corners instead of a box whose sides are the slit's end walls.
    y0, k, _, _ = lip_line(fit)
    sep = (fit.loc[:, 1] - (y0 + k * np.minimum(x * x, xc * xc))) * fr.eh
    c = smoothstep(0.45, 1.05, np.abs(x) / xc) * (1.0 - smoothstep(0.0, 0.12 * fr.es, np.abs(sep)))
    lips = (1.0 - upper) * (1.0 - 0.5 * c) + upper * 0.5 * c
    w = near_mouth * lips + (1.0 - near_mouth) * far
    w = w * fit.skin
    lab = fit.labels
    for part in ("lower_teeth", "tongue"):
        w[lab == PARTS.index(part)] = 1.0
    # Gums: the lower ones (below the lip line) ride with the jaw.
    gums = lab == PARTS.index("gums")
    w[gums] = 1.0 - np.round(upper[gums]) if gums.any() else w[gums]
    out: F64 = np.clip(w, 0.0, 1.0)
    return out


def tongue(fit: Fitter) -> Hinge | None:
    """The tongue tip's hinge: about the tongue root (its back end), angle enough to lift the tip to the
    palate (the upper gum line), weight growing toward the tip."""
    t = fit.labels == PARTS.index("tongue")
    if t.sum() < 10:
        return None
    fr = fit.frame
    loc = (fit.rest - fr.origin) @ fr.rot.T
    zt = loc[t, 2]
    root_z, tip_z = float(zt.min()), float(zt.max())
    mid_y = float(np.median(loc[t, 1]))
    root = fr.origin + fr.ez * root_z + fr.ey * mid_y
    gums = fit.labels == PARTS.index("gums")
    palate_y = float(loc[gums, 1].max()) if gums.any() else mid_y + 0.25 * fr.es
    tip_y = float(loc[t, 1][np.argmax(zt)])
    length = tip_z - root_z
    angle = float(np.degrees(np.arctan2(palate_y - tip_y, length)))
    w = np.zeros(fit.n)
    w[t] = np.clip((zt - root_z) / length, 0.0, 1.0) ** 1.3
    return Hinge(root, -fr.ex.copy(), w, max(angle, 5.0))


def jaw_hinge(fr: FaceFrame, p: Mapping[str, F64]) -> F64:
    """The temporomandibular joint axis point on the midline: the condyle sits just in front of the tragus,
    at its height. With the ears known that is 40 % of the way up the ear's front attachment line (10.9, the
    lower attachment, to 10.7, the upper one) and 0.06 es in front of it; else below and in front of the
    ears as estimated from the eyes (an average adult face).

    A hinge this far back and up swings the lips mostly down as the jaw opens (the lower incisors move
    about 0.85 down, 0.5 back) and the chin down and back along its arc about the condyle."""
    if "10.9" in p and "10.10" in p and "10.7" in p and "10.8" in p:
        low = 0.5 * (p["10.9"] + p["10.10"])
        high = 0.5 * (p["10.7"] + p["10.8"])
        out: F64 = low + 0.4 * (high - low) + fr.ez * 0.06 * fr.es
    elif "10.9" in p and "10.10" in p:
        out = 0.5 * (p["10.9"] + p["10.10"]) + fr.ez * 0.06 * fr.es + fr.ey * 0.15 * fr.eh
    else:
        out = fr.origin + fr.ez * (-1.12 * fr.es) + fr.ey * (-0.10 * fr.eh)
    # On the midline (x = 0 in the frame): the hinge axis is x, so only its y and z matter.
    out = out - ((out - fr.origin) @ fr.ex) * fr.ex
    return out


def estimate_head_pivot(fr: FaceFrame, p: Mapping[str, F64]) -> F64:
    """FDP 7.1, the top of the spine, from 7.1 on the nape skin (moved 0.75 es forward into the neck), or,
    without 7.1, below the ears / behind the mouth."""
    if "7.1" in p:
        q = p["7.1"] + fr.ez * 0.75 * fr.es
    elif "10.5" in p and "10.6" in p:
        q = 0.5 * (p["10.5"] + p["10.6"]) + fr.ey * (-0.22 * fr.eh) + fr.ez * (-0.25 * fr.es)
    else:
        q = fr.origin + fr.ey * (-0.55 * fr.eh) + fr.ez * (-1.35 * fr.es)
    out: F64 = q - ((q - fr.origin) @ fr.ex) * fr.ex
    return out


def head_weights(fit: Fitter, pivot: F64) -> F64:
    """(V,) the neck weight: 1 on the head, fading to 0 from a little above the pivot (7.1) down to the
    base of the neck (the lowest vertex)."""
    fr = fit.frame
    yb = float(fit.loc[:, 1].min()) * fr.eh
    yp = float((pivot - fr.origin) @ fr.ey)
    ny = fit.loc[:, 1] * fr.eh
    return smoothstep(yb + 0.15 * (yp - yb), yp + 0.1 * fr.eh, ny)
