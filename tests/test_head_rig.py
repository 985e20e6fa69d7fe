"""The built-in head's rig (from the template): lids, jaw, teeth, every control, left/right, mirror."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.controls import CONTROLS, HI, INDEX, LO, NAMES, from_mapping, mirror
from facecore.face import PARTS, mirror_map

FLIP = np.array([-1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


def _lm(face: fc.Face, pos: np.ndarray, k: str) -> np.ndarray:
    return pos[face.landmarks[k]]


def _part(face: fc.Face, *names: str) -> np.ndarray:
    return np.isin(face.labels, [PARTS.index(n) for n in names])


@pytest.mark.parametrize("side,up,lo", [("l", "3.1", "3.3"), ("r", "3.2", "3.4")])
def test_eyelid_closes_onto_the_lower_lid_without_entering_the_eye(head: fc.Face, side: str, up: str,
                                                                    lo: str) -> None:
    rest_gap = np.linalg.norm(_lm(head, head.rest, up) - _lm(head, head.rest, lo))
    p = fc.deform(head, from_mapping({f"eyelid_{side}": 1.0}))
    gap = np.linalg.norm(_lm(head, p, up) - _lm(head, p, lo))
    assert gap <= 0.05 * rest_gap, (gap, rest_gap)
    # No lid vertex inside the eyeball, at any closure on the way.
    eye = head.rig.eyes[side]
    ball = eye.weights > 0
    r_ball = np.linalg.norm(head.rest[ball] - eye.centre, axis=1).max()
    lid = head.rig.eyelids[side].weights > 0
    for c in (0.25, 0.5, 0.75, 1.0):
        q = fc.deform(head, from_mapping({f"eyelid_{side}": c}))
        r = np.linalg.norm(q[lid] - eye.centre, axis=1)
        assert r.min() > r_ball, (c, r.min(), r_ball)


def _front_labels(face: fc.Face, p: np.ndarray, centre: np.ndarray, half: float, px: float) -> np.ndarray:
    """An orthographic view along -z: per pixel the label of the front-most vertex or triangle centroid
    (pixels larger than the skin's vertex spacing, so the skin leaves no holes)."""
    cen = p[face.faces].mean(axis=1)
    pts = np.vstack([p, cen])
    lab = np.concatenate([face.labels, face.labels[face.faces[:, 0]]])
    n = int(round(2 * half / px))
    ij = np.floor((pts[:, :2] - (centre[:2] - half)) / px).astype(int)
    ok = (ij >= 0).all(axis=1) & (ij < n).all(axis=1)
    ij, z, lab = ij[ok], pts[ok, 2], lab[ok]
    flat = ij[:, 1] * n + ij[:, 0]
    order = np.lexsort((z, flat))  # per pixel, the last one is the front-most
    last = np.r_[flat[order][1:] != flat[order][:-1], True]
    img = np.full(n * n, -1)
    img[flat[order][last]] = lab[order][last]
    return img.reshape(n, n)


def test_jaw_open_parts_the_lips_and_shows_the_teeth(head: fc.Face) -> None:
    mw = np.linalg.norm(_lm(head, head.rest, "8.3") - _lm(head, head.rest, "8.4"))
    p = fc.deform(head, from_mapping({"jaw_open": 1.0}))
    parted = np.linalg.norm(_lm(head, p, "2.2") - _lm(head, p, "2.3"))
    assert parted >= 0.25 * mw, (parted, mw)
    mouth = 0.5 * (_lm(head, head.rest, "8.3") + _lm(head, head.rest, "8.4"))
    teeth = [PARTS.index("upper_teeth"), PARTS.index("lower_teeth")]
    closed = _front_labels(head, head.rest, mouth, 0.04, 0.002)
    assert not np.isin(closed, teeth).any(), "teeth show through closed lips"
    img = _front_labels(head, p, mouth, 0.04, 0.002)
    assert (img == teeth[0]).sum() >= 5, "upper teeth hidden with the jaw open"
    assert (img == teeth[1]).sum() >= 5, "lower teeth hidden with the jaw open"


def test_lower_teeth_never_pass_through_the_upper(head: fc.Face) -> None:
    """Inside test against the nearest upper-tooth vertex and its normal (both surfaces are dense)."""
    from scipy.spatial import cKDTree

    upper = _part(head, "upper_teeth")
    lower = _part(head, "lower_teeth")
    up_p = head.rest[upper]
    up_n = fc.vertex_normals(head.rest, head.faces)[upper]
    tree = cKDTree(up_p)
    lo_b, hi_b = up_p.min(axis=0) - 0.002, up_p.max(axis=0) + 0.002
    closest = np.inf
    for j in np.linspace(LO[INDEX["jaw_open"]], HI[INDEX["jaw_open"]], 14):
        q = fc.deform(head, from_mapping({"jaw_open": j}))[lower]
        q = q[((q > lo_b) & (q < hi_b)).all(axis=1)]
        if not len(q):
            continue
        d, i = tree.query(q)
        signed = np.einsum("ij,ij->i", q - up_p[i], up_n[i])
        near = d < 0.0015
        assert not (near & (signed < -0.0002)).any(), f"jaw_open {j:.2f}: a lower tooth inside an upper one"
        closest = min(closest, float(d.min()))
    assert closest < 0.002, "at the clench the teeth should meet"


def _probe_value(spec) -> float:  # type: ignore[no-untyped-def]
    return spec.hi if spec.hi > 0 else spec.lo


def test_every_control_moves_something_visible(head: fc.Face) -> None:
    visible = ~_part(head, "mouth")  # the inside of the mouth aside, everything can be seen
    for spec in CONTROLS:
        p = fc.deform(head, from_mapping({spec.name: _probe_value(spec)}, clamp_range=False))
        d = np.linalg.norm(p - head.rest, axis=1)[visible]
        assert d.max() > 0.001, f"{spec.name} moves nothing by more than 1 mm ({d.max():.5f})"


def test_left_controls_move_the_left_side(head: fc.Face) -> None:
    x = head.rest[:, 0]
    for name in NAMES:
        if not name.endswith("_l"):
            continue
        p = fc.deform(head, from_mapping({name: _probe_value(CONTROLS[INDEX[name]])}))
        d = np.linalg.norm(p - head.rest, axis=1)
        left, right = d[x > 0].sum(), d[x < 0].sum()
        assert left > 8.0 * right, f"{name}: left {left:.4f} vs right {right:.4f}"


def test_mirror_property(head: fc.Face) -> None:
    """deform(mirror(c)) == mirror(deform(c)) with the vertex mirror map (Foundation issue)."""
    mm = mirror_map(head.rest)
    assert mm is not None
    rng = np.random.default_rng(7)
    for _ in range(3):
        c = LO + rng.random(len(LO)) * (HI - LO)
        c[INDEX["head_pitch"]] *= 0.3
        a = fc.deform(head, mirror(c))
        b = fc.deform(head, c)[mm] * FLIP
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_upper_lip_muscles_leave_the_lower_lip_alone(head: fc.Face) -> None:
    for name in ("levator_labii_l", "levator_labii_nasi_l", "nasalis_l"):
        p = fc.deform(head, from_mapping({name: 0.3}))
        up = np.linalg.norm(_lm(head, p, "8.5") - _lm(head, head.rest, "8.5"))
        lo = np.linalg.norm(_lm(head, p, "8.7") - _lm(head, head.rest, "8.7"))
        assert lo <= 0.1 * max(up, 1e-6) or lo < 1e-5, (name, up, lo)
    p = fc.deform(head, from_mapping({"depressor_labii_l": 0.3}))
    assert np.linalg.norm(_lm(head, p, "8.5") - _lm(head, head.rest, "8.5")) < 1e-4


def test_named_controls_move_feature_points_the_anatomical_way(head: fc.Face) -> None:
    def move(name: str, k: str, v: float = 0.3) -> np.ndarray:
        p = fc.deform(head, from_mapping({name: v}))
        return _lm(head, p, k) - _lm(head, head.rest, k)

    assert move("zygomatic_major_l", "8.3")[1] > 0.002 and move("zygomatic_major_l", "8.3")[0] > 0  # up, out
    assert move("depressor_anguli_l", "8.3")[1] < -0.001  # corner down
    assert move("frontalis_inner_l", "4.1")[1] > 0.002  # inner brow up
    assert move("frontalis_outer_l", "4.5")[1] > 0.002  # outer brow up
    c = move("corrugator_l", "4.1")
    assert c[0] < 0  # brow drawn toward the midline
    assert move("levator_labii_l", "8.5")[1] > 0.001  # upper lip up
    assert move("depressor_labii_l", "8.7")[1] < -0.001  # lower lip down
    assert move("mentalis_l", "2.10")[1] > 0.0005  # chin skin up
    assert move("jaw_open", "2.1", 1.0)[1] < -0.01  # chin down
    assert move("orbicularis_oris", "8.3", 1.0)[0] < -0.002  # mouth corner toward the middle
    assert move("orbicularis_oris", "8.1", 1.0)[2] > 0.002  # lips forward (pucker)
