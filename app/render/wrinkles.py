"""The wrinkle shading's GPU inputs, from :mod:`facecore.wrinkles` (plain numpy, no GL).

:func:`pack_wrinkles` writes every uniform of ``shaders/wrinkles.vert`` (:data:`WRINKLE_UNIFORMS`), its
vertex attributes (:data:`WRINKLE_ATTRIBUTES`: the region masks) and the per-vertex pattern phases the
drawing pass reads (``in_wphase_a`` / ``in_wphase_b`` of ``shade.vert``: slots 0-1 and 2-3, (s, t) each);
:func:`shape_uniforms` the slots' looks for ``shade.frag``. The face state itself is written per change
(:func:`wrinkle_controls`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facecore.controls import HI, LO, check_state
from facecore.face import Face
from facecore.wrinkles import MAX_REGIONS, N_SLOTS, SLOTS, driver_tables, wrinkle_rig

F32 = NDArray[np.float32]

#: Every uniform of shaders/wrinkles.vert: exactly the keys of WrinklePack.uniforms.
WRINKLE_UNIFORMS: tuple[str, ...] = ("u_wcontrols", "u_wlo", "u_whi", "u_region_control", "u_region_gain",
                                     "u_region_slot")
#: Every vertex attribute of shaders/wrinkles.vert with its moderngl buffer format.
WRINKLE_ATTRIBUTES: dict[str, str] = {"in_wmask_a": "4f", "in_wmask_b": "4f", "in_wmask_c": "4f",
                                      "in_wmask_d": "4f"}


@dataclass
class WrinklePack:
    """uniforms : name -> array in the layout ``moderngl.Uniform.write`` takes (u_wcontrols at rest)
    masks : (V, MAX_REGIONS) float32, the wrinkle pass's attributes side by side
    phase : (V, 2 * N_SLOTS) float32, (s, t) of slots 0..3, the drawing pass's in_wphase_a / _b
    active : whether the face has any wrinkle region at all (a bare mesh has none)"""

    uniforms: dict[str, NDArray[np.generic]]
    masks: F32
    phase: F32
    active: bool


def wrinkle_controls(r: object) -> F32:
    """``u_wcontrols``: the raw face state (39,) float32 (the shader clamps it)."""
    return np.ascontiguousarray(check_state(r), dtype=np.float32)


def pack_wrinkles(face: Face) -> WrinklePack:
    """The wrinkle pass's uniforms and attributes and the drawing pass's phases for ``face``."""
    wr = wrinkle_rig(face)
    n = face.n_vertices
    masks = np.zeros((n, MAX_REGIONS), dtype=np.float32)
    masks[:, : wr.masks.shape[1]] = wr.masks
    idx, gain, slot = driver_tables()
    u: dict[str, NDArray[np.generic]] = {
        "u_wcontrols": np.zeros(len(LO), dtype=np.float32), "u_wlo": LO.astype(np.float32),
        "u_whi": HI.astype(np.float32), "u_region_control": idx.astype(np.int32).ravel(),
        "u_region_gain": gain.astype(np.float32).ravel(), "u_region_slot": slot.astype(np.int32),
    }
    assert tuple(u) == WRINKLE_UNIFORMS
    phase = np.ascontiguousarray(wr.phase.reshape(n, 2 * N_SLOTS), dtype=np.float32)
    return WrinklePack(u, np.ascontiguousarray(masks), phase, bool(wr.masks.any()))


def shape_uniforms(face: Face) -> dict[str, bytes]:
    """``shade.frag``'s ``u_wrinkle_shape`` (N_SLOTS, 4): per slot (depth at amplitude 1 in metres, groove
    half-width in phase units, variation along a line, 1 for the dimpled pattern), scaled by the face's
    eye separation so a small head gets shallower grooves."""
    lm = face.landmarks
    es = float(np.linalg.norm(face.rest[lm["3.5"]] - face.rest[lm["3.6"]])) if "3.5" in lm and "3.6" in lm else 0.064
    shape = np.array([[s.depth_es * es, s.width, s.variation, float(s.dimples)] for s in SLOTS], dtype=np.float32)
    return {"u_wrinkle_shape": shape.tobytes()}


__all__ = ["WRINKLE_ATTRIBUTES", "WRINKLE_UNIFORMS", "WrinklePack", "pack_wrinkles", "shape_uniforms",
           "wrinkle_controls"]
