"""``fit_rig``: the whole template on one mesh, step by step."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import MienError
from ..face import PARTS
from ..rig import Eye, Head, Hinge, Jaw, Rig
from .fitter import EYE_PARTS, Fitter
from .frame import estimate_optional, missing_required
from .masks import pack_windows
from .muscles import place_muscles, place_sphincters
from .parts import JAW_OPEN_DEG, estimate_head_pivot, eye_centre, eyelid, head_weights, jaw_hinge, jaw_weights, tongue
from .regions import orbit_mask, regions, upper_side, window_region
from .windows import field_strength, muscle_window, sphincter_window

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def fit_rig(rest: F64, faces: I64, landmarks: Mapping[str, int], labels: NDArray[np.int16] | None = None,
            *, head_pivot: F64 | None = None) -> Rig:
    """Fit the template to a mesh.

    Parameters
    ----------
    rest : (V, 3) float64 rest positions, metres, any rigid frame (the face frame comes from the points)
    faces : (F, 3) int64 triangles
    landmarks : FDP id -> vertex index; must cover ``REQUIRED``
    labels : (V,) int16 indices into ``PARTS``; eyeballs (eye_l/eye_r or sclera/iris/pupil), teeth, gums and
        tongue get their rigid rigs when present; None means all skin
    head_pivot : (3,) the top of the spine (FDP 7.1) when known as an interior point; otherwise it is
        placed from 7.1 on the skin of the nape (or estimated from the ears / eyes)

    Returns the :class:`Rig`, validated.
    """
    missing = missing_required(landmarks)
    if missing:
        raise MienError(f"missing required feature points: {', '.join(missing)}")
    rest = np.asarray(rest, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    lab = np.zeros(len(rest), dtype=np.int16) if labels is None else np.asarray(labels, dtype=np.int16)
    fit = Fitter(rest, faces, lab, landmarks)
    fit.p = estimate_optional(fit.p)
    fr = fit.frame
    skin = fit.skin.astype(np.float64)

    # 1. regions: which side of the lip parting line, the brow, the subject's left and right halves, ...
    # Products of them, times a taper inside each muscle's zone, are the muscles' windows (step 4).
    upper = upper_side(fit)
    reg = regions(fit, upper)

    # 2. the linear muscles and the sphincters, from the muscle table
    muscles, spec_of, window_of = place_muscles(fit)
    sph, sph_window_of = place_sphincters(fit)
    window_of.update(sph_window_of)

    # 3. eyeballs and upper lids; the orbit region needs the lids
    eyes: dict[str, Eye] = {}
    eyelids: dict[str, Hinge] = {}
    eye_parts = np.isin(lab, [PARTS.index(p) for p in EYE_PARTS])
    for eye_side, s in (("l", 1.0), ("r", -1.0)):
        pup = fit.P("3.5" if s > 0 else "3.6")
        on_side = eye_parts & (fit.loc[:, 0] * s > 0)
        centre = eye_centre(fit, on_side, pup)
        if on_side.any():
            eyes[eye_side] = Eye(centre, -fr.ex, fr.ey.copy(), on_side.astype(np.float64))
        eyelids[eye_side] = eyelid(fit, eye_side, centre)
    reg["orbit"] = orbit_mask(fit, eyelids)

    # 4. masks: every muscle and sphincter gets its own smooth window (region x a taper inside its zone
    # and falloff), packed into as few shared masks as their supports allow (``pack_windows``).
    windows = {k: window_region(reg, skin, window_of[k]) * muscle_window(rest, m, spec_of[k].gain,
                                                                          spec_of[k].start)
               for k, m in muscles.items()}
    windows.update({k: window_region(reg, skin, window_of[k]) * sphincter_window(rest, s_) for k, s_ in sph.items()})
    strength = {k: field_strength(rest, m) for k, m in muscles.items()}
    strength.update({k: field_strength(rest, s_) for k, s_ in sph.items()})
    masks, slot_of = pack_windows(windows, strength)
    for k, m in muscles.items():
        m.mask = slot_of[k]
    for k, s_ in sph.items():
        s_.mask = slot_of[k]

    # 5. jaw, tongue, head
    hinge = jaw_hinge(fr, fit.p)
    mw = float(np.linalg.norm(fit.P("8.3") - fit.P("8.4")))
    jaw = Jaw(Hinge(hinge, fr.ex.copy(), jaw_weights(fit, hinge, upper), JAW_OPEN_DEG), fr.ez.copy(), fr.ex.copy(),
              mw)
    pivot = head_pivot if head_pivot is not None else estimate_head_pivot(fr, fit.p)
    head = Head(np.asarray(pivot, dtype=np.float64), np.stack([fr.ex, fr.ey, fr.ez], axis=1),
                head_weights(fit, pivot))
    rig = Rig(len(rest), muscles, sph, jaw, eyelids, eyes, tongue(fit), head, masks)
    rig.validate()
    return rig
