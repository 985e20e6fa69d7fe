"""facecore.kinematics: the one rigid chain (SPEC.md section 2 steps 3-7) that deform, the solvers, the LOD
proxy and the exporters evaluate. Held here to a plain reference written straight from the SPEC (one
Rodrigues rotation per vertex and motion, in order), on the synthetic face and the built-in head, for one
state and for batches, on the whole mesh and on subsets."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore import kinematics
from facecore.deform import LINEAR_INDEX


def _rodrigues(v: np.ndarray, axis: np.ndarray, ang: np.ndarray) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    return v * c + np.cross(k, v) * s + np.outer(v @ k, k) * (1.0 - c)


def reference_rigid(p: np.ndarray, rig: fc.Rig, r: np.ndarray) -> np.ndarray:
    """SPEC section 2 steps 3-7, vertex by vertex, nothing precomputed: the definition the chain must meet."""
    c = dict(zip(fc.NAMES, r, strict=True))
    p = p.copy()
    tongue_pivot = tongue_axis = None
    if rig.jaw is not None:
        h, w = rig.jaw.hinge, rig.jaw.hinge.weights
        ang = w * c["jaw_open"] * np.radians(h.angle_deg)
        p = h.pivot + _rodrigues(p - h.pivot, h.axis, ang)
        shift = (c["jaw_thrust"] * rig.jaw.thrust_axis + c["jaw_slide"] * rig.jaw.slide_axis) * rig.jaw.mouth_width
        p = p + w[:, None] * shift
        if rig.tongue is not None:
            a1 = np.array([c["jaw_open"] * np.radians(h.angle_deg)])
            tongue_pivot = h.pivot + _rodrigues((rig.tongue.pivot - h.pivot)[None], h.axis, a1)[0] + shift
            tongue_axis = _rodrigues(rig.tongue.axis[None], h.axis, a1)[0]
    for side, h in rig.eyelids.items():
        p = h.pivot + _rodrigues(p - h.pivot, h.axis, h.weights * c[f"eyelid_{side}"] * np.radians(h.angle_deg))
    for side, e in rig.eyes.items():
        p = e.centre + _rodrigues(p - e.centre, e.pitch_axis, e.weights * np.radians(c[f"eye_pitch_{side}"]))
        p = e.centre + _rodrigues(p - e.centre, e.yaw_axis, e.weights * np.radians(c[f"eye_yaw_{side}"]))
    if rig.tongue is not None:
        t = rig.tongue
        pv = t.pivot if tongue_pivot is None else tongue_pivot
        ax = t.axis if tongue_axis is None else tongue_axis
        p = pv + _rodrigues(p - pv, ax, t.weights * c["tongue_raise"] * np.radians(t.angle_deg))
    if rig.head is not None:
        hd = rig.head
        for col, name in ((2, "head_roll"), (0, "head_pitch"), (1, "head_yaw")):
            p = hd.pivot + _rodrigues(p - hd.pivot, hd.frame[:, col], hd.weights * np.radians(c[name]))
    return p


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.uniform(fc.LO, fc.HI, size=(n, fc.N_CONTROLS))
    r[0] = fc.HI
    if n > 1:
        r[1] = fc.LO
    return r


@pytest.fixture(scope="module")
def face(synth_or_head: fc.Face) -> fc.Face:
    return synth_or_head


def test_deform_meets_the_reference_for_one_state_and_for_a_batch(face: fc.Face) -> None:
    states = _states(5, seed=2)
    batch = fc.deform(face, states)
    assert batch.shape == (5, face.n_vertices, 3)
    for r, got in zip(states, batch, strict=True):
        pre = face.rest + (face.basis @ r[LINEAR_INDEX]).reshape(-1, 3)
        want = reference_rigid(pre, face.rig, r)
        np.testing.assert_allclose(fc.deform(face, r), want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # any batch shape: (2, 2, 39) -> (2, 2, V, 3)
    grid = fc.deform(face, states[:4].reshape(2, 2, -1))
    np.testing.assert_array_equal(grid.reshape(4, face.n_vertices, 3), batch[:4])


def test_a_subset_moves_exactly_like_the_same_vertices_of_the_mesh(face: fc.Face) -> None:
    rng = np.random.default_rng(4)
    idx = np.sort(rng.choice(face.n_vertices, 300, replace=False))
    sub = face.chain.subset(idx)
    states = _states(3, seed=5)
    pre = face.rest + np.stack([(face.basis @ r[LINEAR_INDEX]).reshape(-1, 3) for r in states])
    whole = kinematics.apply(face.chain, pre, states)
    part = kinematics.apply(sub, pre[:, idx], states)
    np.testing.assert_allclose(part, whole[:, idx], rtol=0, atol=1e-15)


def test_vertices_no_part_moves_are_bit_identical(face: fc.Face) -> None:
    """The glTF bake relies on it: a vertex outside every rigid part keeps its exact pre-rigid position."""
    r = _states(1, seed=6)[0]
    pre = face.rest + (face.basis @ r[LINEAR_INDEX]).reshape(-1, 3)
    out = kinematics.apply(face.chain, pre, r[None])[0]
    still = ~np.any([face.chain.moved_by(int(c)) for c in range(fc.N_CONTROLS)], axis=0)
    assert np.array_equal(out[still], pre[still])
    assert np.array_equal(fc.deform(face, np.zeros(fc.N_CONTROLS)), face.rest)


def test_jacobian_matches_finite_differences_and_apply(face: fc.Face) -> None:
    idx = np.array(sorted(face.landmarks.values()))
    sub = face.chain.subset(idx)
    r = fc.clamp(np.random.default_rng(7).uniform(fc.LO, fc.HI) * 0.5)
    q = face.rest[idx] + (face.basis @ r[LINEAR_INDEX]).reshape(-1, 3)[idx]
    p, a, jac = kinematics.jacobian(sub, q, r)
    # Equal to rounding (jacobian's promise): compiled, the chain composes each part's map and takes a
    # band's sines from a series, the Jacobian turns each point motion by motion with libm's.
    np.testing.assert_allclose(p, kinematics.apply(sub, q, r[None])[0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(kinematics.jacobian(sub, q, r, jit=False)[0],
                                  kinematics.apply(sub, q, r[None], jit=False)[0])
    for c in range(fc.N_CONTROLS):
        if c in LINEAR_INDEX:
            continue
        h = 1e-6 * fc.SPAN[c]
        rp, rm = r.copy(), r.copy()
        rp[c] += h
        rm[c] -= h
        fd = (kinematics.apply(sub, q, rp[None])[0] - kinematics.apply(sub, q, rm[None])[0]) / (2 * h)
        scale = max(float(np.abs(fd).max()), 1e-9)
        assert np.abs(fd - jac[:, :, c]).max() < 1e-5 * scale + 1e-12, fc.NAMES[c]
    # A = dp/dq: a small move of q moves p by A dq
    dq = np.random.default_rng(8).normal(size=q.shape) * 1e-7
    moved = kinematics.apply(sub, q + dq, r[None])[0]
    np.testing.assert_allclose(moved - p, np.einsum("nab,nb->na", a, dq), rtol=0, atol=1e-15)


def test_a_wide_blend_band_takes_the_in_place_path_and_agrees(synth: fc.Face) -> None:
    """A head whose neck band covers most of the mesh is processed in place; same numbers as the gather."""
    w = np.clip(synth.rest[:, 1] * 4.0 + 0.5, 0.0, 1.0) * 0.999 + 0.0005  # in (0, 1) nearly everywhere
    head = next(st for st in synth.chain.stages if st.name == "head")
    wide = kinematics.make_stage("head", head.motions, w)
    narrow = kinematics.make_stage("head", head.motions, np.where(np.arange(len(w)) % 5 < 3, 0.0, w))
    assert wide.dense is not None and narrow.dense is None
    r = np.zeros((1, fc.N_CONTROLS))
    r[0, fc.INDEX["head_yaw"]], r[0, fc.INDEX["head_pitch"]], r[0, fc.INDEX["head_roll"]] = 40.0, -20.0, 15.0
    for stage in (wide, narrow):
        chain = kinematics.Chain(synth.n_vertices, (stage,))
        got = kinematics.apply(chain, synth.rest, r)[0]
        rig = synth.rig
        sub_rig = fc.Rig(rig.n_vertices, {}, {}, None, {}, {}, None,
                         type(rig.head)(rig.head.pivot, rig.head.frame, chain.weights(stage)))
        np.testing.assert_allclose(got, reference_rigid(synth.rest, sub_rig, r[0]), rtol=0, atol=1e-12)


def test_rotation_helpers_are_right_handed_rodrigues() -> None:
    z = np.array([0.0, 0.0, 1.0])
    m = kinematics.rotation_matrices(z, np.pi / 2)
    np.testing.assert_allclose(m @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    pts = np.random.default_rng(9).normal(size=(20, 3))
    ang = np.linspace(-2.0, 2.0, 20)
    got = kinematics.rotate(pts, np.zeros(3), z, ang)
    want = np.einsum("nab,nb->na", kinematics.rotation_matrices(z, ang), pts)
    np.testing.assert_allclose(got, want, atol=1e-14)
