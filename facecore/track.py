"""Performance capture maths (issue 14), detector-free: feature points seen on video -> face states.

The detector (MediaPipe Face Mesh, in :mod:`app.track`) gives per frame a set of 3-D points in the
camera's frame (x right = the subject's left in a front view, y up, z toward the camera, pixels). This
module turns their trajectories into the 39 controls of one rigged face:

1. **Filter** (:class:`OneEuro`, Casiez et al. 2012): a low-pass whose cutoff rises with the speed, so a
   face at rest does not jitter and a blink is not smeared. Frames with no face are bridged first
   (:func:`bridge`: linear between the nearest frames that have one, held at the ends).
2. **Pose** (:func:`similarity_fit`, Umeyama 1991): a rigid fit with scale of the performer's neutral
   onto each frame: on the whole upper face for the head's rotation, which :func:`head_angles` splits
   into ``head_yaw`` / ``head_pitch`` / ``head_roll`` in the rig's own order (SPEC section 2 step 7:
   R = R_y(yaw) R_x(pitch) R_z(roll)); on the stable points (eye corners, nose bridge, upper forehead),
   which no expression moves, for the pose whose inverse takes the pose out of the expression.
3. **Neutral** (:func:`pick_neutral`): the most relaxed stretch (still, mouth closed, nearest the clip's
   typical shape), or a given time.
4. **Retarget** (:func:`axis_units`): each feature point's displacement from the neutral, per axis in the
   performer's FAP unit for that region (SPEC section 7: ES across, ENS for the brows and eyes, MNS and
   MW for the mouth), times the same unit of the rig.
5. **Solve** (:class:`TrackSolver`): the teach solver's bounded least squares on the retargeted points
   with the previous frame as prior and start, in the image plane (depth counts 1 %: monocular depth is
   weak), the head, the tongue, the jaw's thrust and slide and the lids locked, with a small rise of the
   whole face taken up beside the controls (what the pose fit left); then the lids from the lid aperture
   relative to the neutral, through the rig's own aperture-versus-closure curve.

Shapes: n frames, m points; trajectories ``(n, m, 3) float64``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .controls import INDEX, N_CONTROLS
from .errors import MienError

F64 = NDArray[np.float64]

__all__ = ["LID_FDPS", "OneEuro", "TrackSolver", "TrackStep", "axis_units", "bridge", "facing", "fapu_of",
           "head_angles", "head_rotation", "image_plane_displacement", "image_plane_offsets", "noise_level",
           "pick_neutral", "projection_rows", "quiet_frames", "ray_rotation", "undo_perspective", "refine_depth",
           "similarity_fit"]


# ------------------------------------------------------------------------------------------ filtering

class OneEuro:
    """The One Euro filter over arrays of any shape: per element, an exponential smoother whose cutoff is
    ``min_cutoff + beta * |speed|`` (Hz; speed in the caller's units per second, itself smoothed at
    ``d_cutoff``). Low speed: strong smoothing (no jitter at rest); high speed: little (no lag)."""

    def __init__(self, min_cutoff: float = 1.0, beta: float = 2.0, d_cutoff: float = 1.0) -> None:
        if not (min_cutoff > 0 and beta >= 0 and d_cutoff > 0):
            raise MienError(f"One Euro filter: need min_cutoff > 0, beta >= 0, d_cutoff > 0, got "
                            f"{min_cutoff}, {beta}, {d_cutoff}")
        self.min_cutoff, self.beta, self.d_cutoff = float(min_cutoff), float(beta), float(d_cutoff)
        self._x: F64 | None = None
        self._dx: F64 | None = None
        self._t = 0.0

    @staticmethod
    def _alpha(cutoff: F64 | float, dt: float) -> F64:
        tau = 1.0 / (2.0 * np.pi * np.asarray(cutoff, dtype=np.float64))
        out: F64 = 1.0 / (1.0 + tau / dt)
        return out

    def reset(self) -> None:
        self._x = self._dx = None

    def __call__(self, x: ArrayLike, t: float) -> F64:
        """The filtered value of sample ``x`` taken at time ``t`` (seconds, increasing)."""
        xs = np.asarray(x, dtype=np.float64)
        if self._x is None or self._dx is None or not t > self._t:
            if self._x is None or self._x.shape != xs.shape:
                self._x, self._dx, self._t = xs.copy(), np.zeros_like(xs), float(t)
                return xs.copy()
            return self._x.copy()  # a repeated time stamp: nothing new to filter
        dt = float(t) - self._t
        dx = (xs - self._x) / dt
        self._dx = self._dx + self._alpha(self.d_cutoff, dt) * (dx - self._dx)
        a = self._alpha(self.min_cutoff + self.beta * np.abs(self._dx), dt)
        self._x = self._x + a * (xs - self._x)
        self._t = float(t)
        return self._x.copy()


def _second_differences(series: ArrayLike, valid: ArrayLike | None) -> F64:
    """(n, e) each element's second difference centred on each frame (NaN at the ends, next to a frame
    not measured, or not finite)."""
    x = np.asarray(series, dtype=np.float64)
    n = len(x)
    out = np.full((n, int(np.prod(x.shape[1:], dtype=np.int64))), np.nan)
    if n < 3:
        return out
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]).reshape(n - 2, -1)
    if valid is not None:
        ok = np.asarray(valid, dtype=bool)
        bad = np.ones(n, dtype=bool)
        bad[1:-1] = ~(ok[2:] & ok[1:-1] & ok[:-2])
        out[bad] = np.nan
    return out


def quiet_frames(series: ArrayLike, valid: ArrayLike | None = None, share: float = 0.3) -> NDArray[np.bool_]:
    """(n,) the frames where trajectories ``series`` (n, ...) move least: the ``share`` of the measurable
    frames whose median absolute second difference over the elements is smallest. On many points (the
    feature points) that median is the face's own motion where it moves and the detector's jitter where
    it does not, so these are the frames to read the jitter on."""
    d2 = np.abs(_second_differences(series, valid))
    level = np.full(len(d2), np.inf)
    ok = np.isfinite(d2).any(axis=1)
    if ok.any():
        level[ok] = np.nanmedian(d2[ok], axis=1)
        return np.asarray(level <= np.quantile(level[ok], share), dtype=bool)
    return np.zeros(len(d2), dtype=bool)


def noise_level(series: ArrayLike, valid: ArrayLike | None = None, frames: ArrayLike | None = None) -> float:
    """The white noise on trajectories ``series`` (n, ...) sampled evenly over n frames, as one standard
    deviation in their units; ``valid`` (n,) marks the frames measured (not bridged), ``frames`` (n,) the
    frames to read it on (default all; :func:`quiet_frames` picks the still ones). From the second
    differences: a smooth motion has little at video rates, white noise of sd s gives sd s sqrt(6).
    Robust: their median absolute value over every element and frame (0.6745 sd for a normal), so a
    blink or a glance, which occupies few frames and few points, does not count; a face moving all the
    while (a turn, speech) would, hence ``frames``. 0 where nothing can be read."""
    d2 = _second_differences(series, valid)
    if frames is not None:
        d2 = d2[np.asarray(frames, dtype=bool)]
    d2 = d2[np.isfinite(d2)]
    return float(np.median(np.abs(d2)) / (0.6745 * np.sqrt(6.0))) if d2.size else 0.0


def bridge(points: ArrayLike) -> tuple[F64, NDArray[np.bool_]]:
    """Fill frames without a face: ``points`` (n, m, 3) with NaN rows for them -> (filled, found (n,)).
    Linear between the nearest found frames, held before the first and after the last. None found:
    :class:`MienError`."""
    p = np.array(points, dtype=np.float64)
    found: NDArray[np.bool_] = np.asarray(np.isfinite(p.reshape(len(p), -1)).all(axis=1), dtype=bool)
    if not found.any():
        raise MienError("no frame has a face")
    idx = np.flatnonzero(found)
    k = np.arange(len(p))
    flat = p.reshape(len(p), -1)
    for c in range(flat.shape[1]):
        flat[:, c] = np.interp(k, idx, flat[idx, c])
    filled: F64 = flat.reshape(p.shape)
    return filled, found


# ----------------------------------------------------------------------------------------------- pose

def similarity_fit(src: ArrayLike, dst: ArrayLike, weights: ArrayLike | None = None) -> tuple[float, F64, F64]:
    """(s, R (3, 3), t (3,)) minimising sum w |dst - (s R src + t)|² (Umeyama 1991); R a proper rotation.
    ``src``, ``dst``: (m, 3) corresponding points, m >= 3 not all on a line."""
    a = np.asarray(src, dtype=np.float64)
    b = np.asarray(dst, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 3 or len(a) < 3:
        raise MienError(f"similarity fit needs two (m, 3) point sets with m >= 3, got {a.shape} and {b.shape}")
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    ma, mb = w @ a, w @ b
    a0, b0 = a - ma, b - mb
    cov = (b0 * w[:, None]).T @ a0
    u, sv, vt = np.linalg.svd(cov)
    d = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        d[2] = -1.0
    rot = (u * d) @ vt
    var = float(w @ np.sum(a0 * a0, axis=1))
    s = float((sv * d).sum() / var) if var > 0 else 1.0
    return s, rot, mb - s * rot @ ma


def head_rotation(yaw_deg: float, pitch_deg: float, roll_deg: float) -> F64:
    """R = R_y(yaw) R_x(pitch) R_z(roll), the rig's head rotation (SPEC section 2 step 7; + yaw turns the
    face toward +x, the subject's left; + pitch nods down)."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    rz = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    out: F64 = ry @ rx @ rz
    return out


def head_angles(rot: ArrayLike) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees with ``head_rotation(yaw, pitch, roll) == rot``."""
    m = np.asarray(rot, dtype=np.float64)
    pitch = np.arcsin(np.clip(-m[1, 2], -1.0, 1.0))
    yaw = np.arctan2(m[0, 2], m[2, 2])
    roll = np.arctan2(m[1, 0], m[1, 1])
    return float(np.degrees(yaw)), float(np.degrees(pitch)), float(np.degrees(roll))


def ray_rotation(offset: ArrayLike, focal: float) -> F64:
    """(3, 3) the rotation a face appears to have from where it sits in the frame alone: a face at
    ``offset`` (x right, y up, pixels from the image centre) before a camera of focal length ``focal``
    (pixels) is seen along its own ray, not the optical axis, so a face that faces straight ahead off the
    axis looks turned away from it. ``apparent = ray_rotation(...) @ true``."""
    o = np.asarray(offset, dtype=np.float64)
    d = np.array([-o[0], -o[1], float(focal)])
    d /= np.linalg.norm(d)
    axis = np.cross(d, [0.0, 0.0, 1.0])
    sn, cs = float(np.linalg.norm(axis)), float(d[2])
    if sn < 1e-12:
        return np.eye(3)
    k = axis / sn
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out: F64 = np.eye(3) + sn * kx + (1.0 - cs) * kx @ kx
    return out


def undo_perspective(points: ArrayLike, centre: ArrayLike, focal: float, stable: ArrayLike) -> F64:
    """(n, m, 3) the points as a weak-perspective camera would have seen them: a point nearer the camera
    than the face's stable points by z (the detector's relative depth, in the image's scale) is imaged
    larger about the optical centre by 1 / (1 - z / focal), which is taken out. ``points`` (n, m, 3) x
    right, y up, z toward the camera; ``centre`` (2 or 3,) the optical centre and ``focal`` the focal
    length, both in the points' units; ``stable`` the rows whose mean depth is the face's.

    A pinhole camera sees a face 50 cm away with a 50 degree lens about 10 % larger at the nose than at
    the ears, and a turned head's near side larger than its far side: weak perspective alone reads that
    as expression. The same correction also takes out the turn a face off the optical axis appears to
    have (it is seen along its own ray)."""
    p = np.array(points, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64)[:2]
    z = p[:, :, 2] - p[:, np.asarray(stable), 2].mean(axis=1)[:, None]
    p[:, :, :2] = c + (p[:, :, :2] - c) * (1.0 - z / float(focal))[:, :, None]
    return p


def image_plane_displacement(observed: ArrayLike, neutral: ArrayLike, s: float, rot: ArrayLike,
                             t: ArrayLike) -> F64:
    """(m, 3) each point's displacement from the neutral in the neutral's frame, read from the image
    alone (weak perspective): the observed x, y minus the posed neutral's, carried back through the
    pose's 2 x 2 image-plane part; depth 0 (the detector's depth is a guess, and the pose turns its
    errors into sideways motion)."""
    o = np.asarray(observed, dtype=np.float64)
    n = np.asarray(neutral, dtype=np.float64)
    r = np.asarray(rot, dtype=np.float64)
    posed = s * n @ r.T + np.asarray(t, dtype=np.float64)
    m = s * r[:2, :2]
    out = np.zeros_like(o)
    out[:, :2] = np.linalg.solve(m, (o[:, :2] - posed[:, :2]).T).T
    return out


def image_plane_offsets(observed: ArrayLike, neutral: ArrayLike, s: float, rot: ArrayLike, t: ArrayLike) -> F64:
    """(m, 2) what the camera saw each point move from the posed neutral, in the neutral's size (the
    image offsets over the pose's scale s): the observation of the model-based solve
    (:meth:`TrackSolver.step` with ``project``), where :func:`projection_rows` carries the rig's motion
    into the same image axes."""
    o = np.asarray(observed, dtype=np.float64)
    n = np.asarray(neutral, dtype=np.float64)
    posed = s * n @ np.asarray(rot, dtype=np.float64).T + np.asarray(t, dtype=np.float64)
    out: F64 = (o[:, :2] - posed[:, :2]) / s
    return out


def projection_rows(rot: ArrayLike, factor: ArrayLike) -> F64:
    """(k, 2, 3) per point the weak-perspective camera's map from the rig's 3-D displacement (rig metres,
    the rig's neutral frame) to the image offsets :func:`image_plane_offsets` reads, in rig metres:
    the FAP unit ratios undone per axis (``factor`` (k, 3), :func:`axis_units`: rig / performer), then
    the head's rotation ``rot`` (3, 3), then the image's two axes; all times the point's mean image-plane
    ratio, so a residual is in rig metres as in the 3-D solve."""
    r = np.asarray(rot, dtype=np.float64)
    f = np.asarray(factor, dtype=np.float64)
    g = np.sqrt(f[:, 0] * f[:, 1])  # (k,) the point's size ratio in the image plane
    out: F64 = g[:, None, None] * r[None, :2, :] / f[:, None, :]
    return out


def refine_depth(observed: ArrayLike, neutral: ArrayLike, poses: Sequence[tuple[float, F64, F64]], *,
                 ridge_deg: float = 5.0) -> F64:
    """(m,) a depth correction per neutral point from the clip's head motion (a little structure from
    motion): a point whose depth is wrong by dz drifts across the image by s R[:2, 2] dz as the head
    turns, which no expression does in step with the turn. Least squares per point over the frames, with
    a ridge worth ``n`` frames turned ``ridge_deg`` (a clip with little turning changes little).

    ``observed`` (n, m, 3), ``neutral`` (m, 3), ``poses`` n (s, R, t) with observed ~ s R neutral + t."""
    o = np.asarray(observed, dtype=np.float64)
    nt = np.asarray(neutral, dtype=np.float64)
    num = np.zeros(len(nt))
    den = 0.0
    for i, (s, rot, t) in enumerate(poses):
        a = s * rot[:2, 2]  # (2,) image motion per unit of depth
        res = o[i, :, :2] - (s * nt @ rot.T + t)[:, :2]  # (m, 2)
        num += res @ a
        den += float(a @ a)
    s_mean = float(np.mean([p[0] for p in poses])) if poses else 1.0
    den += len(poses) * (s_mean * np.sin(np.radians(ridge_deg))) ** 2
    out: F64 = num / den if den > 0 else num
    return out


# ------------------------------------------------------------------------------------- neutral, FAPU

def pick_neutral(shapes: ArrayLike, times: ArrayLike, *, scale: float, mouth: tuple[int, int] | None = None,
                 window_s: float = 0.4, turn: ArrayLike | None = None, early: float = 0.25) -> tuple[int, int]:
    """Frames [a, b) of the most relaxed stretch of about ``window_s`` seconds.

    ``shapes`` (n, m, 3): the points with the pose taken out (any one reference); ``scale`` a face size
    (pixels) the scores are measured in; ``mouth`` the rows of the inner lip midpoints (upper, lower).
    Score per window: its mean distance from the clip's median shape, its motion (spread about its own
    mean), with ``mouth`` its mean lip gap, with ``turn`` (n,) (radians, how far each frame's head is
    from facing the camera) its mean turn; the earliest stretch scoring within ``early`` (a fraction) of
    the smallest wins."""
    c = np.asarray(shapes, dtype=np.float64) / scale
    ts = np.asarray(times, dtype=np.float64)
    n = len(c)
    if n == 0:
        raise MienError("no frames to pick a neutral from")
    step = float(np.median(np.diff(ts))) if n > 1 else 1.0
    # A short clip gets a shorter window: the neutral must not take in the whole clip (and its blink).
    w = int(max(1, min(n // 3 or 1, round(window_s / max(step, 1e-6)))))
    med = np.median(c, axis=0)
    far = np.sqrt(np.mean(np.sum((c - med) ** 2, axis=2), axis=1))  # (n,)
    gap = np.zeros(n) if mouth is None else np.abs(c[:, mouth[0], 1] - c[:, mouth[1], 1])
    if turn is not None:
        gap = gap + np.abs(np.asarray(turn, dtype=np.float64))
    scores = np.empty(n - w + 1)
    for a in range(0, n - w + 1):
        seg = c[a:a + w]
        motion = float(np.sqrt(np.mean(np.sum((seg - seg.mean(axis=0)) ** 2, axis=2))))
        scores[a] = float(far[a:a + w].mean() + gap[a:a + w].mean() + 2.0 * motion)
    # Of the stretches about as relaxed as the best, the earliest: a take starts with the relaxed face the
    # docs ask for, and the detector, which tracks from frame to frame, has not yet carried anything over
    # from the expressions (two rests of one clip measured apart by 8 % of the lid gap).
    at = int(np.flatnonzero(scores <= scores.min() * (1.0 + early) + 1e-12)[0])
    return at, at + w


def facing(left: ArrayLike, right: ArrayLike) -> F64:
    """(n,) radians: how far each frame's face is turned from the camera in yaw and roll (summed
    magnitudes), from the 3-D line between the outer eye corners ``left``, ``right`` (n, 3). (Pitch has no
    such cue: faces differ in profile.)"""
    e = np.asarray(left, dtype=np.float64) - np.asarray(right, dtype=np.float64)
    out: F64 = np.abs(np.arctan2(-e[:, 2], e[:, 0])) + np.abs(np.arctan2(e[:, 1], e[:, 0]))
    return out


def fapu_of(points: Mapping[str, ArrayLike]) -> dict[str, float]:
    """The FAP unit distances (not yet / 1024) of a neutral face from its feature points: ES (3.5 to 3.6,
    across), ENS (the pupils' height above 9.15), MNS (9.15 above 2.2), MW (8.3 to 8.4, across)."""
    need = [k for k in ("3.5", "3.6", "9.15", "2.2", "8.3", "8.4") if k not in points]
    if need:
        raise MienError(f"the FAP units need feature point(s) {', '.join(need)}")
    p = {k: np.asarray(v, dtype=np.float64) for k, v in points.items()}
    out = {"ES": float(p["3.5"][0] - p["3.6"][0]),
           "ENS": float(0.5 * (p["3.5"][1] + p["3.6"][1]) - p["9.15"][1]),
           "MNS": float(p["9.15"][1] - p["2.2"][1]),
           "MW": float(p["8.3"][0] - p["8.4"][0])}
    bad = [k for k, v in out.items() if not v > 0]
    if bad:
        raise MienError(f"FAP unit(s) {', '.join(bad)} not positive: the feature points do not look like a "
                        f"front view of a face")
    return out


def _region_units(fdp: str) -> tuple[str, str, str]:
    """The FAP unit of each axis (x, y, z) for a feature point, after MPEG-4's FAP table: the mouth in MW
    across and MNS up and out, brows / eyes / cheeks / nose in ES across and ENS up and out."""
    group = fdp.split(".")[0]
    if group in ("2", "8"):
        return ("MW", "MNS", "MNS")
    return ("ES", "ENS", "ENS")


def axis_units(ids: Sequence[str], performer: Mapping[str, float], rig: Mapping[str, float]) -> F64:
    """(k, 3) factors taking each point's displacement from the performer's units to the rig's."""
    out = np.ones((len(ids), 3))
    for i, fdp in enumerate(ids):
        for a, u in enumerate(_region_units(fdp)):
            out[i, a] = rig[u] / performer[u]
    return out


# ---------------------------------------------------------------------------------------------- solve

#: The upper and lower lid midpoints per eye (left, right): the lids are solved from their gap, not as
#: targets (a lid point dragged down by a squint must not read as a blink).
LID_FDPS: tuple[tuple[str, str], tuple[str, str]] = (("3.1", "3.3"), ("3.2", "3.4"))
#: The pull toward rest (:class:`TrackSolver`'s ``sparsity``, mouth widths) and the lids' dead band (a
#: share of the neutral's gap): at least these, and more on a noisy take, in proportion to the noise
#: :func:`noise_level` measures on its stillest frames (``noise``, ``iris_noise``, ``lid_noise``). A
#: render's detector noise is tiny and gets the floors; a webcam's is not. Measured on the closed loops
#: (tests/test_track_loop.py), with white noise of 0.5 and 1 pixel added to the detector's landmarks for
#: the webcam's case (docs/track.md): the floor 0.01 (was 0.03) raises the controls that correlate 0.9
#: from 4 to 8 of 22 (built-in head) and 5 to 6 (ICT), as still at rest; the noise-scaled thresholds
#: keep 0.5 and 1 pixel of noise under 0.4 % of a range at rest (up to 3.6 % with 0.03 fixed, 27 % with
#: 0.01).
SPARSITY = 0.01
NOISE_SPARSITY = 4.0
LID_DEADBAND = 0.02
NOISE_LID = 2.0
#: Fit the controls the pull toward rest lets move again without it (a relaxed lasso): the pull then only
#: picks which move. Measured on the closed loops (tests/test_track_loop.py): the smile's worst key
#: 54 -> 46 % of its range on the built-in head, 72 -> 63 % on ICT, a still face as still; the solve step
#: 0.06 ms slower.
DEBIAS = True
#: Let the solve take up a small rise of the whole face beside the controls (:class:`TrackSolver`,
#: ``slack``). Measured on the closed loops: the jaw in speech 0.66 -> 0.76 (ICT) and 0.69 -> 0.72
#: (built-in head), as still at rest; on three more clips not tuned on, 0.59 -> 0.74 (ICT, a turn of 20
#: degrees in speech), and in FACS combinations 0.87 -> 0.92 (ICT) and 0.94 -> 0.97 (built-in head).
POSE_SLACK = True
#: The chin's feature points (2.1 under it, 2.10 on its front) count this much in the solve: Face Mesh's
#: chin points hardly move when the rendered jaw opens, and at full weight they held the jaw shut.
#: Measured on the closed loops: the speech jaw 0.73 -> 0.83 (ICT) and 0.73 -> 0.75 (built-in head); on
#: three clips not tuned on 0.73 -> 0.81 and 0.80 -> 0.84; nothing else moved by more than the built-in
#: head's depressor anguli in one FACS clip (0.50 -> 0.37). Not 0: on a real face the chin may follow.
CHIN_WEIGHT = 0.3
_CHIN = ("2.1", "2.10")
#: The least share of the lid gap a rig's full eyelid closure must close at its lid points for its own
#: gap-versus-closure curve to be used.
LID_MIN_CLOSING = 0.5
_LID_TARGETS = {"3.1", "3.2", "3.3", "3.4", "3.13", "3.14"}
#: Not solved: the head (from the pose), the lids (from their gaps), what the image plane does not see
#: (the tongue, the jaw's thrust), and the jaw's slide, which at the feature points looks like a one-sided
#: smile (solved, it took the built-in head's right smile for a slide: the smile's key error 28 -> 56 %).
_LOCKED = ("head_pitch", "head_yaw", "head_roll", "tongue_raise", "eyelid_l", "eyelid_r", "jaw_thrust", "jaw_slide")
_PUPILS = ("3.5", "3.6")


@dataclass
class TrackStep:
    """One solved frame: the state (39,) and the worst target residual in mouth widths."""

    state: F64
    residual: float


class TrackSolver:
    """Per-frame inverse kinematics for tracking on one rigged face (module docstring, step 5).

    One damped Gauss-Newton step per frame, linearised at the previous frame's state (a warm start: at
    video rates the face moves little between frames, and what one step leaves is taken up by the next),
    in the teach solver's span-scaled controls with its regulariser (:class:`facecore.solve.Solver`), on
    a rigid chain cut down to the tracked points. ``ids``: the feature points the tracker sees (those the
    face lacks, and the lid points, are dropped from the targets). ``noise``: the take's white noise on
    those points (mouth widths), ``iris_noise`` on the irises (default: ``noise``) and ``lid_noise`` on
    the lid gaps (shares of the neutral's), as :func:`noise_level` reads them; they raise the pull toward
    rest, the gaze's and the lids' dead band above their floors (:data:`SPARSITY`, :data:`LID_DEADBAND`).
    """

    def __init__(self, face: object, ids: Sequence[str], *, smooth: float = 5e-3, sparsity: float = SPARSITY,
                 noise: float = 0.0, lid_noise: float = 0.0, iris_noise: float | None = None) -> None:
        from .deform import LINEAR_INDEX
        from .solve import solver_for

        s = solver_for(face)  # type: ignore[arg-type]
        self.solver = s
        self.ids = tuple(k for k in ids if k in s.index and k not in _LID_TARGETS)
        lid_ids = [k for pair in LID_FDPS for k in pair if k in s.index]
        self.lids = [(len(self.ids) + lid_ids.index(a), len(self.ids) + lid_ids.index(b))
                     if a in lid_ids and b in lid_ids else None for a, b in LID_FDPS]
        rows = np.array([s.index[k] for k in (*self.ids, *lid_ids)], dtype=np.int64)
        self.k = len(self.ids)
        self.rest_all: F64 = s.rest[rows]
        self.rest: F64 = self.rest_all[:self.k]
        self.basis: F64 = s.basis[rows]
        full = s.face.chain.subset(s.vertices[rows])
        self.full_chain = full
        # The solve linearises only the rigid parts it may move (the jaw, the eyes): the lids, the tongue
        # and the head are locked at 0 there, where their stages are the identity.
        from .kinematics import Chain

        self.chain = Chain(full.n, tuple(st for st in full.stages if st.name in ("jaw", "eye_l", "eye_r")))
        self.linear = LINEAR_INDEX
        self.mw = s.mouth_width
        rig_points = {k: s.rest[i] for k, i in s.index.items()}
        if "9.15" not in rig_points and "9.3" in rig_points:  # a face rigged without the nose base
            rig_points["9.15"] = rig_points["9.3"]
        self.fapu = fapu_of(rig_points)
        self.locked = np.zeros(N_CONTROLS, dtype=bool)
        self.locked[[INDEX[n] for n in _LOCKED]] = True
        self.free = np.flatnonzero(~self.locked)
        from .controls import HI, LO, SPAN

        self.mu2: F64 = (float(smooth) * s.reg_scale) ** 2
        self.floor = float(sparsity)
        sparsity = max(self.floor, NOISE_SPARSITY * float(noise))
        self.sparsity = sparsity
        self.deadband = max(LID_DEADBAND, NOISE_LID * float(lid_noise))
        # A pull toward rest on the contractions (an L1 term, linear since they are >= 0): a muscle
        # joins only when the residual's share along its own motion exceeds ``sparsity`` mouth widths
        # (the floor, or NOISE_SPARSITY times the take's noise ``noise``, mouth widths), so the detector's
        # noise does not wake the muscles that barely move any point (nasalis moves 9.1 by 4 % at full
        # contraction).
        l1 = np.zeros(N_CONTROLS)
        jac0 = s._linearise(np.zeros(N_CONTROLS))[1][rows[:self.k], :2]  # the image plane's columns
        cols = np.linalg.norm(jac0.reshape(-1, N_CONTROLS), axis=0)
        l1[LINEAR_INDEX] = float(sparsity) * cols[LINEAR_INDEX] * SPAN[LINEAR_INDEX] / s.mouth_width
        # The jaw too (toward closed), so that lips pulled down by their muscles are not read as a jaw, and
        # the eyes (toward straight ahead, a third as strongly: a look under about 1 degree), so the irises' jitter
        # does not make a still gaze wander. These have both signs: an L1 kink at 0, handled in
        # :meth:`step`.
        self.kinked = np.array([INDEX[n] for n in ("jaw_open", "eye_pitch_l", "eye_pitch_r", "eye_yaw_l", "eye_yaw_r")],
                               dtype=np.int64)
        # On a noisy take the eyes get the whole noise-scaled pull, from the irises' own noise (they jitter
        # more than the other points, and one iris point carries each eye's gaze).
        eyes = max(self.floor / 3.0, NOISE_SPARSITY * float(noise if iris_noise is None else iris_noise))
        weight = np.where(np.arange(len(self.kinked)) < 1, sparsity, eyes)
        l1[self.kinked] = weight * cols[self.kinked] * SPAN[self.kinked] / s.mouth_width
        self.l1: F64 = l1[self.free]
        self.kinked_free = np.array([int(np.flatnonzero(self.free == c)[0]) for c in self.kinked], dtype=np.int64)
        self.span, self.lo, self.hi = SPAN, LO, HI
        self.depth = np.array([1.0, 1.0, 0.1])  # sqrt of the solver's 1 % depth weight
        # The pose's slack: a small rise of the whole face that the fit takes up beside the controls, so
        # that what the pose fit left (on a turned head, a degree or two of the detector's error lifts the
        # whole lower face by millimetres) is not read as expression: no expression moves the brows, the
        # eyes, the nose and the chin up together. (A pitch and a scale as well helped the jaw more but
        # took raised brows with lowered lip corners for a pose; a sideways shift or a roll would take a
        # one-sided smile: docs/track.md.) Per unit (mouth widths) in metres; the prior (the noise, 0.005
        # mouth widths, over its expected size, 0.03) barely binds.
        self.slack: F64 = np.zeros((self.k, 3, 1))
        self.slack[:, 1, 0] = self.mw
        self.slack_prior: F64 = np.array([(0.005 / 0.03) ** 2])
        # The rig turns the head about the axes of its own head frame (columns pitch, yaw, roll), which
        # may lean a little against the world's: angles are read in that frame (:meth:`head_angles`).
        hd = s.face.rig.head
        self.head_frame: F64 = np.eye(3) if hd is None else np.asarray(hd.frame, dtype=np.float64)
        self.weight: F64 = np.ones(self.k)
        self.weight[[i for i, k in enumerate(self.ids) if k in _CHIN]] = CHIN_WEIGHT
        self.debias = DEBIAS
        self.pupil_rows = np.array([i for i, k in enumerate(self.ids) if k in _PUPILS], dtype=np.int64)
        # The rig's lid gap (y) as each eyelid closes from 0 to 1, every other control at rest, relative
        # to the open gap.
        self.closure = np.linspace(0.0, 1.0, 21)
        self.gap_curve: list[F64 | None] = []
        for side, pair in zip(("l", "r"), self.lids, strict=True):
            if pair is None:
                self.gap_curve.append(None)
                continue
            g = []
            for c in self.closure:
                r = np.zeros(N_CONTROLS)
                r[INDEX[f"eyelid_{side}"]] = c
                p = self._forward(r)
                g.append(p[pair[0], 1] - p[pair[1], 1])
            curve = np.minimum.accumulate(np.asarray(g) / g[0]) if g[0] > 0 else np.ones(len(g))
            if curve[-1] > 1.0 - LID_MIN_CLOSING:
                # A rig whose lid points do not follow its eyelid control (they sit outside the lid's
                # weights): the curve is flat and would read any narrowing as a shut lid. The gap's
                # fraction is then read as the closure directly.
                curve = 1.0 - self.closure
            self.gap_curve.append(curve)

    def head_angles(self, rot: ArrayLike) -> tuple[float, float, float]:
        """(yaw, pitch, roll) degrees of the rig's head controls that turn its head by ``rot`` (3, 3), a
        rotation in world (camera) axes."""
        f = self.head_frame
        return head_angles(f.T @ np.asarray(rot, dtype=np.float64) @ f)

    def _forward(self, r: F64) -> F64:
        from . import kinematics

        q = self.rest_all + self.basis @ r[self.linear]
        out: F64 = kinematics.apply(self.full_chain, q, r[None])[0]
        return out

    def _linearise(self, r: F64) -> tuple[F64, F64]:
        from . import kinematics

        q = self.rest_all + self.basis @ r[self.linear]
        f, a, jac = kinematics.jacobian(self.chain, q, r)
        jac[:, :, self.linear] = np.einsum("kab,kbc->kac", a, self.basis)
        return f, jac

    def _slack_out(self, jn: F64, res: F64, js: F64) -> tuple[F64, F64, F64 | None]:
        """The pose's slack (columns ``jn``, scaled as the residual) solved out of the step's least
        squares: minimising over it leaves the part of the residual and of the controls' columns it cannot
        explain, Q res and Q js with Q = I - Jn A^-1 Jn' (A = Jn' Jn + prior). Returns (Q res, Q js, A),
        or the inputs and None with :data:`POSE_SLACK` off."""
        if not POSE_SLACK:
            return res, js, None
        a: F64 = jn.T @ jn + np.diag(self.slack_prior)
        both = np.linalg.solve(a, jn.T @ np.column_stack([res, js]))  # one solve for both right-hand sides
        return res - jn @ both[:, 0], js - jn @ both[:, 1:], a

    def step(self, displacement: ArrayLike, lid_fraction: ArrayLike, previous: ArrayLike,
             head: tuple[float, float, float] = (0.0, 0.0, 0.0), project: ArrayLike | None = None) -> TrackStep:
        """Solve one frame: ``displacement`` (k, 3) rig metres from rest for :attr:`ids`; ``lid_fraction``
        (2,) each eye's lid gap over its neutral gap (left, right); ``previous`` (39,) the last frame's
        state; ``head`` (yaw, pitch, roll) degrees, written as they are.

        With ``project`` (k, 2, 3) the fit is model-based in the image plane: ``displacement`` is then
        (k, 2), what the camera saw each point move (rig metres, image axes), and the rig's own 3-D motion
        of each point from rest is carried into the image by ``project[i]`` (:func:`projection_rows`: the
        head's pose and the FAP unit ratios) before it is compared. A turned head then sees the depth part
        of a motion (the chin going back as the jaw opens) as the sideways motion it makes in the image,
        instead of that being read as a sideways motion of the face."""
        from .solve import box_qp

        r0 = np.clip(np.asarray(previous, dtype=np.float64), self.lo, self.hi)
        r0[self.locked] = 0.0
        lf = np.clip(np.asarray(lid_fraction, dtype=np.float64), 0.0, 1.5)
        w = self.weight.copy()
        # A closing lid hides the iris: the gaze then keeps its last value instead of following noise.
        w[self.pupil_rows] = float(np.clip(lf.min(), 0.0, 1.0)) ** 2
        f, jac = self._linearise(r0)
        if project is None:
            y = self.rest + np.asarray(displacement, dtype=np.float64)
            scale = (np.sqrt(w) / self.mw)[:, None] * self.depth[None, :]  # (k, 3)
            res = ((f[:self.k] - y) * scale).reshape(-1)
            js = (jac[:self.k][:, :, self.free] * (self.span[self.free] * scale[:, :, None])).reshape(
                -1, len(self.free))
            jn = (self.slack * scale[:, :, None]).reshape(-1, self.slack.shape[2])
            res, jm, a = self._slack_out(jn, res, js)
        else:
            pm = np.asarray(project, dtype=np.float64)
            obs = np.asarray(displacement, dtype=np.float64)
            if pm.shape != (self.k, 2, 3) or obs.shape != (self.k, 2):
                raise MienError(f"image-plane step: need project ({self.k}, 2, 3) and displacement "
                                f"({self.k}, 2), got {pm.shape} and {obs.shape}")
            sc = (np.sqrt(w) / self.mw)[:, None]  # (k, 1)
            res = ((np.einsum("kab,kb->ka", pm, f[:self.k] - self.rest) - obs) * sc).reshape(-1)
            jp = np.einsum("kab,kbc->kac", pm, jac[:self.k][:, :, self.free])
            js = (jp * (self.span[self.free] * sc[:, :, None])).reshape(-1, len(self.free))
            jn = (np.einsum("kab,kbc->kac", pm, self.slack) * sc[:, :, None]).reshape(-1, self.slack.shape[2])
            res, jm, a = self._slack_out(jn, res, js)
        h = js.T @ jm + np.diag(self.mu2[self.free] + 1e-9)
        u0 = r0[self.free] / self.span[self.free]
        l1 = self.l1.copy()
        # The side of the kink each such control steps on: its own side, or at 0 the side the data pulls
        # it to, past the pull toward rest (OWL-QN's choice of orthant). Without that a control at 0 could
        # only ever leave it upward: a gaze back at straight ahead never looked left or down again.
        # (res is already the slack's projection Q res, so js' res is the joint problem's js' Q res; jm'
        # res would be js' Q^2 res, off where the slack's prior binds.)
        g0 = -js.T @ res
        at0 = r0[self.kinked] == 0.0
        below = (r0[self.kinked] < 0) | (at0 & (g0[self.kinked_free] < -l1[self.kinked_free]))
        l1[self.kinked_free[below]] *= -1.0
        g = g0 - l1
        lo = self.lo[self.free] / self.span[self.free] - u0
        hi = self.hi[self.free] / self.span[self.free] - u0
        # The pulls toward 0 of the jaw and the eyes have a kink there: one step stays on one side of it
        # (orthant-wise, as in OWL-QN), so they settle at 0 instead of jumping across it every frame.
        j = self.kinked_free
        lo[j[~below]] = np.maximum(lo[j[~below]], -u0[j[~below]])
        hi[j[below]] = np.minimum(hi[j[below]], -u0[j[below]])
        # Warm active set: the controls at a bound in the last frame start held there (most muscles rest
        # at 0 for many frames, and releasing them one by one costs a solve each); one that then wants to
        # move inward is released by a second, short pass.
        at_lo, at_hi = lo >= -1e-12, hi <= 1e-12
        du, _ = box_qp(h, g, np.where(at_hi, 0.0, lo), np.where(at_lo, 0.0, hi), np.zeros(len(self.free)))
        grad = h @ du - g
        if ((at_lo & (grad < -1e-12)) | (at_hi & (grad > 1e-12))).any():
            du, _ = box_qp(h, g, lo, hi, du)
        if self.debias:
            # The pull toward rest picks which controls move; it also shrinks those that do (a smile comes
            # back smaller). Those that moved are fitted again without it (a relaxed lasso), the rest held.
            u1 = u0 + du
            moving = np.abs(u1) > 1e-9
            if moving.any():
                g2 = -js.T @ res - np.where(moving, 0.0, l1)
                du, _ = box_qp(h, g2, np.where(moving, lo, du), np.where(moving, hi, du), du)
        r = r0.copy()
        r[self.free] = (u0 + du) * self.span[self.free]
        dr = r - r0
        pts = f + jac @ dr  # the step's linear prediction, lid points included
        # The lids: the closure whose rig gap, on top of what the other controls do to it, matches the
        # performer's gap relative to the neutral.
        for side, pair, curve, frac in zip(("l", "r"), self.lids, self.gap_curve, lf, strict=True):
            if pair is None or curve is None:
                continue
            rest_gap = self.rest_all[pair[0], 1] - self.rest_all[pair[1], 1]
            other = (pts[pair[0], 1] - pts[pair[1], 1]) / max(rest_gap, 1e-9)
            # A dead band: a lid gap within the dead band of the neutral's is the neutral's (the
            # detector's lid points jitter on an open eye; more on a webcam's than a render's), and the
            # closures beyond it scaled back to the whole range (a shut lid reads shut).
            frac = 1.0 - max(0.0, (1.0 - float(frac)) - self.deadband) / (1.0 - self.deadband)
            want = frac / max(float(other), 1e-3)
            # the curve falls from 1 (open) toward 0 (shut): the closure at the wanted fraction.
            r[INDEX[f"eyelid_{side}"]] = float(np.interp(want, curve[::-1], self.closure[::-1]))
        r[INDEX["head_yaw"]], r[INDEX["head_pitch"]], r[INDEX["head_roll"]] = head
        if project is None:
            gone = pts[:self.k] - y
            if a is not None:  # what is left once the slack has taken its share, as in the fit
                nu = np.linalg.solve(a, jn.T @ (gone * scale).reshape(-1))
                gone = gone - self.slack @ nu
        else:
            gone = np.einsum("kab,kb->ka", np.asarray(project, dtype=np.float64), pts[:self.k] - self.rest) - obs
        miss = float(np.max(np.linalg.norm(gone, axis=1))) / self.mw if self.k else 0.0
        return TrackStep(np.clip(r, self.lo, self.hi), miss)
