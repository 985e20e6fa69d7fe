"""The rig template: every muscle, sphincter, hinge, mask and weight placed from MPEG-4 feature points.

This is what makes the model independent of the mesh (SPEC.md section 2, last paragraph): nothing here
knows the coordinates of any particular head. The built-in head is rigged by this same template
(:mod:`facecore.head`), and ``mien rig`` uses it for any mesh whose feature points are known.

One job per module:

- :mod:`.frame` the face frame and units, the required feature points, left/right point names;
- :mod:`.fitter` geometry queries on the mesh (snapping to the skin, sinking toward the bone);
- :mod:`.muscles` the muscle table: each muscle's and sphincter's attachments, zone, falloff and window
  as named fields;
- :mod:`.regions` the region factors windows are made of (lips, brow, sides, orbit);
- :mod:`.windows` each muscle's smooth taper inside its zone and falloff;
- :mod:`.masks` packing the windows into the renderer's :data:`MASK_SLOTS` mask slots;
- :mod:`.parts` eyes, lids, jaw, tongue and head;
- :mod:`.fit` :func:`fit_rig`, all of it on one mesh.
"""

from __future__ import annotations

from .fit import fit_rig
from .fitter import EYE_PARTS, SKIN_PARTS
from .frame import REQUIRED, FaceFrame, estimate_optional, face_frame, mirror_fdp, missing_required
from .masks import LEAK_LADDER, MASK_SLOTS, pack_windows
from .parts import EYEBALL_DEPTH, JAW_OPEN_DEG, LID_CLOSE_OVERSHOOT, estimate_head_pivot, jaw_hinge
from .windows import WINDOW_EDGE

# The old private name, kept for callers that read the other side's feature point through it.
_mirror = mirror_fdp

__all__ = ["EYEBALL_DEPTH", "EYE_PARTS", "JAW_OPEN_DEG", "LEAK_LADDER", "LID_CLOSE_OVERSHOOT", "MASK_SLOTS",
           "REQUIRED", "SKIN_PARTS", "WINDOW_EDGE", "FaceFrame", "estimate_head_pivot", "estimate_optional",
           "face_frame", "fit_rig", "jaw_hinge", "mirror_fdp", "missing_required", "pack_windows"]
