"""facecore.compiled: the whole-mesh forward model on numba loops must be the numpy path's model, on every
kind of stage the chain has (the framed head and eyes, the jaw's rotation with its shifts, the tongue riding
the jaw, bands wide and narrow) and on faces it was not tuned on."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import facecore as fc
from facecore import compiled, kinematics
from facecore.deform import LINEAR_INDEX, evaluate

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not importable here")


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.uniform(fc.LO, fc.HI, size=(n, fc.N_CONTROLS))
    r[0], r[1] = fc.HI, fc.LO
    r[2] = 0.0
    r[2, fc.INDEX["head_yaw"]] = 1e-9  # a vanishing angle: the series and libm agree there too
    r[3] = 0.0
    r[3, [fc.INDEX["jaw_open"], fc.INDEX["tongue_raise"]]] = 1.0  # the tongue rides the open jaw
    return r


@pytest.fixture(scope="module")
def face(synth_or_head: fc.Face) -> fc.Face:
    return synth_or_head


def test_the_compiled_frame_is_the_numpy_frame(face: fc.Face) -> None:
    states = _states(7, seed=11)
    want = evaluate(face.model, states, jit=False)
    got = evaluate(face.model, states, jit=True)
    assert got.shape == want.shape == (7, face.n_vertices, 3)
    assert got.flags.c_contiguous
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    for r, w in zip(states, want, strict=True):  # one state at a time takes the same loops
        np.testing.assert_allclose(fc.deform(face, r), w, rtol=0, atol=1e-12)
    # the rest pose comes back bit for bit, and so does every vertex no part moves
    assert np.array_equal(evaluate(face.model, np.zeros(fc.N_CONTROLS), jit=True), face.rest)
    pre = face.rest + (face.basis @ states[0][LINEAR_INDEX]).reshape(-1, 3)
    out = kinematics.apply(face.chain, pre, states[:1], jit=True)[0]
    still = ~np.any([face.chain.moved_by(int(c)) for c in range(fc.N_CONTROLS)], axis=0)
    assert np.array_equal(out[still], pre[still])


def test_float32_positions_are_the_float64_ones_rounded(face: fc.Face) -> None:
    """``dtype=np.float32``: the loops run in float32 (batches for datasets and export), a few float32
    roundings of the float64 frame; the numpy path rounds its float64 result; any other dtype is refused."""
    states = _states(7, seed=21)
    want = evaluate(face.model, states, jit=False)
    got = fc.deform(face, states, dtype=np.float32)
    assert got.dtype == np.float32 and got.shape == want.shape and got.flags.c_contiguous
    ulp = float(np.abs(face.rest).max()) * float(np.finfo(np.float32).eps)  # a float32 step at the head's size
    err = np.abs(got.astype(np.float64) - want).max()
    assert 0.0 < err < 8.0 * ulp, (err, ulp)
    assert fc.deform(face, states[4], dtype=np.float32).tolist() == got[4].tolist()  # one state alike
    slow = evaluate(face.model, states[:2], jit=False, dtype=np.float32)
    assert slow.dtype == np.float32 and np.array_equal(slow, want[:2].astype(np.float32))
    assert np.array_equal(fc.deform(face, fc.zeros(), dtype=np.float32), face.rest.astype(np.float32))
    with pytest.raises(ValueError, match="float64 or float32"):
        fc.deform(face, states, dtype=np.float16)


def test_the_compiled_chain_is_the_numpy_chain_on_a_wide_band_and_without_frames(synth: fc.Face) -> None:
    """A neck band over most of the mesh (the numpy path's in-place case) and a stage whose axes share no
    frame (general Rodrigues per motion) agree too."""
    w = np.clip(synth.rest[:, 1] * 4.0 + 0.5, 0.0, 1.0) * 0.999 + 0.0005
    head = next(st for st in synth.chain.stages if st.name == "head")
    tilted = tuple(kinematics.Motion(m.control, m.kind, m.unit, m.pivot + 0.01 * k, m.axis)
                   for k, m in enumerate(head.motions))  # three pivots: no shared frame
    for motions in (head.motions, tilted):
        stage = kinematics.make_stage("head", motions, w)
        assert (stage.frame is None) == (motions is tilted)
        chain = kinematics.Chain(synth.n_vertices, (stage,))
        r = _states(4, seed=12)
        np.testing.assert_allclose(kinematics.apply(chain, synth.rest, r, jit=True),
                                   kinematics.apply(chain, synth.rest, r, jit=False), rtol=0, atol=1e-12)


def test_a_face_the_loops_never_saw_agrees(synth: fc.Face) -> None:
    """Another mesh resolution: another vertex count, other bands, other weights."""
    other = fc.synthetic_face(n_lat=48, n_lon=72)
    r = _states(4, seed=13)
    np.testing.assert_allclose(evaluate(other.model, r, jit=True),
                               evaluate(other.model, r, jit=False), rtol=0, atol=1e-12)


def test_threads_evaluate_at_once_without_sharing_work_arrays(face: fc.Face) -> None:
    from concurrent.futures import ThreadPoolExecutor

    states = _states(8, seed=14)
    want = evaluate(face.model, states, jit=False)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda r: fc.deform(face, r), states))
    np.testing.assert_allclose(np.stack(got), want, rtol=0, atol=1e-12)


def test_mien_no_jit_turns_the_loops_off() -> None:
    code = "from facecore import compiled; print(compiled.available())"
    env = dict(os.environ, MIEN_NO_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _feature_chain(face: fc.Face) -> tuple[kinematics.Chain, np.ndarray]:
    """The chain on the face's feature points (what the solvers evaluate), with their rest positions; on a
    face with a tongue, a few tongue vertices join them (the tongue rides the jaw)."""
    idx = sorted(set(face.landmarks.values()))
    tongue = next((st for st in face.chain.stages if st.rides_jaw), None)
    if tongue is not None:
        idx = sorted(set(idx) | set(np.concatenate([tongue.full, tongue.part])[:8].tolist()))
    vertices = np.array(idx, dtype=np.int64)
    return face.chain.subset(vertices), vertices


def test_the_compiled_point_chain_and_jacobian_are_the_numpy_ones(face: fc.Face) -> None:
    """The solvers' few points (positions, dp/dq and dp/dr through every rigid part) on the compiled loops
    are the numpy evaluation's, the tongue's ride on the jaw included."""
    chain, vertices = _feature_chain(face)
    for r in _states(8, seed=15):
        q = face.rest[vertices] + (face.basis @ r[LINEAR_INDEX]).reshape(-1, 3)[vertices]
        np.testing.assert_allclose(kinematics.apply(chain, q, r[None], jit=True),
                                   kinematics.apply(chain, q, r[None], jit=False), rtol=0, atol=1e-12)
        got, want = kinematics.jacobian(chain, q, r, jit=True), kinematics.jacobian(chain, q, r, jit=False)
        for g, w, what in zip(got, want, ("p", "dp/dq", "dp/dr"), strict=True):
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-9, err_msg=what)
        assert np.any(got[2] != 0.0)


def test_the_compiled_box_qp_takes_the_numpy_steps() -> None:
    from facecore.solve.qp import box_qp

    rng = np.random.default_rng(16)
    for _ in range(60):
        n = int(rng.integers(3, 53))
        a = rng.normal(size=(n + 10, n))
        h = a.T @ a + np.eye(n) * 10.0 ** rng.uniform(-6, 0)
        g = rng.normal(size=n) * 10.0 ** rng.uniform(-1, 2)
        lo, hi = -rng.uniform(0, 1, n), rng.uniform(0, 1, n)
        held = rng.random(n) < 0.1
        hi[held] = lo[held]
        x0 = rng.uniform(-1, 1, n)
        (xa, sa), (xb, sb) = box_qp(h, g, lo, hi, x0, jit=False), box_qp(h, g, lo, hi, x0, jit=True)
        assert sa == sb
        np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-9)
        assert np.all(xb >= lo) and np.all(xb <= hi)


def test_the_qp_kernel_falls_back_to_lu_where_cholesky_fails() -> None:
    from facecore.solve._qp_kernel import _solve_cholesky, _solve_lu

    m = np.array([[1.0, 2.0], [2.0, 1.0]])  # symmetric, indefinite
    b = np.array([1.0, -1.0])
    assert not _solve_cholesky(m.copy(), b.copy())
    x = b.copy()
    assert _solve_lu(m.copy(), x)
    np.testing.assert_allclose(x, np.linalg.solve(m, b), rtol=0, atol=1e-14)
    assert not _solve_lu(np.zeros((2, 2)), b.copy())  # singular: reported, not divided by zero
    spd = np.array([[4.0, 1.0], [1.0, 3.0]])
    x = b.copy()
    assert _solve_cholesky(spd.copy(), x)
    np.testing.assert_allclose(x, np.linalg.solve(spd, b), rtol=0, atol=1e-14)


def test_the_compiled_paths_refuse_what_numpy_refuses() -> None:
    """A singular QP raises as numpy's solve does, and wrong shapes raise instead of reading past arrays."""
    from facecore.solve.qp import box_qp

    z, one = np.zeros(2), np.ones(2)
    for jit in (False, True):
        with pytest.raises(np.linalg.LinAlgError):
            box_qp(np.zeros((2, 2)), one, -one, one, z, jit=jit)
        with pytest.raises(ValueError):
            box_qp(np.eye(3), one, -one, one, z, jit=jit)
    synth = fc.synthetic_face(n_lat=12, n_lon=16)
    sub = synth.chain.subset(np.array(sorted(synth.landmarks.values())))
    with pytest.raises(ValueError):
        kinematics.jacobian(sub, np.zeros((sub.n - 2, 3)), np.zeros(fc.N_CONTROLS), jit=True)
    empty = synth.chain.subset(np.zeros(0, dtype=np.int64))
    p, a, j = kinematics.jacobian(empty, np.zeros((0, 3)), np.zeros(fc.N_CONTROLS), jit=True)
    assert p.shape == (0, 3) and a.shape == (0, 3, 3) and j.shape == (0, 3, fc.N_CONTROLS)


def test_a_hinge_past_90_degrees_runs_on_numpy_alike(synth: fc.Face) -> None:
    """The band's series sines hold to 90 degrees; a rig whose jaw opens further takes the numpy path
    (compiled.fits), so the frame is still right."""
    jaw = next(st for st in synth.chain.stages if st.name == "jaw")
    wide = tuple(kinematics.Motion(m.control, m.kind, 2.2 if m.kind == "rotate" else m.unit, m.pivot,
                                   m.axis) for m in jaw.motions)  # 2.2 rad (126 degrees) at jaw_open 1
    w = synth.chain.weights(jaw)
    chain = kinematics.Chain(synth.n_vertices, (kinematics.make_stage("jaw", wide, w),))
    assert compiled.fits(synth.chain) and not compiled.fits(chain)
    r = np.zeros((1, fc.N_CONTROLS))
    r[0, fc.INDEX["jaw_open"]] = 1.0
    np.testing.assert_array_equal(kinematics.apply(chain, synth.rest, r),
                                  kinematics.apply(chain, synth.rest, r, jit=False))
