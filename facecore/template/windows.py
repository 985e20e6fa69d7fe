"""Each muscle's and sphincter's own window: a smooth taper to 0 inside its zone and falloff.

Waters' angular and radial cosines reach 0 at the zone edge and at Rf with a corner (a slope that jumps to
0); at a contraction of 0.2 that corner is a strain jump of ~0.5, which shades as a hard crease across the
cheek or the forehead. Multiplying by a smoothstep that is itself 0 there with zero slope makes the field
C1 everywhere: the skin bends instead of folding. The model (SPEC.md section 2) is unchanged; only the mask
carries the taper. The windows read a muscle's zone and falloff through the same coordinates the field
does (:func:`facecore.deform.muscle_polar`, :func:`facecore.deform.sphincter_local`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..deform import muscle_field, muscle_polar, sphincter_field, sphincter_local
from ..rig import Muscle, Sphincter
from .fitter import smoothstep

F64 = NDArray[np.float64]

# The fraction of a muscle's zone angle, and of its falloff beyond Rs, over which its window fades to 0.
WINDOW_EDGE = 0.5


def muscle_window(rest: F64, m: Muscle, gain: float = 1.0, start: float = 0.0) -> F64:
    """(V,) a smooth window for one Waters muscle over rest positions (V, 3): ``gain`` in the core of its
    zone, fading to 0 at the zone angle and at the falloff end; with ``start`` > 0, also fading in from the
    origin over that fraction of the length (:class:`.muscles.MuscleSpec`)."""
    dist, beta, _ = muscle_polar(rest, m.origin, m.insertion)
    zone = np.radians(m.zone_deg)
    ang = 1.0 - smoothstep((1.0 - WINDOW_EDGE) * zone, zone, beta)
    rs, rf = m.falloff_start, m.falloff_end
    rad = 1.0 - smoothstep(rs + (1.0 - WINDOW_EDGE) * (rf - rs), rf, dist)
    if start > 0.0:
        rad = rad * smoothstep(0.1 * start * m.length, start * m.length, dist)
    else:
        # Waters' inner falloff sin(pi D / 2 Rs) compresses the skin most at the origin (a strain of
        # c pi / 2), which folds it there; times this factor the field grows in proportion to D: the skin
        # over the muscle shortens evenly, by c, as the muscle does.
        xq = np.clip(0.5 * np.pi * dist / rs, 1e-6, 0.5 * np.pi)
        rad = rad * np.where(dist < rs, xq / np.sin(xq) * (2.0 / np.pi), 1.0)
    out: F64 = gain * ang * rad
    return out


def sphincter_window(rest: F64, s: Sphincter) -> F64:
    """(V,) the same taper for an elliptical sphincter: fading to 0 at the ellipse and at the depth limit,
    where f = 1 - e and the depth cosine reach 0 with a corner."""
    q, e = sphincter_local(rest, s.centre, s.frame, s.semi_axes)
    out: F64 = (1.0 - smoothstep(1.0 - 0.6 * WINDOW_EDGE, 1.0, e)) * (
        1.0 - smoothstep((1.0 - WINDOW_EDGE) * s.depth, s.depth, np.abs(q[:, 2])))
    return out


def field_strength(rest: F64, item: Muscle | Sphincter) -> F64:
    """(V,) the length of the muscle's or sphincter's own displacement per unit contraction, before any
    mask."""
    if isinstance(item, Muscle):
        d = muscle_field(rest, item.origin, item.insertion, item.zone_deg, item.falloff_start, item.falloff_end)
    else:
        d = sphincter_field(rest, item.centre, item.frame, item.semi_axes, item.depth, item.squeeze, item.pucker)
    out: F64 = np.linalg.norm(d, axis=1)
    return out
