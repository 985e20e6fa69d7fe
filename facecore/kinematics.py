"""The rigid parts of the forward model (SPEC.md section 2, steps 3-7), written once.

Jaw, eyelids, eyeballs, tongue and head are one :class:`Chain` of :class:`Stage` s, each a few weighted
rotations and translations (:class:`Motion`) applied in order. A vertex's weight in a stage scales every
angle and every translation of that stage (the rig's blend bands: neck, chin, lid margins, tongue root).
The chain is built once per rig (:func:`rigid_chain`) with each stage's vertex index sets precomputed, so
an evaluation touches only the vertices a part moves:

- the fully weighted vertices of a stage (w == 1: most of the head, the lower teeth, the eyeballs) share
  one composed affine map per state: one 3x3 product;
- the blend band (0 < w < 1) pays for per-vertex rotations, vectorised over vertices and states, done as
  plane rotations in the stage's own orthonormal frame when its axes allow (the head's pitch, yaw and roll
  axes are one frame, an eye's pitch and yaw two of its axes).

Every user of the rigid parts calls these functions: :func:`facecore.deform.deform` on the whole mesh,
the solvers on the feature points (:meth:`Chain.subset`, :func:`jacobian`), the level-of-detail proxy, the
glTF bake and the benchmarks. ``shaders/deform.glsl`` is the GPU twin, held to this by the parity test.

Shapes: n vertices; positions ``(B, n, 3) float64`` (or axis-major ``(B, 3, n)``); face states
``(B, 39) float64``, already clamped to their ranges (:func:`facecore.controls.clamp`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from . import compiled
from .controls import HI, INDEX, N_CONTROLS, SPAN

if TYPE_CHECKING:
    from .rig import Rig

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

__all__ = ["Chain", "Motion", "Stage", "apply", "apply_axis_major", "jacobian", "rigid_chain", "rotate",
           "rotation_matrices", "skew"]

_DEG = float(np.pi / 180.0)
_JAW_CONTROLS = (INDEX["jaw_open"], INDEX["jaw_thrust"], INDEX["jaw_slide"])
_I3 = np.eye(3)


# ----------------------------------------------------------------------------------------- Rodrigues


def skew(axis: F64) -> F64:
    """(..., 3, 3) K with K @ v = axis x v, for axes (..., 3)."""
    a = np.asarray(axis, dtype=np.float64)
    out = np.zeros((*a.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -a[..., 2], a[..., 1]
    out[..., 1, 0], out[..., 1, 2] = a[..., 2], -a[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -a[..., 1], a[..., 0]
    return out


def rotation_matrices(axis: F64, angle: F64 | float) -> F64:
    """Right-handed rotations about unit ``axis`` (3,) or (..., 3) by ``angle`` radians (...):
    ``(..., 3, 3)`` = I + sin(a) K + (1 - cos(a)) K² (Rodrigues)."""
    ang = np.asarray(angle, dtype=np.float64)
    k = skew(axis)
    s, c1 = _sincos(ang)
    out: F64 = _I3 + s[..., None, None] * k + c1[..., None, None] * (k @ k)
    return out


def _sincos(ang: F64) -> tuple[F64, F64]:
    """(sin a, 1 - cos a) in float64, for angles of any shape."""
    h = np.sin(0.5 * ang)
    return np.sin(ang), 2.0 * h * h  # 1 - cos a = 2 sin²(a/2): no cancellation at small angles


@dataclass(frozen=True)
class BandWeights:
    """A blend band's per-vertex weights ``w`` (k,) and, when many vertices share a weight, the distinct
    weights ``uniq`` (u,) with ``inverse`` (k,) such that ``uniq[inverse] == w``.

    Why: every band vertex turns by its own angle w * value, and a float64 sine costs as much as a dozen
    array operations; the built-in head's neck band has half as many distinct weights as vertices, so the
    sines are taken once per weight and gathered, with bit-identical results. (float32 sines would be
    cheaper still, but their per-vertex rounding turns the normals of the teeth, which sit in the neck's
    band, by more than the GPU parity allows.)
    """

    w: F64
    w32: NDArray[np.float32]
    uniq: F64 | None
    inverse: NDArray[np.intp] | None

    @classmethod
    def of(cls, w: F64) -> BandWeights:
        w = np.ascontiguousarray(w, dtype=np.float64)
        uniq, inverse = np.unique(w, return_inverse=True)
        if 10 * len(uniq) > 7 * len(w):  # the gather would cost more than the sines it saves
            return cls(w, w.astype(np.float32), None, None)
        return cls(w, w.astype(np.float32), uniq, inverse.astype(np.intp))

    def sincos(self, value: F64, out: tuple[F64, F64] | None = None) -> tuple[F64, F64]:
        """(sin a, cos a), each (B, k), of the angles a = w * value for amounts ``value`` (B, 1)."""
        if self.uniq is None:
            ang = self.w[None, :] * value
            if out is None:
                return np.sin(ang), np.cos(ang)
            return np.sin(ang, out=out[0]), np.cos(ang, out=out[1])
        assert self.inverse is not None
        ang = self.uniq[None, :] * value
        su, cu = np.sin(ang), np.cos(ang)
        if out is None:
            return np.take(su, self.inverse, axis=1), np.take(cu, self.inverse, axis=1)
        return np.take(su, self.inverse, axis=1, out=out[0]), np.take(cu, self.inverse, axis=1, out=out[1])


def _rotate_soa(x: F64, pivot: F64, k: F64, s: NDArray[np.floating[Any]], c1: NDArray[np.floating[Any]]) -> F64:
    """Rodrigues on axis-major points ``x`` (B, 3, n) about ``pivot`` (B, 3) with skew(axis) ``k``
    (B, 3, 3), angles given as ``s`` = sin and ``c1`` = 1 - cos (B, n): x + s K v + (1 - cos) K² v with
    v = x - pivot. Updates ``x`` in place."""
    v = x - pivot[:, :, None]
    kv = k @ v
    kkv = k @ kv
    kv *= s[:, None, :]
    kkv *= c1[:, None, :]
    x += kv
    x += kkv
    return x


def rotate(points: F64, pivot: F64, axis: F64, angle: F64 | float) -> F64:
    """Rotate ``points`` (n, 3) about the line through ``pivot`` (3,) along unit ``axis`` (3,) by
    ``angle`` radians, a scalar or one per point (n,), right-handed (Rodrigues, float64)."""
    pts = np.asarray(points, dtype=np.float64)
    ang = np.broadcast_to(np.asarray(angle, dtype=np.float64), pts.shape[:1])
    s, c1 = _sincos(ang)
    x = np.ascontiguousarray(pts.T)[None]
    k = skew(np.asarray(axis, dtype=np.float64))[None]
    out: F64 = _rotate_soa(x, np.asarray(pivot, dtype=np.float64)[None], k, s[None], c1[None])[0].T
    return out


# ------------------------------------------------------------------------------------------ the chain


@dataclass(frozen=True)
class Motion:
    """One weighted motion driven by one control: a rotation by ``unit * value`` radians about the line
    through ``pivot`` along unit ``axis`` ("rotate"), or a translation by ``unit * value * axis`` metres
    ("translate"). A vertex of weight w moves by the same motion with ``value`` scaled by w."""

    control: int
    kind: Literal["rotate", "translate"]
    unit: float
    pivot: F64
    axis: F64


@dataclass(frozen=True)
class Stage:
    """One rigid part: its motions in order, and which vertices it moves with what weight.

    ``full`` (kf,) are the vertices of weight exactly 1, ``part`` (kp,) those strictly between 0 and 1 with
    their weights ``part_w`` (kp,) (``band``: the same, with the bookkeeping for their sines); every other
    vertex the stage leaves bit-identical. ``rides_jaw``: the stage's pivots and axes are carried by the
    jaw's fully weighted map first (the tongue's root sits on the jaw).

    ``dense`` (n,): when the band is most of the mesh, its weights over the whole array (0 off the band),
    so the band is processed in place instead of gathered and scattered.

    ``frame`` (3, 3), when not None, is an orthonormal right-handed frame whose columns are (up to sign)
    the axes of all the stage's rotations, which share one pivot; ``plane`` then gives per motion the
    frame column it turns about and the sign (None for a translation), and ``local`` per motion the
    translation direction in that frame. The blend band is rotated in that frame: a rotation about a
    coordinate axis turns two coordinates, a fraction of the work of a general Rodrigues rotation.
    """

    name: str
    motions: tuple[Motion, ...]
    full: I64
    part: I64
    part_w: F64
    rides_jaw: bool = False
    band: BandWeights | None = None
    dense: BandWeights | None = None
    dense_zero: I64 | None = None
    unmoved: I64 | None = None  # when ``full`` is most of the mesh: the weight-0 vertices
    unmoved_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    full_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    part_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    frame: F64 | None = None
    plane: tuple[tuple[int, float] | None, ...] = ()
    local: tuple[F64 | None, ...] = ()
    # The motions as arrays (m = number of motions), so an evaluation stacks nothing: control indices (m,),
    # units (m,), pivots and axes (m, 3), skew(axis) and its square (m, 3, 3).
    control_index: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    units: F64 = field(default_factory=lambda: np.zeros(0))
    pivots: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    axes: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    k1: F64 = field(default_factory=lambda: np.zeros((0, 3, 3)))
    k2: F64 = field(default_factory=lambda: np.zeros((0, 3, 3)))

    @property
    def controls(self) -> tuple[int, ...]:
        return tuple(m.control for m in self.motions)


@dataclass(frozen=True)
class Chain:
    """The rigid parts of a rig in SPEC order (jaw, lids, eyes, tongue, head) over ``n`` vertices."""

    n: int
    stages: tuple[Stage, ...]

    def subset(self, vertices: NDArray[np.integer]) -> Chain:
        """The same chain on ``vertices`` (k,) only: point i of the subset is vertex ``vertices[i]``.
        What the solvers evaluate on the feature points and the level-of-detail proxy on its vertices."""
        idx = np.asarray(vertices, dtype=np.int64)
        return Chain(len(idx), tuple(make_stage(st.name, st.motions, self.weights(st)[idx], st.rides_jaw)
                                     for st in self.stages))

    def weights(self, stage: Stage) -> F64:
        """(n,) the stage's weight on every vertex (0 where it does not move)."""
        w = np.zeros(self.n)
        w[stage.full] = 1.0
        w[stage.part] = stage.part_w
        return w

    def moved_by(self, control: int) -> NDArray[np.bool_]:
        """(n,) which vertices the control can move at all (the tongue's root also moves with the jaw)."""
        out = np.zeros(self.n, dtype=bool)
        for st in self.stages:
            if control in st.controls or (st.rides_jaw and control in _JAW_CONTROLS):
                out[st.full] = True
                out[st.part] = True
        return out


def _frame_of(motions: tuple[Motion, ...]) -> tuple[F64 | None, tuple[tuple[int, float] | None, ...]]:
    """An orthonormal right-handed frame whose columns carry every rotation axis of ``motions`` (up to
    sign), and per motion (column, sign); (None, ()) when the rotations do not share a pivot or their axes
    are not pairwise orthogonal or parallel (then the band falls back to Rodrigues)."""
    rots = [m for m in motions if m.kind == "rotate"]
    if not rots or any(not np.array_equal(m.pivot, rots[0].pivot) for m in rots):
        return None, ()
    cols: list[F64] = []
    for m in rots:
        if any(abs(abs(float(m.axis @ c)) - 1.0) < 1e-12 for c in cols):
            continue
        if any(abs(float(m.axis @ c)) > 1e-12 for c in cols):
            return None, ()
        cols.append(m.axis)
    if len(cols) == 1:  # any unit vector perpendicular to the one axis
        a = cols[0]
        helper = _I3[int(np.argmin(np.abs(a)))]
        b = np.cross(a, helper)
        cols.append(b / np.linalg.norm(b))
    if len(cols) == 2:
        cols.append(np.cross(cols[0], cols[1]))
    frame = np.stack(cols, axis=1)
    if np.linalg.det(frame) < 0:
        frame[:, 2] = -frame[:, 2]
    plane: list[tuple[int, float] | None] = []
    for m in motions:
        if m.kind == "translate":
            plane.append(None)
            continue
        d = frame.T @ m.axis
        j = int(np.argmax(np.abs(d)))
        plane.append((j, float(np.sign(d[j]))))
    return frame, tuple(plane)


def make_stage(name: str, motions: tuple[Motion, ...], weights: F64, rides_jaw: bool = False) -> Stage:
    """A :class:`Stage` from its motions and per-vertex weights (n,): the index sets and the band's frame."""
    w = np.asarray(weights, dtype=np.float64)
    full = np.flatnonzero(w == 1.0)
    part = np.flatnonzero((w != 0.0) & (w != 1.0))
    # When the band is most of the mesh, process the whole array in place (weight 0 off the band).
    dense = BandWeights.of(np.where(w == 1.0, 0.0, w)) if 2 * part.size > len(w) else None
    frame, plane = _frame_of(motions)
    local = tuple(frame.T @ m.axis if frame is not None and m.kind == "translate" else None for m in motions)
    axes = np.array([m.axis for m in motions], dtype=np.float64).reshape(-1, 3)
    k1 = skew(axes)
    return Stage(name, motions, full, part, np.ascontiguousarray(w[part]), rides_jaw,
                 BandWeights.of(w[part]) if part.size and dense is None else None, dense,
                 None if dense is None else np.flatnonzero(dense.w == 0.0),
                 np.flatnonzero(w == 0.0) if 2 * full.size > len(w) else None, w == 0.0, w == 1.0,
                 (w != 0.0) & (w != 1.0),
                 frame, plane, local,
                 np.array([m.control for m in motions], dtype=np.int64), np.array([m.unit for m in motions]),
                 np.array([m.pivot for m in motions], dtype=np.float64).reshape(-1, 3), axes, k1, k1 @ k1)


def _unit(v: F64) -> F64:
    a = np.asarray(v, dtype=np.float64)
    out: F64 = a / np.linalg.norm(a)
    return out


def rigid_chain(rig: Rig) -> Chain:
    """The rig's rigid parts as a :class:`Chain` (SPEC.md section 2 steps 3-7, in that order):

    3. jaw: rotation about the hinge by ``jaw_open * angle_deg``, then the translation
       ``(jaw_thrust * thrust_axis + jaw_slide * slide_axis) * mouth_width``;
    4. each eyelid: ``eyelid * angle_deg`` about its horizontal axis;
    5. each eyeball: pitch, then yaw about its fixed vertical axis, about the eye's centre;
    6. tongue: ``tongue_raise * angle_deg`` about its root, which rides on the jaw;
    7. head: R_y(yaw) R_x(pitch) R_z(roll) about FDP 7.1, i.e. roll first.
    """
    zero = np.zeros(3)
    stages: list[Stage] = []
    if rig.jaw is not None:
        jaw, h = rig.jaw, rig.jaw.hinge
        stages.append(make_stage("jaw", (
            Motion(INDEX["jaw_open"], "rotate", float(np.radians(h.angle_deg)), h.pivot, _unit(h.axis)),
            Motion(INDEX["jaw_thrust"], "translate", float(jaw.mouth_width), zero, _unit(jaw.thrust_axis)),
            Motion(INDEX["jaw_slide"], "translate", float(jaw.mouth_width), zero, _unit(jaw.slide_axis)),
        ), h.weights))
    for side, h in rig.eyelids.items():
        stages.append(make_stage(f"eyelid_{side}", (
            Motion(INDEX[f"eyelid_{side}"], "rotate", float(np.radians(h.angle_deg)), h.pivot, _unit(h.axis)),
        ), h.weights))
    for side, e in rig.eyes.items():
        stages.append(make_stage(f"eye_{side}", (
            Motion(INDEX[f"eye_pitch_{side}"], "rotate", _DEG, e.centre, _unit(e.pitch_axis)),
            Motion(INDEX[f"eye_yaw_{side}"], "rotate", _DEG, e.centre, _unit(e.yaw_axis)),
        ), e.weights))
    if rig.tongue is not None:
        t = rig.tongue
        stages.append(make_stage("tongue", (
            Motion(INDEX["tongue_raise"], "rotate", float(np.radians(t.angle_deg)), t.pivot, _unit(t.axis)),
        ), t.weights, rides_jaw=rig.jaw is not None))
    if rig.head is not None:
        hd = rig.head
        fr = np.asarray(hd.frame, dtype=np.float64)
        stages.append(make_stage("head", tuple(
            Motion(INDEX[name], "rotate", _DEG, hd.pivot, _unit(fr[:, col]))
            for col, name in ((2, "head_roll"), (0, "head_pitch"), (1, "head_yaw"))), hd.weights))
    return Chain(rig.n_vertices, tuple(stages))


# ------------------------------------------------------------------------------------------ evaluation

Carry = tuple[F64, F64]  # the jaw's map at weight 1 per state: (M (B, 3, 3), t (B, 3))


def _placed(st: Stage, carry: Carry | None, b: int) -> tuple[F64, F64, F64 | None, F64, F64]:
    """The stage's pivots (B, m, 3), motion axes (B, m, 3), band frame (B, 3, 3), skew(axes) and its square
    (B, m, 3, 3) for this evaluation: as built, or carried by the jaw's map when the stage rides it."""
    if carry is None or not st.rides_jaw:
        frame = None if st.frame is None else st.frame[None]
        return st.pivots[None], st.axes[None], frame, st.k1[None], st.k2[None]
    m, t = carry
    mt = np.swapaxes(m, 1, 2)
    pivots = st.pivots[None] @ mt + t[:, None, :]
    axes = st.axes[None] @ mt
    frame = None if st.frame is None else m @ st.frame
    # skew(M a) = M skew(a) M^T for a rotation M
    k1 = m[:, None] @ st.k1[None] @ mt[:, None]
    return pivots, axes, frame, k1, k1 @ k1


def _stage_map(st: Stage, values: F64, pivots: F64, axes: F64, k1: F64, k2: F64) -> Carry:
    """The stage's map at weight 1 for each state: x -> M x + t, (M (B, 3, 3), t (B, 3)). ``values``
    (B, m) are the motions' amounts (radians or metres); the rest as :func:`_placed` gives them."""
    b = len(values)
    m: F64 | None = None
    t = np.zeros((b, 3))
    for i, mo in enumerate(st.motions):
        val = values[:, i]
        if mo.kind == "translate":
            t += val[:, None] * axes[:, i]
            continue
        sn, c1 = _sincos(val)
        rm = _I3 + sn[:, None, None] * k1[:, i] + c1[:, None, None] * k2[:, i]  # Rodrigues
        c = pivots[:, i]
        # x -> R (x - c) + c after (M, t): R M x + R (t - c) + c
        m = rm if m is None else rm @ m
        t = (rm @ (t - c)[:, :, None])[:, :, 0] + c
    if m is None:
        m = np.broadcast_to(_I3, (b, 3, 3))
    return m, t


def apply(chain: Chain, p: F64, r: F64, *, jit: bool | None = None) -> F64:
    """Positions after the rigid parts, ``(B, n, 3)``, from pre-rigid positions ``p`` (B, n, 3) or (n, 3)
    (rest plus the muscle displacement) and clamped states ``r`` (B, 39). Vertices no stage moves come
    out unchanged, bit for bit. Runs on the compiled loops where available (``jit`` as in
    :func:`facecore.deform.evaluate`); else a few points go by per-point matrices, many by passes over
    the stages' vertex sets."""
    r = np.asarray(r, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != N_CONTROLS:
        raise ValueError(f"states must be (B, {N_CONTROLS}), got {r.shape}")
    if jit is not False and compiled.available() and compiled.fits(chain):  # any size
        if np.ndim(p) == 2 and len(r) == 1:  # one state on one point set (the solvers' every call)
            xc = np.array(p, dtype=np.float64, order="C")[None]
        else:
            xc = np.array(np.broadcast_to(np.asarray(p, dtype=np.float64), (len(r), chain.n, 3)), order="C")
        return compiled.apply_chain(chain, xc, r)
    if chain.n <= SMALL and np.ndim(p) == 2:  # a few points: per-point matrices, a handful of numpy calls
        return np.stack([_apply_points(chain, p, state) for state in r])
    x = np.array(np.broadcast_to(np.asarray(p, dtype=np.float64), (len(r), chain.n, 3)).transpose(0, 2, 1))
    out: F64 = apply_axis_major(chain, x, r).transpose(0, 2, 1)
    return out


def _gather(x: F64, idx: I64, mask: NDArray[np.bool_], out: F64) -> F64:
    """``x[..., idx]`` for axis-major x (B, 3, n) into ``out`` (B, 3, k). A large set goes row by row with
    its boolean ``mask``, about twice as fast in numpy as an integer gather; a small one (a lid, an eye)
    by its indices, since a mask costs a pass over all n."""
    if 8 * len(idx) < x.shape[2]:
        return np.take(x, idx, axis=2, out=out)
    for b in range(len(x)):
        for a in range(3):
            out[b, a] = x[b, a][mask]
    return out


def _scatter(x: F64, idx: I64, mask: NDArray[np.bool_], y: F64) -> None:
    """``x[..., idx] = y`` for x (B, 3, n) and y (B, 3, k) (see :func:`_gather`)."""
    if 8 * len(idx) < x.shape[2]:
        x[:, :, idx] = y
        return
    for b in range(len(x)):
        for a in range(3):
            x[b, a][mask] = y[b, a]


class Scratch:
    """Work arrays reused from one evaluation to the next, by shape and role.

    Why: a fresh array of a few MB is fresh memory for the allocator, and its first touch costs page
    faults that on these machines take longer than the arithmetic (a 76k-vertex frame spent most of its
    time there). One per thread (:func:`_scratch`), so two threads never share a buffer.
    """

    def __init__(self) -> None:
        self._arrays: dict[tuple[str, tuple[int, ...], str], NDArray[Any]] = {}

    def _get(self, role: str, shape: tuple[int, ...], dtype: type) -> NDArray[Any]:
        key = (role, shape, np.dtype(dtype).str)
        arr = self._arrays.get(key)
        if arr is None:
            if len(self._arrays) > 64:  # many shapes (proxies, subsets): start over rather than grow
                self._arrays.clear()
            arr = self._arrays[key] = np.empty(shape, dtype=dtype)
        return arr

    def get(self, role: str, shape: tuple[int, ...]) -> F64:
        """A float64 work array of ``shape`` for ``role``; its contents are whatever the last user left."""
        out: F64 = self._get(role, shape, np.float64)
        return out

    def get32(self, role: str, shape: tuple[int, ...]) -> NDArray[np.float32]:
        out: NDArray[np.float32] = self._get(role, shape, np.float32)
        return out


_LOCAL = threading.local()


def _scratch() -> Scratch:
    sc: Scratch | None = getattr(_LOCAL, "scratch", None)
    if sc is None:
        sc = _LOCAL.scratch = Scratch()
    return sc


def apply_axis_major(chain: Chain, x: F64, r: F64) -> F64:
    """:func:`apply` on positions stored axis-major, ``x`` (B, 3, n) C-contiguous, updated in place and
    returned: what :func:`facecore.deform.deform` uses, since its sparse product writes that layout
    directly, and numpy's per-point work over contiguous (n,) rows is several times faster than over
    (n, 3) rows.

    Per stage with any of its controls non-zero in some state:
    1. the stage's map at weight 1 for each state (one composed rotation and translation, float64);
    2. the fully weighted vertices: one 3x3 product;
    3. the blend band: its motions one after the other, each angle and shift scaled per vertex.
    """
    b = len(r)
    carry: Carry | None = None
    sc = _scratch()
    for st in chain.stages:
        ctl = list(st.controls)
        if not r[:, ctl].any():
            if st.name == "jaw":
                carry = (np.broadcast_to(_I3, (b, 3, 3)), np.zeros((b, 3)))
            continue
        values = r[:, ctl] * st.units
        pivots, axes, frame, k1, k2 = _placed(st, carry, b)
        m, t = _stage_map(st, values, pivots, axes, k1, k2)
        if st.name == "jaw":
            carry = (m, t)
        band: F64 | None = None
        if st.band is not None:  # from the positions before this stage, whatever step 2 does
            band = _gather(x, st.part, st.part_mask, sc.get("band", (b, 3, st.part.size)))
        if st.unmoved is not None:
            # Most of the mesh turns fully (the head): transform the whole array and put back the few
            # vertices it does not move, cheaper than gathering and scattering the many.
            kept = _gather(x, st.unmoved, st.unmoved_mask, sc.get("kept", (b, 3, st.unmoved.size)))
            y = np.matmul(m, x, out=sc.get("whole", x.shape))
            np.add(y, t[:, :, None], out=x)
            _scatter(x, st.unmoved, st.unmoved_mask, kept)
        elif st.full.size:
            shape = (b, 3, st.full.size)
            g = _gather(x, st.full, st.full_mask, sc.get("gather", shape))
            y = np.matmul(m, g, out=sc.get("full", shape))
            y += t[:, :, None]
            _scatter(x, st.full, st.full_mask, y)
        if st.dense is not None:
            _blend(st, x, st.dense, values, pivots, axes, k1, frame, sc)
        elif band is not None and st.band is not None:
            band = _blend(st, band, st.band, values, pivots, axes, k1, frame, sc)
            _scatter(x, st.part, st.part_mask, band)
    return x


def _blend(st: Stage, x: F64, bw: BandWeights, values: F64, pivots: F64, axes: F64, k1: F64,
           frame: F64 | None, sc: Scratch) -> F64:
    """The stage's motions on band points x (B, 3, k) of weights ``bw`` (k,), each amount scaled by its
    point's weight; ``x`` is updated in place. Points of weight 0 (only the dense case has them) come out
    bit-identical."""
    b, k = len(x), x.shape[2]
    w = bw.w
    if frame is None:  # Rodrigues, motion by motion
        for i, mo in enumerate(st.motions):
            if not values[:, i].any():
                continue
            if mo.kind == "translate":
                amount = w[None, :] * values[:, i, None]  # (B, k) metres along the axis
                x += axes[:, i, :, None] * amount[:, None, :]
            else:
                s, c = bw.sincos(values[:, i, None])
                _rotate_soa(x, pivots[:, i], k1[:, i], s, 1.0 - c)
        return x
    # In the stage's frame: u = F^T (x - c); a rotation about column j turns coordinates (j+1, j+2);
    # then x = F u + c, and the points of weight 0 get their own positions back, bit for bit.
    f64 = (b, k)
    t1, t2, sn, cs = (sc.get(n, f64) for n in ("t1", "t2", "sin", "cos"))
    u = sc.get("u", x.shape)
    zero = st.dense_zero if bw is st.dense and st.dense_zero is not None else np.zeros(0, dtype=np.int64)
    kept = np.take(x, zero, axis=2)
    first = next(i for i, pl in enumerate(st.plane) if pl is not None)  # every rotation's pivot
    c0 = pivots[:, first, :, None]
    np.subtract(x, c0, out=x)
    np.matmul(np.swapaxes(frame, 1, 2), x, out=u)
    for i, pl in enumerate(st.plane):
        if not values[:, i].any():
            continue
        if pl is None:
            loc = st.local[i]
            assert loc is not None
            amount = w[None, :] * values[:, i, None]
            for a in range(3):
                if loc[a] != 0.0:
                    u[:, a] += loc[a] * amount
            continue
        j, sign = pl
        s, c = bw.sincos(sign * values[:, i, None], out=(sn, cs))
        p, q = u[:, (j + 1) % 3], u[:, (j + 2) % 3]
        np.multiply(p, c, out=t1)
        np.multiply(q, s, out=t2)
        t1 -= t2
        np.multiply(p, s, out=t2)
        q *= c
        q += t2
        np.copyto(p, t1)
    np.matmul(frame, u, out=x)
    x += c0
    for a in range(3):
        x[:, a, zero] = kept[:, a]
    return x


# A few points (the solvers' feature points): every motion as per-point matrices, built in one go.
SMALL = 512


@dataclass(frozen=True)
class _PointTable:
    """The chain's motions flattened for a small point set: motion o is driven by control ``ctl[o]`` with
    ``unit[o]``, weights ``w[o]`` (n,) per point, pivot, axis and skew matrices; ``stage[o]`` its stage."""

    ctl: I64
    unit: F64
    w: F64  # (M, n)
    rot: NDArray[np.bool_]
    pivots: F64  # (M, 3)
    axes: F64
    k1: F64  # (M, 3, 3)
    k2: F64
    carried: NDArray[np.bool_]  # the tongue's: pivots and axes ride the jaw
    jaw: Stage | None
    tongue_points: I64  # points the tongue moves (their jaw columns are finite differences)
    tongue_chain: Chain | None
    live: NDArray[np.bool_]  # (M,) the motions that move some point


def _table(chain: Chain) -> _PointTable:
    cached: _PointTable | None = chain.__dict__.get("_table")
    if cached is not None:
        return cached
    rows = [(st, i) for st in chain.stages for i in range(len(st.motions))]
    w = np.array([chain.weights(st) for st, _ in rows]).reshape(len(rows), chain.n)
    jaw = next((st for st in chain.stages if st.name == "jaw"), None)
    tongue = next((st for st in chain.stages if st.rides_jaw), None)
    on = np.zeros(0, dtype=np.int64) if tongue is None else np.sort(np.concatenate([tongue.full, tongue.part]))
    def col(values: list[F64], shape: tuple[int, ...]) -> F64:
        return np.array(values, dtype=np.float64).reshape(shape)

    table = _PointTable(
        np.array([st.control_index[i] for st, i in rows], dtype=np.int64),
        col([st.units[i] for st, i in rows], (-1,)), w,
        np.array([st.motions[i].kind == "rotate" for st, i in rows], dtype=bool),
        col([st.pivots[i] for st, i in rows], (-1, 3)), col([st.axes[i] for st, i in rows], (-1, 3)),
        col([st.k1[i] for st, i in rows], (-1, 3, 3)), col([st.k2[i] for st, i in rows], (-1, 3, 3)),
        np.array([st.rides_jaw for st, _ in rows], dtype=bool), jaw, on,
        chain.subset(on) if on.size and jaw is not None else None, np.asarray(w.any(axis=1), dtype=bool))
    chain.__dict__["_table"] = table  # a frozen dataclass still has a __dict__ for caches
    return table


def _point_motions(chain: Chain, r: F64) -> tuple[_PointTable, F64, F64, F64, F64, F64]:
    """For one state r (39,): the table, each motion's amount (M,), pivots and axes (M, 3) (the tongue's
    carried by the jaw), skew(axis) (M, 3, 3) and per point and motion the rotation minus the identity,
    R - I = sin K + (1 - cos) K² (M, n, 3, 3): a point of weight 0 gains exactly 0."""
    tb = _table(chain)
    vals = r[tb.ctl] * tb.unit
    pivots, axes, k1, k2 = tb.pivots, tb.axes, tb.k1, tb.k2
    if tb.carried.any() and tb.jaw is not None:
        jv = r[tb.jaw.control_index][None] * tb.jaw.units
        m, t = _stage_map(tb.jaw, jv, tb.jaw.pivots[None], tb.jaw.axes[None], tb.jaw.k1[None], tb.jaw.k2[None])
        pivots, axes, k1, k2 = pivots.copy(), axes.copy(), k1.copy(), k2.copy()
        c = tb.carried
        pivots[c] = pivots[c] @ m[0].T + t[0]
        axes[c] = axes[c] @ m[0].T
        k1[c] = m[0] @ k1[c] @ m[0].T
        k2[c] = k1[c] @ k1[c]
    sn, c1 = _sincos(tb.w * vals[:, None])
    dr = sn[..., None, None] * k1[:, None] + c1[..., None, None] * k2[:, None]
    return tb, vals, pivots, axes, k1, dr


def _apply_points(chain: Chain, q: F64, r: F64) -> F64:
    """:func:`apply` for one state on a small point set (n, 3): the same motions, as per-point matrices."""
    tb, vals, pivots, axes, _, dr = _point_motions(chain, r)
    x = np.array(q, dtype=np.float64, copy=True)
    for o in np.flatnonzero((vals != 0.0) & tb.live):
        if tb.rot[o]:
            x += np.einsum("nab,nb->na", dr[o], x - pivots[o])
        else:
            x += (tb.w[o] * vals[o])[:, None] * axes[o]
    return x


def jacobian(chain: Chain, q: F64, r: F64, *, jit: bool | None = None) -> tuple[F64, F64, F64]:
    """The rigid parts for one state with their derivatives (what the solvers linearise).

    Parameters
    ----------
    q : (n, 3) pre-rigid positions (rest plus muscle displacement)
    r : (39,) the state, inside its ranges

    Returns
    -------
    p : (n, 3) positions, :func:`apply`'s (to rounding)
    A : (n, 3, 3) dp/dq, a rotation per point (the map is p = A q + t for a fixed state)
    J : (n, 3, 39) dp/dr, non-zero only in the rigid controls' columns

    Each motion turns x into R x + t; its derivative with respect to its control, taken at the motion's
    output, is w * unit * (axis x (x - pivot)) for a rotation and w * unit * axis for a translation,
    carried to the end by the motions after it (J = R_last ... R_next @ that vector). Compiled where
    available (``jit`` as in :func:`facecore.deform.evaluate`), else numpy.
    """
    r = np.asarray(r, dtype=np.float64)
    if jit is not False and compiled.available():
        x, a, jac = compiled.point_jacobian(chain, q, r)
    else:
        x, a, jac = _jacobian_numpy(chain, q, r)
    tb = _table(chain)
    if tb.tongue_chain is not None:
        # The tongue's root moves with the jaw: for the points on the tongue the jaw columns also carry
        # that motion, which the chain above leaves out; finite differences through apply fill it in.
        on = tb.tongue_points
        cols = np.array(_JAW_CONTROLS, dtype=np.int64)
        step = 1e-6 * SPAN[cols]
        step = np.where(r[cols] + step > HI[cols], -step, step)
        rs = np.repeat(r[None], 4, axis=0)
        rs[np.arange(3), cols] += step
        fp = apply(tb.tongue_chain, q[on], rs, jit=jit)
        jac[np.ix_(on, np.arange(3), cols)] = np.moveaxis((fp[:3] - fp[3][None]) / step[:, None, None], 0, -1)
    return x, a, jac


def _jacobian_numpy(chain: Chain, q: F64, r: F64) -> tuple[F64, F64, F64]:
    """:func:`jacobian` on numpy, without the tongue's ride on the jaw: the reference of the compiled
    :func:`facecore.compiled.point_jacobian`."""
    n = chain.n
    tb, vals, pivots, axes, k1, dr = _point_motions(chain, r)
    x = np.array(q, dtype=np.float64, copy=True)
    live = np.flatnonzero(tb.live)  # motions that move some of these points
    derivs: list[F64] = []
    for o in live:
        if tb.rot[o]:
            c = pivots[o]
            if vals[o] != 0.0:
                x += np.einsum("nab,nb->na", dr[o], x - c)
            derivs.append((tb.w[o] * tb.unit[o])[:, None] * ((x - c) @ k1[o].T))
        else:
            if vals[o] != 0.0:
                x = x + (tb.w[o] * vals[o])[:, None] * axes[o]
            derivs.append((tb.w[o] * tb.unit[o])[:, None] * axes[o])
    # Backward: carry each motion's derivative through the motions after it; their product is A.
    jac = np.zeros((n, 3, N_CONTROLS))
    after: F64 | None = None  # R_last ... R_(o+1), None while it is the identity
    for o, vec in zip(live[::-1], derivs[::-1], strict=True):
        jac[:, :, tb.ctl[o]] += vec if after is None else np.einsum("nab,nb->na", after, vec)
        if tb.rot[o] and vals[o] != 0.0:
            rot = _I3 + dr[o]
            after = rot if after is None else after @ rot
    a = np.broadcast_to(_I3, (n, 3, 3)).copy() if after is None else after
    return x, a, jac
