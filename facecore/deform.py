"""Forward kinematics (SPEC.md section 2) as free functions over arrays: the whole forward model.

All skin displacement from muscles and sphincters is computed from the **rest** positions and summed, so
the result does not depend on the order muscles are listed in and is linear in the contractions; that is
what lets :func:`linear_basis` precompute it once per rig. The rigid parts (jaw, lids, eyes, tongue, head)
are then applied in that order by :mod:`facecore.kinematics`. The GPU shader (``shaders/deform.glsl``) is
the twin of these functions, held to them by the parity test; the solvers, the level-of-detail proxy,
export and the benchmarks call them.

Shapes: V vertices, positions ``(V, 3) float64``; a face state ``(39,) float64``; a batch of states
``(..., 39)`` gives positions ``(..., V, 3)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import compiled, kinematics
from .controls import INDEX, MUSCLE_NAMES, N_CONTROLS, SPHINCTER_NAMES, clamp
from .kinematics import Chain, rigid_chain, rotate, rotation_matrices
from .rig import Rig

if TYPE_CHECKING:
    from scipy.sparse import csc_matrix, csr_matrix

    from .face import Face

F64 = NDArray[np.float64]

__all__ = ["LINEAR_INDEX", "LINEAR_NAMES", "ForwardModel", "deform", "deform_direct", "evaluate", "face_fields",
           "forward_model", "linear_basis", "linear_fields", "muscle_field", "muscle_polar", "rigid_parts", "rotate",
           "rotation_matrices",
           "sphincter_field", "sphincter_local", "vertex_normals"]

# Columns of the linear basis: the 23 muscles then the 3 sphincters, and where each sits in the face state.
LINEAR_NAMES: tuple[str, ...] = MUSCLE_NAMES + SPHINCTER_NAMES
LINEAR_INDEX: NDArray[np.int64] = np.array([INDEX[n] for n in LINEAR_NAMES], dtype=np.int64)

_HALF_PI = 0.5 * np.pi

# ------------------------------------------------------------------------------- 1. linear muscles


def muscle_polar(rest: F64, origin: F64, insertion: F64) -> tuple[F64, F64, F64]:
    """A Waters muscle's polar coordinates of every rest vertex: ``(dist (V,), beta (V,), rel (V, 3))``.

    ``dist`` is the distance D from the origin V1 (bone), ``beta`` the angle in radians between the
    vertex's direction from the origin and the muscle axis V1 -> V2 (insertion), ``rel`` the offset from the
    origin. The field (:func:`muscle_field`), the rig template's windows and the GPU packing's reach test
    all read a muscle's zone and falloff through this one function. beta is arctan2(|sin|, cos) rather than
    arccos: accurate near 0 and pi, and what the shader does too.
    """
    axis_u = (insertion - origin) / float(np.linalg.norm(insertion - origin))
    rel = rest - origin
    dist = np.linalg.norm(rel, axis=1)
    cos_b = np.clip((rel @ axis_u) / np.maximum(dist, 1e-12), -1.0, 1.0)
    beta = np.arctan2(np.sqrt(np.maximum(1.0 - cos_b * cos_b, 0.0)), cos_b)
    return dist, beta, rel


def muscle_field(rest: F64, origin: F64, insertion: F64, zone_deg: float, falloff_start: float,
                 falloff_end: float) -> F64:
    """Displacement of every rest vertex per unit contraction of one Waters muscle, ``(V, 3)``.

    d(c) = c * muscle_field(...): d = -L * A * R * n with n the unit vector from the origin V1 to the
    vertex, A = cos(beta / zone * pi/2) inside the zone angle and R the radial falloff of SPEC.md section 2
    (0 at the origin, 1 at ``falloff_start``, 0 again at ``falloff_end``).
    """
    length = float(np.linalg.norm(insertion - origin))
    dist, beta, rel = muscle_polar(rest, origin, insertion)
    safe = np.where(dist > 0.0, dist, 1.0)
    n = rel / safe[:, None]
    zone = np.radians(zone_deg)
    ang = np.where(beta < zone, np.cos(beta / zone * _HALF_PI), 0.0)
    inner = np.cos((1.0 - dist / falloff_start) * _HALF_PI)
    outer = np.cos((dist - falloff_start) / (falloff_end - falloff_start) * _HALF_PI)
    rad = np.where(dist < falloff_start, inner, np.where(dist < falloff_end, outer, 0.0))
    scale = np.where(dist > 0.0, -length * ang * rad, 0.0)
    out: F64 = n * scale[:, None]
    return out


# ------------------------------------------------------------------------------------------ 2. sphincters


def sphincter_local(rest: F64, centre: F64, frame: F64, semi_axes: F64) -> tuple[F64, F64]:
    """Every rest vertex in an elliptical sphincter's own frame: ``(q (V, 3), e (V,))``.

    q = frame @ (p - centre) (x, y in the ellipse's plane, z along its normal); e = sqrt(x²/a² + y²/b²) is
    the elliptical radius, 1 on the ellipse. Shared by the field, the template's windows and the GPU
    packing's reach test.
    """
    q = (rest - centre) @ np.asarray(frame).T
    a, b = float(semi_axes[0]), float(semi_axes[1])
    e = np.sqrt((q[:, 0] / a) ** 2 + (q[:, 1] / b) ** 2)
    return q, e


def sphincter_field(rest: F64, centre: F64, frame: F64, semi_axes: F64, depth: float, squeeze: float,
                    pucker: float) -> F64:
    """Displacement per unit contraction of an elliptical sphincter, ``(V, 3)``.

    In the sphincter's frame (:func:`sphincter_local`), inside the ellipse f = 1 - e. The vertex moves
    toward the centre by ``squeeze * f`` of its in-plane offset and forward by ``pucker * f`` metres, both
    tapered to 0 at the depth limit (cos(|z|/depth * pi/2)) so the skin behind the lips or the eye does not
    tear.
    """
    q, e = sphincter_local(rest, centre, frame, semi_axes)
    inside = (e < 1.0) & (np.abs(q[:, 2]) < depth)
    f = np.where(inside, (1.0 - e) * np.cos(np.minimum(np.abs(q[:, 2]) / depth, 1.0) * _HALF_PI), 0.0)
    local = np.stack([-squeeze * f * q[:, 0], -squeeze * f * q[:, 1], pucker * f], axis=1)
    out: F64 = local @ np.asarray(frame)
    return out


def linear_fields(rest: F64, rig: Rig, secondary: Mapping[str, F64] | None = None) -> list[F64]:
    """The 26 per-unit displacement fields (23 muscles, 3 sphincters), each masked; absent parts are 0.

    ``secondary``: control name -> the skin's secondary motion (V, 3) that control drives, per unit
    (:func:`facecore.bulges.secondary_fields`), added to its field: it is linear in the same contraction,
    so it belongs in the same column. It has its own masks, not the muscle's (the cheek bunches where
    zygomatic major does not pull). A face's fields: :func:`face_fields`."""
    extra = secondary or {}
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
    for k, name in enumerate(LINEAR_NAMES):
        # A part the rig lacks drives no secondary motion either (its control does nothing at all).
        if name in extra and (name in rig.muscles or name in rig.sphincters):
            fields[k] = fields[k] + extra[name]
    return fields


def face_fields(face: Face) -> list[F64]:
    """:func:`linear_fields` of a face: its rig's muscles and sphincters plus the secondary motion its rig
    asks for (:mod:`facecore.bulges`)."""
    from .bulges import secondary_fields

    return linear_fields(face.rest, face.rig, secondary_fields(face))


def linear_basis(rest: F64, rig: Rig, secondary: Mapping[str, F64] | None = None) -> csr_matrix:
    """Sparse displacement basis B, shape (3V, 26): ``(B @ c).reshape(V, 3)`` is the muscle + sphincter
    displacement (plus ``secondary``, see :func:`linear_fields`) for the 26 linear contractions c (order
    ``LINEAR_NAMES``). Built once per rig."""
    from scipy.sparse import csr_matrix

    cols = np.stack([f.reshape(-1) for f in linear_fields(rest, rig, secondary)], axis=1)
    return csr_matrix(cols)


# ------------------------------------------------------------------------------------- the whole model


def _states(r: object) -> tuple[F64, tuple[int, ...]]:
    """Clamped states flattened to (B, 39), and the batch shape they came in."""
    shape: tuple[int, ...] = np.shape(r) if isinstance(r, np.ndarray | list | tuple) else ()
    if len(shape) > 2 and shape[-1] == N_CONTROLS:  # a grid of states: clamp them as one list
        r = np.asarray(r).reshape(-1, N_CONTROLS)
    rc = clamp(r)
    if rc.ndim == 0 or rc.shape[-1] != N_CONTROLS:
        raise ValueError(f"deform takes face states (..., {N_CONTROLS}), got {rc.shape}")
    return rc.reshape(-1, N_CONTROLS), tuple(shape[:-1]) if len(shape) > 2 else rc.shape[:-1]


@dataclass(frozen=True)
class ForwardModel:
    """What the forward model precomputes per face (:func:`forward_model`; cached as ``Face.model``).

    ``rest`` (V, 3) and ``rest_t`` (3, V) the rest positions, ``basis_t`` the linear basis (CSC) with its
    rows in axis-major order (all x, then all y, then all z), so one sparse product yields the (3, V) layout
    the rigid parts work in (:func:`facecore.kinematics.apply_axis_major`); ``chain`` the rigid parts.
    """

    rest: F64
    rest_t: F64
    basis_t: csc_matrix
    chain: Chain


def forward_model(rest: F64, rig: Rig, basis: csr_matrix) -> ForwardModel:
    """The :class:`ForwardModel` of rest positions (V, 3), their rig and its :func:`linear_basis`."""
    v = len(rest)
    order = (3 * np.arange(v)[None, :] + np.arange(3)[:, None]).ravel()  # axis-major row a*V + i
    # CSC: the product walks the 26 columns' non-zeros instead of 3V mostly empty rows (2.5x faster here).
    return ForwardModel(rest, np.ascontiguousarray(rest.T), basis[order].tocsc(), rigid_chain(rig))


def evaluate(model: ForwardModel, r: object, *, jit: bool | None = None, dtype: Any = np.float64) -> NDArray[Any]:
    """Deformed positions for face states ``r`` (39,) or (..., 39): ``(V, 3)`` or ``(..., V, 3)`` in
    ``dtype``: float64 (the default), or float32, which the compiled loops compute in float32 (half the
    memory, 1.15-1.8x faster, within 1e-6 m of float64 on a human head: what a GPU, a glTF file or a
    dataset of meshes keeps anyway).

    1. clamp every state to the control ranges (non-finite values are an error);
    2. the muscles and sphincters: rest + B @ c;
    3. the rigid parts on the vertices each moves (:mod:`facecore.kinematics`).
    ``rest`` is never modified. Steps 2 and 3 run on the compiled loops of :mod:`facecore.compiled` where
    numba is available (``jit=None``, the default, or True), else on numpy (``jit=False``: the reference
    the compiled loops are tested against; float64, rounded to ``dtype`` at the end). The numpy path's
    result is a transposed view of an axis-major array, not C-contiguous; the compiled path's is
    C-contiguous.
    """
    dt = dtype if isinstance(dtype, np.dtype) else np.dtype(dtype)
    if dt not in compiled.DTYPES:
        raise ValueError(f"deform computes float64 or float32 positions, not {dt}")
    rs, shape = _states(r)
    v = len(model.rest)
    if jit is not False and compiled.available() and compiled.fits(model.chain):
        out_c: NDArray[Any] = compiled.evaluate(model, rs, LINEAR_INDEX, dt).reshape(*shape, v, 3)
        return out_c
    lin = rs[:, LINEAR_INDEX]  # (B, 26)
    if len(rs) == 1:
        x = (model.basis_t @ lin[0]).reshape(1, 3, v) if lin.any() else np.zeros((1, 3, v))
        x += model.rest_t  # in place: the product's array becomes the result, no second fresh array
    else:
        # One sparse-dense product for the batch: (3V, 26) @ (26, B), then states first.
        d = np.asarray(model.basis_t @ lin.T)
        x = np.ascontiguousarray(d.T).reshape(len(rs), 3, v)
        x += model.rest_t
    kinematics.apply_axis_major(model.chain, x, rs)
    out: NDArray[Any] = x.transpose(0, 2, 1).reshape(*shape, v, 3)
    return out if dt == np.float64 else out.astype(dt)


def deform(face: Face, r: object, dtype: Any = np.float64) -> NDArray[Any]:
    """Deformed positions ``(V, 3)`` of ``face`` for the face state ``r`` (39,), or ``(..., V, 3)`` for a
    batch of states (..., 39): one sparse product for the 26 linear contractions plus the rigid parts on
    the vertices they move. ``dtype``: float64, or float32 (see :func:`evaluate`)."""
    return evaluate(face.model, r, dtype=dtype)


def rigid_parts(p: F64, rig: Rig | Chain, r: object) -> F64:
    """Steps 3-7 of SPEC.md section 2 for one state (39,) on positions ``p`` (V, 3) that already carry the
    muscle displacement (the glTF bake splits the two)."""
    chain = rig if isinstance(rig, Chain) else rigid_chain(rig)
    rs, _ = _states(r)
    out: F64 = kinematics.apply(chain, p, rs[:1])[0]
    return out


def deform_direct(face: Face, r: object) -> F64:
    """The same deformation with every muscle recomputed from its formula on this call (the way Waters'
    original code works, but from the rest pose): the reference the basis is checked and benchmarked
    against."""
    rs, _ = _states(r)
    if len(rs) != 1:
        raise ValueError(f"deform_direct takes one face state ({N_CONTROLS},), got {rs.shape[0]} states")
    fields = face_fields(face)
    p = face.rest.copy()
    for f, i in zip(fields, LINEAR_INDEX, strict=True):
        if rs[0, i] != 0.0:
            p = p + rs[0, i] * f
    out: F64 = kinematics.apply(face.chain, p, rs)[0]
    return out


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
