"""The one function that turns a face's rig into the deformation shader's inputs.

:func:`pack_rig` writes every uniform declared in ``shaders/deform.glsl`` (names in
:data:`DEFORM_UNIFORMS`) and every vertex attribute declared in ``shaders/deform.vert`` (names in
:data:`DEFORM_ATTRIBUTES`); ``tests/test_gpu_packing.py`` checks both lists against the shader source and
the compiled program. The arrays come straight from the :class:`facecore.rig.Rig` the CPU reference
(:mod:`facecore.deform`) reads, so there is one source of rig numbers for both.

Layout of the per-vertex data (V vertices, float32):

- ``in_rest``, ``in_rest_lo`` (V, 3): rest positions as a float pair, hi = float32(rest) and
  lo = float32(rest - hi), so the fp64 shader variant gets the float64 rest position back exactly.
- ``in_bits`` (V, 2) uint32: bit m of column 0 is set where muscle m can move the vertex (inside its
  falloff end and zone, mask non-zero), bit s of column 1 likewise for sphincter s; everywhere else the
  field is exactly 0 (facecore.deform's own cut-offs), so the shader loops only over the set bits.
- ``in_mask_a`` .. ``in_mask_d`` (V, 4): up to :data:`MAX_MASKS` rig masks used by the muscles and
  sphincters, in :attr:`PackedRig.mask_names` order; ``u_muscle_mask[m]`` / ``u_sph_mask[s]`` index them.
- ``in_hinge_w`` + ``in_hinge_w_lo`` (V, 4): jaw, eyelid slot 0, eyelid slot 1 and tongue weights as
  float pairs (hi + lo = the float64 weight).
- ``in_rigid_w`` + ``in_rigid_w_lo`` (V, 3): eyeball slot 0, eyeball slot 1 and head (neck) weights, the
  same way. Why pairs: the weights scale rotation angles, and a float32 weight's rounding alone turns
  neighbouring vertices by different hairs, which shows in the normals of tiny triangles (the teeth).
- ``in_bulge_ids`` (V, 2) uint32 and ``in_bulge_a``, ``in_bulge_b`` (V, 3): the skin's secondary motion
  (:mod:`facecore.bulges`), the (at most two) regions that move the vertex (1 + the region's index, 0 for
  none) and their displacements at weight 1; ``u_bulge_control`` / ``u_bulge_gain`` the regions' drivers
  with the rig's scales folded in. All zero where the rig turns the motion off (gain 0).

Eyelid and eye slots follow the rig's own order (``rig.eyelids`` / ``rig.eyes``), because the CPU applies
them in that order and rotations about different pivots do not commute.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facecore.bulges import bulge_rig, driver_tables, region_scales
from facecore.controls import HI, INDEX, LO, MUSCLE_NAMES, N_CONTROLS, NAMES, SPHINCTER_NAMES, check_state
from facecore.deform import muscle_polar, sphincter_local
from facecore.errors import MienError
from facecore.face import Face
from facecore.rig import Muscle, Sphincter
from facecore.template import MASK_SLOTS

F32 = NDArray[np.float32]
I32 = NDArray[np.int32]

# The per-vertex mask slots: the rig template packs its windows into this many, the shader reads them as
# the four vec4 columns in_mask_a..d (a mat4). One number, defined by the template.
MAX_MASKS = MASK_SLOTS

#: Every uniform of shaders/deform.glsl, in declaration order: exactly the keys of PackedRig.uniforms.
DEFORM_UNIFORMS: tuple[str, ...] = (
    "u_controls", "u_lo", "u_hi",
    "u_origin", "u_insertion", "u_zone_rad", "u_falloff_start", "u_falloff_end", "u_muscle_mask",
    "u_muscle_control",
    "u_sph_centre", "u_sph_frame", "u_sph_semi_axes", "u_sph_depth", "u_sph_squeeze", "u_sph_pucker",
    "u_sph_mask", "u_sph_control",
    "u_bulge_control", "u_bulge_gain",
    "u_has_jaw", "u_jaw_pivot", "u_jaw_axis", "u_jaw_angle_rad", "u_jaw_thrust_axis", "u_jaw_slide_axis",
    "u_mouth_width",
    "u_lid_pivot", "u_lid_axis", "u_lid_angle_rad", "u_lid_control",
    "u_eye_centre", "u_eye_pitch_axis", "u_eye_yaw_axis", "u_eye_pitch_control", "u_eye_yaw_control",
    "u_has_tongue", "u_tongue_pivot", "u_tongue_axis", "u_tongue_angle_rad",
    "u_has_head", "u_head_pivot", "u_head_frame",
)

#: The uniforms declared ``real`` / ``real3``: float64 in the fp64 variant (the state, positions),
#: float32 otherwise.
REAL_UNIFORMS: tuple[str, ...] = (
    "u_controls", "u_lo", "u_hi", "u_origin", "u_insertion", "u_sph_centre", "u_jaw_pivot", "u_lid_pivot",
    "u_eye_centre", "u_tongue_pivot", "u_head_pivot",
)

#: Every vertex attribute of shaders/deform.vert with its moderngl buffer format.
DEFORM_ATTRIBUTES: dict[str, str] = {
    "in_rest": "3f", "in_rest_lo": "3f", "in_bits": "2u", "in_mask_a": "4f", "in_mask_b": "4f",
    "in_mask_c": "4f", "in_mask_d": "4f",
    "in_hinge_w": "4f", "in_hinge_w_lo": "4f", "in_rigid_w": "3f", "in_rigid_w_lo": "3f",
    "in_bulge_ids": "2u", "in_bulge_a": "3f", "in_bulge_b": "3f",
}

# Slack on the reach tests: a vertex within float32 rounding of a cut-off is evaluated rather than skipped
# (its field is ~0 either way; this only keeps the GPU from ever skipping a vertex the CPU moves).
_REACH_SLACK = 1e-5


class RigPackingError(MienError):
    """The rig cannot be expressed in the shader's fixed layout (e.g. more masks than it has slots)."""


@dataclass
class PackedRig:
    """What :func:`pack_rig` writes.

    uniforms : name -> float32 / int32 array, flat, in the memory layout ``moderngl.Uniform.write`` takes
    attributes : name -> (V, k) float32 (``in_bits``: uint32), C-contiguous
    mask_names : the rig masks behind mask slots 0.. (``in_mask_a.x`` is slot 0)
    fp64 : packed for the MIEN_FP64 shader variant
    """

    uniforms: dict[str, NDArray[np.generic]]
    attributes: dict[str, NDArray[np.generic]]
    mask_names: tuple[str, ...]
    fp64: bool = True

    @property
    def n_vertices(self) -> int:
        return len(self.attributes["in_rest"])

    def interleaved(self, rows: NDArray[np.integer] | None = None) -> F32:
        """The attributes of ``rows`` (default every vertex) side by side, (n, 20) float32, in
        DEFORM_ATTRIBUTES order: the layout of the renderer's rig buffer. The uint32 columns are stored
        bit for bit (viewed as float32), which is what the buffer format ``2u`` reads back."""
        cols = []
        for name in DEFORM_ATTRIBUTES:
            a = self.attributes[name] if rows is None else self.attributes[name][rows]
            cols.append(a.view(np.float32) if a.dtype == np.uint32 else a)
        return np.ascontiguousarray(np.hstack(cols))


def _f(a: object) -> NDArray[np.float64]:
    """Flat float64 here; :func:`pack_rig` narrows to float32 at the end, except positions in fp64."""
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).ravel())


def _i(a: object) -> I32:
    return np.ascontiguousarray(np.asarray(a).ravel(), dtype=np.int32)


def controls_uniform(r: object, *, fp64: bool = True) -> NDArray[np.floating]:
    """``u_controls``: the raw face state (39,), float64 for the fp64 variant, else float32. Not clamped
    here: the shader clamps, as facecore.deform does, so out-of-range input behaves the same on both.
    Non-finite raises ControlError."""
    a = check_state(r)
    if a.ndim != 1:
        raise ValueError(f"one face state (39,) expected, got {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float64 if fp64 else np.float32)


def pack_rig(face: Face, *, fp64: bool = True) -> PackedRig:
    """Every uniform (:data:`DEFORM_UNIFORMS`) and vertex attribute (:data:`DEFORM_ATTRIBUTES`) of the
    deformation shader for ``face``, with ``u_controls`` at the rest state. ``fp64``: for the shader's
    MIEN_FP64 variant (the :data:`REAL_UNIFORMS` as float64)."""
    rig = face.rig
    n = face.n_vertices

    u: dict[str, NDArray[np.generic]] = {
        "u_controls": _f(np.zeros(N_CONTROLS)), "u_lo": _f(LO), "u_hi": _f(HI),
    }

    # 1-2. Masks used by the linear part, then the muscles and sphincters.
    used: list[str] = []
    items: list[Muscle | Sphincter] = [*rig.muscles.values(), *rig.sphincters.values()]
    for item in items:
        if item.mask not in used:
            used.append(item.mask)
    if len(used) > MAX_MASKS:
        raise RigPackingError(f"rig uses {len(used)} vertex masks ({', '.join(used)}); the shader has "
                              f"{MAX_MASKS} mask slots")
    masks = np.zeros((n, MAX_MASKS))
    for k, name in enumerate(used):
        masks[:, k] = rig.mask(name)
    slot = {name: k for k, name in enumerate(used)}

    rest = face.rest
    linear_bits = np.zeros((n, 2), dtype=np.uint32)
    origin = np.zeros((23, 3))
    insertion = np.tile([0.0, 0.0, 1.0], (23, 1))
    zone = np.ones(23)
    fs = np.ones(23)
    fe = np.full(23, 2.0)
    mmask = np.full(23, -1)
    for i, name in enumerate(MUSCLE_NAMES):
        m = rig.muscles.get(name)
        if m is None:
            continue
        origin[i], insertion[i] = m.origin, m.insertion
        zone[i] = np.radians(m.zone_deg)
        fs[i], fe[i] = m.falloff_start, m.falloff_end
        mmask[i] = slot[m.mask]
        linear_bits[muscle_reach(rest, m.origin, m.insertion, m.zone_deg, m.falloff_end)
                    & (rig.mask(m.mask) != 0.0), 0] |= np.uint32(1 << i)
    u.update({"u_origin": _f(origin), "u_insertion": _f(insertion), "u_zone_rad": _f(zone),
              "u_falloff_start": _f(fs), "u_falloff_end": _f(fe), "u_muscle_mask": _i(mmask),
              "u_muscle_control": _i([INDEX[m] for m in MUSCLE_NAMES])})

    centre = np.zeros((3, 3))
    frame = np.tile(np.eye(3), (3, 1, 1))
    axes = np.ones((3, 2))
    depth, squeeze, pucker = np.ones(3), np.zeros(3), np.zeros(3)
    smask = np.full(3, -1)
    for i, name in enumerate(SPHINCTER_NAMES):
        s = rig.sphincters.get(name)
        if s is None:
            continue
        centre[i], frame[i], axes[i] = s.centre, np.asarray(s.frame), s.semi_axes
        depth[i], squeeze[i], pucker[i] = s.depth, s.squeeze, s.pucker
        smask[i] = slot[s.mask]
        linear_bits[sphincter_reach(rest, s.centre, np.asarray(s.frame), s.semi_axes, s.depth)
                    & (rig.mask(s.mask) != 0.0), 1] |= np.uint32(1 << i)
    # frame row-major: GLSL reads it column-major, so its columns are the frame's rows (see deform.glsl).
    u.update({"u_sph_centre": _f(centre), "u_sph_frame": _f(frame), "u_sph_semi_axes": _f(axes),
              "u_sph_depth": _f(depth), "u_sph_squeeze": _f(squeeze), "u_sph_pucker": _f(pucker),
              "u_sph_mask": _i(smask), "u_sph_control": _i([INDEX[s] for s in SPHINCTER_NAMES])})

    # 2b. The skin's secondary motion: per vertex its regions' unit displacements, per region the drivers.
    # A region whose scale is 0, or whose drivers the rig lacks (linear_fields adds nothing for them),
    # gets no vertices, so the GPU does exactly what the basis does.
    bulge_idx, bulge_gain = driver_tables(rig.secondary)
    bulge_ids = np.zeros((n, 2), dtype=np.uint32)
    bulge_disp = np.zeros((n, 2, 3))
    scales = region_scales(rig.secondary)
    if scales.any():
        present = set(rig.muscles) | set(rig.sphincters)
        absent = np.vectorize(lambda i: i >= 0 and NAMES[i] not in present, otypes=[bool])(bulge_idx)
        bulge_idx[absent], bulge_gain[absent] = -1, 0.0
        try:
            bulge_ids, bulge_disp = bulge_rig(face).slots()
        except ValueError as e:
            raise RigPackingError(str(e)) from None
        live = np.concatenate([[False], (bulge_idx >= 0).any(axis=1)[:len(scales)]])
        keep = live[bulge_ids]  # (V, 2): a region without a driver moves nothing
        bulge_ids = np.where(keep, bulge_ids, 0).astype(np.uint32)
        bulge_disp = np.where(keep[:, :, None], bulge_disp, 0.0)
    u.update({"u_bulge_control": _i(bulge_idx), "u_bulge_gain": _f(bulge_gain)})

    hinge_w = np.zeros((n, 4))
    rigid_w = np.zeros((n, 3))

    # 3. Jaw.
    jaw = rig.jaw
    if jaw is not None:
        hinge_w[:, 0] = jaw.hinge.weights
        u.update({"u_has_jaw": _i(1), "u_jaw_pivot": _f(jaw.hinge.pivot), "u_jaw_axis": _f(jaw.hinge.axis),
                  "u_jaw_angle_rad": _f(np.radians(jaw.hinge.angle_deg)),
                  "u_jaw_thrust_axis": _f(jaw.thrust_axis), "u_jaw_slide_axis": _f(jaw.slide_axis),
                  "u_mouth_width": _f(jaw.mouth_width)})
    else:
        u.update({"u_has_jaw": _i(0), "u_jaw_pivot": _f(np.zeros(3)), "u_jaw_axis": _f([1.0, 0.0, 0.0]),
                  "u_jaw_angle_rad": _f(0.0), "u_jaw_thrust_axis": _f(np.zeros(3)),
                  "u_jaw_slide_axis": _f(np.zeros(3)), "u_mouth_width": _f(0.0)})

    # 4. Eyelids, slots in the rig's order.
    lid_pivot, lid_axis = np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0], (2, 1))
    lid_angle, lid_control = np.zeros(2), np.full(2, -1)
    for k, (side, h) in enumerate(rig.eyelids.items()):
        lid_pivot[k], lid_axis[k], lid_angle[k] = h.pivot, h.axis, np.radians(h.angle_deg)
        lid_control[k] = INDEX[f"eyelid_{side}"]
        hinge_w[:, 1 + k] = h.weights
    u.update({"u_lid_pivot": _f(lid_pivot), "u_lid_axis": _f(lid_axis), "u_lid_angle_rad": _f(lid_angle),
              "u_lid_control": _i(lid_control)})

    # 5. Eyeballs.
    eye_c, eye_p, eye_y = np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0], (2, 1)), np.tile([0.0, 1.0, 0.0], (2, 1))
    pitch_c, yaw_c = np.full(2, -1), np.full(2, -1)
    for k, (side, e) in enumerate(rig.eyes.items()):
        eye_c[k], eye_p[k], eye_y[k] = e.centre, e.pitch_axis, e.yaw_axis
        pitch_c[k], yaw_c[k] = INDEX[f"eye_pitch_{side}"], INDEX[f"eye_yaw_{side}"]
        rigid_w[:, k] = e.weights
    u.update({"u_eye_centre": _f(eye_c), "u_eye_pitch_axis": _f(eye_p), "u_eye_yaw_axis": _f(eye_y),
              "u_eye_pitch_control": _i(pitch_c), "u_eye_yaw_control": _i(yaw_c)})

    # 6. Tongue.
    t = rig.tongue
    if t is not None:
        hinge_w[:, 3] = t.weights
    u.update({"u_has_tongue": _i(int(t is not None)),
              "u_tongue_pivot": _f(np.zeros(3) if t is None else t.pivot),
              "u_tongue_axis": _f([1.0, 0.0, 0.0] if t is None else t.axis),
              "u_tongue_angle_rad": _f(0.0 if t is None else np.radians(t.angle_deg))})

    # 7. Head: the frame's columns are the axes; column-major upload keeps them as GLSL columns.
    hd = rig.head
    if hd is not None:
        rigid_w[:, 2] = hd.weights
    u.update({"u_has_head": _i(int(hd is not None)),
              "u_head_pivot": _f(np.zeros(3) if hd is None else hd.pivot),
              "u_head_frame": _f((np.eye(3) if hd is None else np.asarray(hd.frame)).T)})

    for name, arr in u.items():
        if arr.dtype == np.float64 and not (fp64 and name in REAL_UNIFORMS):
            u[name] = np.ascontiguousarray(arr, dtype=np.float32)
    def pair(a: NDArray[np.float64]) -> tuple[F32, NDArray[np.float64]]:
        hi = a.astype(np.float32)
        return hi, a - hi.astype(np.float64)

    rest_hi, rest_lo = pair(face.rest)
    hinge_hi, hinge_lo = pair(hinge_w)
    rigid_hi, rigid_lo = pair(rigid_w)
    attributes: dict[str, NDArray[Any]] = {
        "in_rest": rest_hi, "in_rest_lo": rest_lo, "in_bits": linear_bits,
        "in_mask_a": masks[:, 0:4], "in_mask_b": masks[:, 4:8],
        "in_mask_c": masks[:, 8:12], "in_mask_d": masks[:, 12:16],
        "in_hinge_w": hinge_hi, "in_hinge_w_lo": hinge_lo, "in_rigid_w": rigid_hi, "in_rigid_w_lo": rigid_lo,
        "in_bulge_ids": bulge_ids, "in_bulge_a": bulge_disp[:, 0], "in_bulge_b": bulge_disp[:, 1],
    }
    att32: dict[str, NDArray[np.generic]] = {
        k: np.ascontiguousarray(v, dtype=np.uint32 if v.dtype == np.uint32 else np.float32)
        for k, v in attributes.items()}
    assert tuple(u) == DEFORM_UNIFORMS or set(u) == set(DEFORM_UNIFORMS), sorted(set(u) ^ set(DEFORM_UNIFORMS))
    assert tuple(att32) == tuple(DEFORM_ATTRIBUTES)
    return PackedRig(u, att32, tuple(used), fp64)


def muscle_reach(rest: NDArray[np.float64], origin: NDArray[np.float64], insertion: NDArray[np.float64],
                 zone_deg: float, falloff_end: float) -> NDArray[np.bool_]:
    """(V,) bool: where facecore.deform.muscle_field can be non-zero (0 < D < Rf and beta < zone), with
    a little slack so rounding never skips a vertex the CPU moves."""
    dist, beta, _ = muscle_polar(rest, origin, insertion)
    out: NDArray[np.bool_] = ((dist > 0.0) & (dist < falloff_end * (1.0 + _REACH_SLACK))
                              & (beta < np.radians(zone_deg) + _REACH_SLACK))
    return out


def sphincter_reach(rest: NDArray[np.float64], centre: NDArray[np.float64], frame: NDArray[np.float64],
                    semi_axes: NDArray[np.float64], depth: float) -> NDArray[np.bool_]:
    """(V,) bool: where facecore.deform.sphincter_field can be non-zero (inside the ellipse and the depth
    limit), with slack."""
    q, e = sphincter_local(rest, centre, frame, semi_axes)
    out: NDArray[np.bool_] = (e < 1.0 + _REACH_SLACK) & (np.abs(q[:, 2]) < depth * (1.0 + _REACH_SLACK))
    return out
