"""Tests that pin the model of SPEC.md section 2 down, on the synthetic symmetric face (and on the built-in
head through tests/test_head*.py)."""

import numpy as np
import pytest

import facecore as fc
from facecore.deform import LINEAR_INDEX, muscle_field, rotate, sphincter_field
from facecore.face import mirror_map


def state(**kw):
    return fc.from_mapping(kw)


def test_zero_controls_give_rest_exactly(synth):
    p = fc.deform(synth, fc.zeros())
    assert np.array_equal(p, synth.rest)
    assert p is not synth.rest and not synth.rest.flags.writeable


@pytest.mark.parametrize("name", fc.MUSCLE_NAMES)
def test_muscle_moves_only_its_zone_toward_origin(synth, name):
    m = synth.rig.muscles[name]
    p = fc.deform(synth, state(**{name: 0.3}))
    d = p - synth.rest
    moved = np.linalg.norm(d, axis=1) > 0
    assert moved.any(), f"{name} moves nothing"
    rel = synth.rest[moved] - m.origin
    dist = np.linalg.norm(rel, axis=1)
    axis = (m.insertion - m.origin) / m.length
    beta = np.degrees(np.arccos(np.clip(rel @ axis / dist, -1, 1)))
    assert (beta < m.zone_deg + 1e-9).all()
    assert (dist < m.falloff_end).all()
    # toward the origin: displacement anti-parallel to (p - origin)
    cosang = np.einsum("ij,ij->i", d[moved], rel) / (np.linalg.norm(d[moved], axis=1) * dist)
    assert np.allclose(cosang, -1.0)


def test_axis_point_at_falloff_start_moves_c_times_length():
    origin, insertion = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.04, 0.0])
    probe = np.array([[0.0, 0.04, 0.0], [0.0, 0.02, 0.0], [0.0, 0.09, 0.0], [0.05, 0.0, 0.0]])
    f = muscle_field(probe, origin, insertion, 30.0, 0.04, 0.08)
    assert np.allclose(0.3 * f[0], [0.0, -0.3 * 0.04, 0.0])
    assert 0 < np.linalg.norm(f[1]) < 0.04  # inside Rs: partial
    assert np.allclose(f[2], 0) and np.allclose(f[3], 0)  # past Rf, outside the zone


def test_displacement_is_linear_in_contraction(synth):
    for name in ("zygomatic_major_l", "orbicularis_oris", "orbicularis_oculi_r", "corrugator_r"):
        d1 = fc.deform(synth, state(**{name: 0.1})) - synth.rest
        d2 = fc.deform(synth, state(**{name: 0.2})) - synth.rest
        assert np.abs(d1).max() > 0
        np.testing.assert_allclose(d2, 2 * d1, atol=1e-15)
    # and additive across muscles (computed from rest, order-independent)
    a = fc.deform(synth, state(risorius_l=0.2)) - synth.rest
    b = fc.deform(synth, state(mentalis_r=0.25)) - synth.rest
    ab = fc.deform(synth, state(risorius_l=0.2, mentalis_r=0.25)) - synth.rest
    np.testing.assert_allclose(ab, a + b, atol=1e-15)


def test_basis_equals_formula_every_frame(synth):
    rng = np.random.default_rng(3)
    for _ in range(5):
        r = rng.uniform(fc.LO, fc.HI)
        np.testing.assert_allclose(fc.deform(synth, r), fc.deform_direct(synth, r), atol=1e-13)


def test_mirror_property_on_symmetric_face(synth):
    mm = mirror_map(synth.rest)
    assert mm is not None
    flip = np.array([-1.0, 1.0, 1.0])
    rng = np.random.default_rng(7)
    for _ in range(8):
        r = rng.uniform(fc.LO, fc.HI)
        p = fc.deform(synth, r)
        q = fc.deform(synth, fc.mirror(r))
        np.testing.assert_allclose(q, (p * flip)[mm], atol=1e-12)


def test_rotations_keep_fully_weighted_vertices_rigid(synth):
    rig = synth.rig
    cases = [("jaw_open", 0.8, rig.jaw.hinge.weights), ("head_yaw", 60.0, rig.head.weights),
             ("head_pitch", 40.0, rig.head.weights), ("eye_pitch_l", 30.0, rig.eyes["l"].weights)]
    for name, v, w in cases:
        full = np.flatnonzero(w >= 1.0)
        assert len(full) > 10
        p = fc.deform(synth, state(**{name: v}))
        a, b = synth.rest[full], p[full]
        i, j = np.triu_indices(min(len(full), 60), 1)
        np.testing.assert_allclose(np.linalg.norm(b[i] - b[j], axis=1), np.linalg.norm(a[i] - a[j], axis=1),
                                   atol=1e-12)
        assert np.abs(b - a).max() > 1e-4, name


def test_directions_of_rigid_parts(synth):
    lm = synth.landmarks
    chin = lm["2.1"]
    p = fc.deform(synth, state(jaw_open=1.0))
    assert p[chin, 1] < synth.rest[chin, 1] - 0.005  # jaw opens downward
    eye = synth.rig.eyes["l"]
    pupil = lm["3.5"]
    up = fc.deform(synth, state(eye_pitch_l=30.0))
    assert up[pupil, 1] > synth.rest[pupil, 1] + 0.003  # + pitch looks up
    left = fc.deform(synth, state(eye_yaw_l=30.0))
    assert left[pupil, 0] > synth.rest[pupil, 0] + 0.003  # + yaw looks to the subject's left
    assert np.allclose(np.linalg.norm(left[eye.weights > 0] - eye.centre, axis=1),
                       np.linalg.norm(synth.rest[eye.weights > 0] - eye.centre, axis=1))
    nod = fc.deform(synth, state(head_pitch=30.0))
    nose = lm["9.3"]
    assert nod[nose, 1] < synth.rest[nose, 1] - 0.01  # + pitch nods down
    turn = fc.deform(synth, state(head_yaw=30.0))
    assert turn[nose, 0] > synth.rest[nose, 0] + 0.01  # + yaw turns to the subject's left


def test_no_nan_for_any_finite_input(synth):
    rng = np.random.default_rng(11)
    for scale in (1.0, 10.0, 1e6):
        r = rng.normal(size=39) * scale * np.maximum(np.abs(fc.HI), 1)
        p = fc.deform(synth, r)
        assert np.isfinite(p).all()
    np.testing.assert_array_equal(fc.deform(synth, np.full(39, 1e300)), fc.deform(synth, fc.HI))
    with pytest.raises(fc.ControlError):
        fc.deform(synth, np.full(39, np.nan))


def test_sphincter_pulls_toward_centre_and_puckers():
    pts = np.array([[0.01, 0.0, 0.0], [0.0, -0.005, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 0.0]])
    d = sphincter_field(pts, np.zeros(3), np.eye(3), np.array([0.03, 0.02]), 0.02, 0.3, 0.01)
    assert d[0, 0] < 0 and d[1, 1] > 0  # toward the centre
    assert d[0, 2] > 0 and d[3, 2] == pytest.approx(0.01)  # forward push, full at the centre
    assert np.allclose(d[2], 0)  # outside the ellipse


def test_rotate_matches_rodrigues_and_preserves_distance():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 3))
    pivot, axis = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.0, 1.0])
    q = rotate(pts, pivot, axis, np.pi / 2)
    v = pts - pivot
    np.testing.assert_allclose(q - pivot, np.stack([-v[:, 1], v[:, 0], v[:, 2]], 1), atol=1e-12)
    ang = rng.uniform(-3, 3, size=20)
    q2 = rotate(pts, pivot, np.array([1.0, 2.0, 3.0]) / np.sqrt(14), ang)
    np.testing.assert_allclose(np.linalg.norm(q2 - pivot, axis=1), np.linalg.norm(v, axis=1))


def test_vertex_normals_point_outward(synth):
    n = fc.vertex_normals(synth.rest, synth.faces)
    skin = synth.part_mask("skin")
    assert np.allclose(np.linalg.norm(n[skin], axis=1), 1.0)
    assert (np.einsum("ij,ij->i", n[skin], synth.rest[skin]) > 0).all()


def test_linear_index_covers_muscles_and_sphincters():
    names = [fc.NAMES[i] for i in LINEAR_INDEX]
    assert names == list(fc.MUSCLE_NAMES) + ["orbicularis_oris", "orbicularis_oculi_l", "orbicularis_oculi_r"]


def test_falloff_and_angle_values_follow_spec_formula():
    """SPEC section 2 by value: R = cos((1 - D/Rs) pi/2) inside Rs, cos((D - Rs)/(Rf - Rs) pi/2) to Rf,
    A = cos(beta / zone * pi/2)."""
    origin, insertion = np.zeros(3), np.array([0.0, 0.04, 0.0])
    L, rs, rf, zone = 0.04, 0.04, 0.08, 30.0
    beta = np.radians(zone / 2)
    probe = np.array([[0.0, rs / 2, 0.0], [0.0, rs + (rf - rs) / 2, 0.0],
                      [rs * np.sin(beta), rs * np.cos(beta), 0.0], [0.0, rs * 0.25, 0.0]])
    f = np.linalg.norm(muscle_field(probe, origin, insertion, zone, rs, rf), axis=1)
    assert f[0] == pytest.approx(L * np.cos(np.pi / 4), rel=1e-12)
    assert f[1] == pytest.approx(L * np.cos(np.pi / 4), rel=1e-12)
    assert f[2] == pytest.approx(L * np.cos(np.pi / 4), rel=1e-12)
    assert f[3] == pytest.approx(L * np.cos(0.75 * np.pi / 2), rel=1e-12)


def test_head_and_eye_rotation_orders(synth):
    """Head: R = R_y(yaw) R_x(pitch) R_z(roll) about FDP 7.1; eyes: pitch, then yaw (SPEC section 2)."""
    from facecore.kinematics import rotation_matrices as rotation_matrix

    hd = synth.rig.head
    full = np.flatnonzero(hd.weights == 1.0)
    pitch, yaw, roll = 30.0, 40.0, 20.0
    p = fc.deform(synth, state(head_pitch=pitch, head_yaw=yaw, head_roll=roll))
    rx, ry, rz = (rotation_matrix(hd.frame[:, k], np.radians(a)) for k, a in ((0, pitch), (1, yaw), (2, roll)))
    want = (synth.rest[full] - hd.pivot) @ (ry @ rx @ rz).T + hd.pivot
    np.testing.assert_allclose(p[full], want, atol=1e-12)
    wrong = (synth.rest[full] - hd.pivot) @ (rz @ rx @ ry).T + hd.pivot
    assert np.abs(p[full] - wrong).max() > 1e-3
    eye = synth.rig.eyes["l"]
    idx = np.flatnonzero(eye.weights == 1.0)
    q = fc.deform(synth, state(eye_pitch_l=25.0, eye_yaw_l=35.0))
    m = rotation_matrix(eye.yaw_axis, np.radians(35.0)) @ rotation_matrix(eye.pitch_axis, np.radians(25.0))
    np.testing.assert_allclose(q[idx], (synth.rest[idx] - eye.centre) @ m.T + eye.centre, atol=1e-12)
