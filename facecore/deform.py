"""Forward kinematics (SPEC.md section 2) as free functions over arrays.

All skin displacement from muscles and sphincters is computed from the **rest** positions and summed, so
the result does not depend on the order muscles are listed in and is linear in the contractions; that is
what lets :func:`linear_basis` precompute it once per rig. The rigid parts (jaw, lids, eyes, tongue, head)
are then applied in that order. The GPU shader (``shaders/deform.vert``), the tests, export and the
solvers all call these functions or mirror them line for line.

Shapes: V vertices, positions ``(V, 3) float64``; a face state ``(39,) float64``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .controls import INDEX, MUSCLE_NAMES, SPHINCTER_NAMES, clamp
from .rig import Hinge, Rig

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

    from .face import Face

F64 = NDArray[np.float64]

# Columns of the linear basis: the 23 muscles then the 3 sphincters, and where each sits in the face state.
LINEAR_NAMES: tuple[str, ...] = MUSCLE_NAMES + SPHINCTER_NAMES
LINEAR_INDEX: NDArray[np.int64] = np.array([INDEX[n] for n in LINEAR_NAMES], dtype=np.int64)

_HALF_PI = 0.5 * np.pi


# ------------------------------------------------------------------------------------- 1. linear muscles


def muscle_field(rest: F64, origin: F64, insertion: F64, zone_deg: float, falloff_start: float,
                 falloff_end: float) -> F64:
    """Displacement of every rest vertex per unit contraction of one Waters muscle, ``(V, 3)``.

    d(c) = c * muscle_field(...): d = -L * A * R * n with n the unit vector from the origin V1 to the
    vertex, A = cos(beta / zone * pi/2) inside the zone angle and R the radial falloff of SPEC.md section 2
    (0 at the origin, 1 at ``falloff_start``, 0 again at ``falloff_end``).
    """
    axis = insertion - origin
    length = float(np.linalg.norm(axis))
    axis_u = axis / length
    rel = rest - origin
    dist = np.linalg.norm(rel, axis=1)
    safe = np.where(dist > 0.0, dist, 1.0)
    n = rel / safe[:, None]
    cos_b = np.clip(n @ axis_u, -1.0, 1.0)
    # arctan2 of (|sin|, cos) rather than arccos: accurate near 0 and pi, and what the shader does too.
    sin_b = np.sqrt(np.maximum(1.0 - cos_b * cos_b, 0.0))
    beta = np.arctan2(sin_b, cos_b)
    zone = np.radians(zone_deg)
    ang = np.where(beta < zone, np.cos(beta / zone * _HALF_PI), 0.0)
    inner = np.cos((1.0 - dist / falloff_start) * _HALF_PI)
    outer = np.cos((dist - falloff_start) / (falloff_end - falloff_start) * _HALF_PI)
    rad = np.where(dist < falloff_start, inner, np.where(dist < falloff_end, outer, 0.0))
    scale = np.where(dist > 0.0, -length * ang * rad, 0.0)
    out: F64 = n * scale[:, None]
    return out


# ------------------------------------------------------------------------------------------ 2. sphincters


def sphincter_field(rest: F64, centre: F64, frame: F64, semi_axes: F64, depth: float, squeeze: float,
                    pucker: float) -> F64:
    """Displacement per unit contraction of an elliptical sphincter, ``(V, 3)``.

    In the sphincter's frame q = frame @ (p - centre); inside the ellipse f = 1 - sqrt(x²/a² + y²/b²).
    The vertex moves toward the centre by ``squeeze * f`` of its in-plane offset and forward by
    ``pucker * f`` metres, both tapered to 0 at the depth limit (cos(|z|/depth * pi/2)) so the skin behind
    the lips or the eye does not tear.
    """
    q = (rest - centre) @ np.asarray(frame).T
    a, b = float(semi_axes[0]), float(semi_axes[1])
    e = np.sqrt((q[:, 0] / a) ** 2 + (q[:, 1] / b) ** 2)
    inside = (e < 1.0) & (np.abs(q[:, 2]) < depth)
    f = np.where(inside, (1.0 - e) * np.cos(np.minimum(np.abs(q[:, 2]) / depth, 1.0) * _HALF_PI), 0.0)
    local = np.stack([-squeeze * f * q[:, 0], -squeeze * f * q[:, 1], pucker * f], axis=1)
    out: F64 = local @ np.asarray(frame)
    return out


def linear_fields(rest: F64, rig: Rig) -> list[F64]:
    """The 26 per-unit displacement fields (23 muscles, 3 sphincters), each masked; absent parts are 0."""
    fields: list[F64] = []
    for name in MUSCLE_NAMES:
        m = rig.muscles.get(name)
        if m is None:
            fields.append(np.zeros_like(rest))
            continue
        d = muscle_field(rest, m.origin, m.insertion, m.zone_deg, m.falloff_start, m.falloff_end)
        fields.append(d * rig.mask(m.mask)[:, None])
    for name in SPHINCTER_NAMES:
        s = rig.sphincters.get(name)
        if s is None:
            fields.append(np.zeros_like(rest))
            continue
        d = sphincter_field(rest, s.centre, s.frame, s.semi_axes, s.depth, s.squeeze, s.pucker)
        fields.append(d * rig.mask(s.mask)[:, None])
    return fields


def linear_basis(rest: F64, rig: Rig) -> csr_matrix:
    """Sparse displacement basis B, shape (3V, 26): ``(B @ c).reshape(V, 3)`` is the muscle + sphincter
    displacement for the 26 linear contractions c (order ``LINEAR_NAMES``). Built once per rig."""
    from scipy.sparse import csr_matrix

    cols = np.stack([f.reshape(-1) for f in linear_fields(rest, rig)], axis=1)
    return csr_matrix(cols)


# ------------------------------------------------------------------------------------- rigid parts, 3-7


def rotate(points: F64, pivot: F64, axis: F64, angle: F64 | float) -> F64:
    """Rotate ``points`` (V, 3) about the line through ``pivot`` along unit ``axis`` by ``angle`` radians
    (scalar or per-vertex (V,)), right-handed (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    v = points - pivot
    ang = np.asarray(angle, dtype=np.float64)
    c = np.cos(ang)[..., None] if ang.ndim else np.cos(ang)
    s = np.sin(ang)[..., None] if ang.ndim else np.sin(ang)
    kv = v @ k
    out: F64 = pivot + v * c + np.cross(k, v) * s + np.outer(kv, k) * (1.0 - c)
    return out


def rotation_matrix(axis: F64, angle: float) -> F64:
    """3x3 right-handed rotation about unit ``axis`` by ``angle`` radians."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    out: F64 = np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * (kx @ kx)
    return out


def weighted_rotations(p: F64, weights: F64, pivot: F64, steps: list[tuple[F64, float]]) -> F64:
    """Apply the rotations ``steps`` = [(axis, angle radians), ...] in order about ``pivot``, each angle
    scaled per vertex by ``weights`` (V,).

    Fully weighted vertices (w == 1, most of a head or a jaw) share one composed matrix, so they cost one
    matrix product; only the blended band pays for per-vertex Rodrigues rotations.
    """
    steps = [(a, ang) for a, ang in steps if ang != 0.0]
    if not steps:
        return p
    out = p.copy()
    full = np.flatnonzero(weights == 1.0)
    part = np.flatnonzero((weights != 0.0) & (weights != 1.0))
    if full.size:
        m = np.eye(3)
        for axis, ang in steps:
            m = rotation_matrix(axis, ang) @ m
        out[full] = (p[full] - pivot) @ m.T + pivot
    if part.size:
        q = p[part]
        w = weights[part]
        for axis, ang in steps:
            q = rotate(q, pivot, axis, w * ang)
        out[part] = q
    return out


def apply_hinge(p: F64, h: Hinge, value: float, pivot: F64 | None = None, axis: F64 | None = None) -> F64:
    """A weighted hinge: each vertex turns by ``weight * value * angle_deg`` about the hinge axis."""
    if value == 0.0:
        return p
    return weighted_rotations(p, h.weights, h.pivot if pivot is None else pivot,
                              [(h.axis if axis is None else axis, value * float(np.radians(h.angle_deg)))])


def rigid_parts(p: F64, rig: Rig, r: F64) -> F64:
    """Steps 3-7 of SPEC.md section 2 on positions ``p`` that already carry the muscle displacement."""
    c = {n: float(r[i]) for n, i in INDEX.items()}
    # 3. jaw: rotate about the hinge, then translate, both scaled by the per-vertex jaw weight.
    tongue_pivot = tongue_axis = None
    if rig.jaw is not None:
        jaw = rig.jaw
        shift = (c["jaw_thrust"] * jaw.thrust_axis + c["jaw_slide"] * jaw.slide_axis) * jaw.mouth_width
        p = apply_hinge(p, jaw.hinge, c["jaw_open"])
        w = jaw.hinge.weights
        if np.any(shift):
            p = p + w[:, None] * shift
        if rig.tongue is not None:
            # The tongue rides on the jaw: its root and axis move with a fully weighted jaw vertex.
            ang = c["jaw_open"] * np.radians(jaw.hinge.angle_deg)
            tongue_pivot = rotate(rig.tongue.pivot[None], jaw.hinge.pivot, jaw.hinge.axis, ang)[0] + shift
            tongue_axis = rotate(rig.tongue.axis[None], np.zeros(3), jaw.hinge.axis, ang)[0]
    # 4. eyelids: closure times the rest opening angle, about the eye's horizontal axis.
    for side, h in rig.eyelids.items():
        p = apply_hinge(p, h, c[f"eyelid_{side}"])
    # 5. eyeballs: pitch, then yaw, about each eye's centre.
    for side, e in rig.eyes.items():
        pitch, yaw = float(np.radians(c[f"eye_pitch_{side}"])), float(np.radians(c[f"eye_yaw_{side}"]))
        # yaw about the eye's fixed vertical axis, after pitch
        p = weighted_rotations(p, e.weights, e.centre, [(e.pitch_axis, pitch), (e.yaw_axis, yaw)])
    # 6. tongue: the tip rotates up about the root.
    if rig.tongue is not None:
        p = apply_hinge(p, rig.tongue, c["tongue_raise"], tongue_pivot, tongue_axis)
    # 7. head: R = R_y(yaw) R_x(pitch) R_z(roll) about FDP 7.1, each angle scaled by the neck weight.
    if rig.head is not None:
        hd = rig.head
        p = weighted_rotations(p, hd.weights, hd.pivot, [
            (hd.frame[:, 2], float(np.radians(c["head_roll"]))),
            (hd.frame[:, 0], float(np.radians(c["head_pitch"]))),
            (hd.frame[:, 1], float(np.radians(c["head_yaw"])))])
    return p


# ------------------------------------------------------------------------------------------- the whole


def deform_arrays(rest: F64, rig: Rig, basis: csr_matrix, r: object) -> F64:
    """Deformed positions (V, 3) from rest positions, the rig, its :func:`linear_basis` and a face state.

    The state is clamped to the control ranges first (non-finite values are an error). ``rest`` is never
    modified.
    """
    rc = clamp(r)
    if rc.ndim != 1:
        raise ValueError(f"deform takes one face state (39,), got {rc.shape}")
    lin = rc[LINEAR_INDEX]
    p = rest + (basis @ lin).reshape(-1, 3) if np.any(lin) else rest.copy()
    return rigid_parts(p, rig, rc)


def deform(face: Face, r: object) -> F64:
    """Deformed positions ``(V, 3) float64`` of ``face`` for the face state ``r`` (39,).

    One sparse matrix-vector product for the 26 linear contractions plus the rigid parts.
    """
    return deform_arrays(face.rest, face.rig, face.basis, r)


def deform_direct(face: Face, r: object) -> F64:
    """The same deformation with every muscle recomputed from its formula on this call (the way Waters'
    original code works, but from the rest pose): the reference the basis is checked and benchmarked
    against."""
    rc = clamp(r)
    fields = linear_fields(face.rest, face.rig)
    p = face.rest.copy()
    for f, i in zip(fields, LINEAR_INDEX, strict=True):
        if rc[i] != 0.0:
            p = p + rc[i] * f
    return rigid_parts(p, face.rig, rc)


def vertex_normals(positions: F64, faces: NDArray[np.integer]) -> F64:
    """Area-weighted unit vertex normals ``(V, 3)`` of a triangle mesh; isolated vertices get (0, 0, 0)."""
    v0, v1, v2 = (positions[faces[:, k]] for k in range(3))
    fn = np.cross(v1 - v0, v2 - v0)  # length = twice the area: area weighting for free
    n = np.zeros_like(positions)
    for k in range(3):
        for axis in range(3):
            n[:, axis] += np.bincount(faces[:, k], weights=fn[:, axis], minlength=len(positions))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    out: F64 = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return out
