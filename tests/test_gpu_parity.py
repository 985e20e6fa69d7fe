"""The GPU deformation equals facecore.deform (SPEC.md section 2): positions within 1e-5 of the head's
height and normals within 1e-3, for random states over all 39 controls, in range, at the range ends and
out of range (the shader clamps exactly as facecore does), on the built-in head, the synthetic face and
ICT-FaceKit's head; the skin's secondary motion (facecore.bulges) included, and left out exactly when the
rig turns it off. Runs headless through EGL (llvmpipe in CI)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render.context import headless_context
from app.render.renderer import FaceRenderer
from facecore.bulges import BULGES, with_secondary

pytestmark = pytest.mark.gl

POS_TOL = 1e-5  # of the head's height
NORMAL_TOL = 1e-3


def builtin_or_synthetic() -> fc.Face:
    """The built-in head (an import failure in the head layer must fail this test, not fall back)."""
    from facecore.head import default_face

    return default_face()


@pytest.fixture(scope="module")
def ctx():
    return headless_context()


@pytest.fixture(scope="module", params=["builtin", "synthetic", "ict"])
def renderer(request, ctx):
    if request.param == "ict":
        face = request.getfixturevalue("ict_face")
    else:
        face = builtin_or_synthetic() if request.param == "builtin" else fc.synthetic_face()
    fr = FaceRenderer(ctx, face)
    yield fr
    fr.release()


def states(seed: int = 7) -> list[tuple[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo, hi, span = fc.LO, fc.HI, fc.SPAN
    out: list[tuple[str, np.ndarray]] = [("rest", fc.zeros()), ("all lo", lo.copy()), ("all hi", hi.copy())]
    alt = np.where(np.arange(39) % 2 == 0, lo, hi)
    out += [("alternating ends", alt), ("alternating ends, flipped", lo + hi - alt)]
    for k in range(4):
        out.append((f"random in range {k}", rng.uniform(lo, hi)))
    for k in range(3):
        # Beyond the ends by up to a whole span on either side: clamping decides the result.
        out.append((f"random out of range {k}", rng.uniform(lo - span, hi + span)))
    out.append(("far out of range", np.where(rng.random(39) < 0.5, lo - 10 * span, hi + 10 * span)))
    # Each control group alone at its upper end (isolates a wrong step or order).
    for group in fc.GROUPS:
        r = fc.zeros()
        idx = [c.index for c in fc.CONTROLS if c.group == group]
        r[idx] = hi[idx]
        out.append((f"{group} at hi", r))
    # The rigid parts together at their lower ends, which turn the other way.
    r = fc.zeros()
    idx = [c.index for c in fc.CONTROLS if c.group in ("FJ", "FH", "FE")]
    r[idx] = lo[idx]
    out.append(("rigid at lo", r))
    # Every control that drives the skin's secondary motion at its upper end, and one side alone.
    drivers = sorted({n for b in BULGES for n, _ in b.drive})
    r = fc.zeros()
    r[[fc.INDEX[n] for n in drivers]] = hi[[fc.INDEX[n] for n in drivers]]
    out.append(("secondary drivers at hi", r))
    r = fc.zeros()
    r[[fc.INDEX[n] for n in drivers if n.endswith("_l")]] = 0.2
    out.append(("secondary drivers, left", r))
    return out


@pytest.mark.parametrize("label,r", states(), ids=[s[0] for s in states()])
def test_positions_and_normals_match_cpu_reference(renderer: FaceRenderer, label: str, r: np.ndarray):
    face = renderer.face
    renderer.update(r)
    got = renderer.positions()
    want = fc.deform(face, r)
    err = np.abs(got - want).max(axis=1)
    worst = int(np.argmax(err))
    assert err[worst] <= POS_TOL * face.height, (
        f"{label}: vertex {worst} off by {err[worst]:.3g} m = {err[worst] / face.height:.3g} of the height")

    n_got = renderer.normals()
    n_want = fc.vertex_normals(want, face.faces)
    nerr = np.abs(n_got - n_want).max(axis=1)
    worst = int(np.argmax(nerr))
    assert nerr[worst] <= NORMAL_TOL, f"{label}: normal of vertex {worst} off by {nerr[worst]:.3g}"


def test_the_deformation_actually_moves_the_face(renderer: FaceRenderer):
    """Guards against a parity test that passes because both sides do nothing (e.g. transform feedback
    writing zeros, or a state that never reaches the shader)."""
    face = renderer.face
    renderer.update(fc.HI)
    moved = np.linalg.norm(renderer.positions() - face.rest, axis=1)
    assert moved.max() > 0.01 * face.height
    assert np.count_nonzero(moved > 1e-4 * face.height) > face.n_vertices // 20


def test_secondary_motion_off_is_the_muscles_alone_on_the_gpu(renderer: FaceRenderer, ctx):
    """A rig with the secondary motion off (gain 0) packs no secondary regions, and the GPU then draws
    what the CPU draws without it; on, it moves the face visibly more (the parity above covers it)."""
    face = renderer.face
    off = with_secondary(face, 0.0)
    fr = FaceRenderer(ctx, off)
    try:
        assert not fr.packed.attributes["in_bulge_ids"].any()
        r = states()[-2][1]
        fr.update(r)
        want = fc.deform(off, r)
        assert np.abs(fr.positions() - want).max() <= POS_TOL * face.height
        if renderer.packed.attributes["in_bulge_ids"].any():
            renderer.update(r)
            assert np.abs(renderer.positions() - fr.positions()).max() > 1e-3 * face.height
    finally:
        fr.release()


def test_out_of_range_equals_its_clamped_state(renderer: FaceRenderer):
    rng = np.random.default_rng(3)
    r = rng.uniform(fc.LO - fc.SPAN, fc.HI + fc.SPAN)
    renderer.update(r)
    a = renderer.positions()
    renderer.update(fc.clamp(r))
    b = renderer.positions()
    np.testing.assert_array_equal(a, b)


def test_non_finite_state_is_a_control_error(renderer: FaceRenderer):
    r = fc.zeros()
    r[fc.INDEX["jaw_open"]] = np.nan
    with pytest.raises(fc.ControlError):
        renderer.update(r)


def test_float_only_fallback_stays_within_the_position_tolerance(ctx):
    """Contexts without GL 4.0 get the float32 shader and the texture-based normal pass: positions still
    meet the tolerance; normals at the sharpest ridges (teeth) drift to a few 1e-3, which is what the fp64
    variant exists to fix."""
    face = builtin_or_synthetic()
    fr = FaceRenderer(ctx, face, fp64=False, ssbo=False)
    assert not fr.fp64 and not fr.ssbo
    try:
        for label, r in states()[:12]:
            fr.update(r)
            want = fc.deform(face, r)
            err = np.abs(fr.positions() - want).max()
            assert err <= POS_TOL * face.height, f"{label}: {err:.3g} m"
            nerr = np.abs(fr.normals() - fc.vertex_normals(want, face.faces)).max()
            assert nerr <= 1e-2, f"{label}: normals {nerr:.3g}"
    finally:
        fr.release()


def test_the_fp64_and_ssbo_variants_are_used_where_the_context_has_them(renderer: FaceRenderer, ctx):
    assert renderer.fp64 == (ctx.version_code >= 400)
    assert renderer.ssbo == (ctx.version_code >= 430)


def test_texture_and_storage_buffer_normal_passes_agree(ctx, renderer: FaceRenderer):
    """The two ways the normal pass reads neighbours (storage buffer on GL 4.3, textures before) give the
    same normals and creases bit for bit."""
    other = FaceRenderer(ctx, renderer.face, ssbo=not renderer.ssbo)
    try:
        r = np.random.default_rng(11).uniform(fc.LO, fc.HI)
        renderer.update(r)
        other.update(r)
        np.testing.assert_array_equal(renderer.positions(), other.positions())
        a = np.frombuffer(renderer.normal_buffer.read(size=renderer.n_vertices * 16), dtype=np.float32)
        b = np.frombuffer(other.normal_buffer.read(size=other.n_vertices * 16), dtype=np.float32)
        np.testing.assert_array_equal(a, b)
    finally:
        other.release()
