"""The renderer's CPU passes (app/render/cpu_passes.py, what the studio runs on a software rasteriser) write
what the shader passes write: the same positions, normals, creases and wrinkle amplitudes into the same
buffers, and so the same picture, on the built-in head, its interactive proxy, the synthetic face and
ICT-FaceKit's head (a face drawn through the gather path, with UVs and materials)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render.camera import Camera
from app.render.context import headless_context
from app.render.cpu_passes import RingNormals, position_pairs, software_renderer
from app.render.renderer import FaceRenderer
from app.render.topology import fan_lists

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def ctx():
    return headless_context()


def _states() -> list[np.ndarray]:
    rng = np.random.default_rng(5)
    smile = fc.zeros()
    smile[fc.INDEX["zygomatic_major_l"]] = fc.HI[fc.INDEX["zygomatic_major_l"]]
    smile[fc.INDEX["zygomatic_major_r"]] = fc.HI[fc.INDEX["zygomatic_major_r"]]
    return [fc.zeros(), smile, rng.uniform(fc.LO, fc.HI), rng.uniform(fc.LO - fc.SPAN, fc.HI + fc.SPAN)]


def _faces(request) -> fc.Face:
    if request.param == "ict":
        return request.getfixturevalue("ict_face")
    if request.param == "synthetic":
        return fc.synthetic_face()
    from facecore.head import default_face

    face = default_face()
    if request.param == "proxy":
        from facecore.lod import proxy_for

        return proxy_for(face).face
    return face


@pytest.fixture(scope="module", params=["builtin", "proxy", "synthetic", "ict"])
def pair(request, ctx):
    face = _faces(request)
    fp64 = request.param != "proxy"  # the studio draws its proxy without fp64
    gpu, cpu = FaceRenderer(ctx, face, fp64=fp64), FaceRenderer(ctx, face, fp64=fp64)
    cpu.passes = "cpu"
    yield gpu, cpu
    gpu.release()
    cpu.release()


def _buffer(buf, n: int, width: int) -> np.ndarray:
    return np.frombuffer(buf.read(size=n * width * 4), dtype=np.float32).reshape(n, width)


def test_the_cpu_passes_write_what_the_shader_passes_write(pair):
    gpu, cpu = pair
    n, h = gpu.n_vertices, gpu.face.height
    for r in _states():
        gpu.update(r)
        cpu.update(r)
        want = fc.deform(gpu.face, r)
        # positions: the CPU's are facecore's own to float pair rounding; the shader's within its tolerance
        assert np.abs(cpu.positions() - want).max() <= 1e-12 * max(h, 1.0)
        assert np.abs(cpu.positions() - gpu.positions()).max() <= 1e-5 * h
        ng, nc = _buffer(gpu.normal_buffer, n, 4), _buffer(cpu.normal_buffer, n, 4)
        # A vertex whose triangles cancel (a fin: one triangle and its reverse, as the proxy's
        # simplification leaves a few) has no normal on the CPU and rounding noise for one on the GPU.
        lit_g, lit_c = np.linalg.norm(ng[:, :3], axis=1) > 0, np.linalg.norm(nc[:, :3], axis=1) > 0
        assert not (lit_c & ~lit_g).any() and (lit_g & ~lit_c).mean() < 0.005
        lit = lit_c
        # The GPU's normals come from float32 edges: sub-millimetre triangles (the eyes' and teeth's)
        # turn by up to a few thousandths; elsewhere the two agree to 1e-4.
        d = np.linalg.norm(ng[lit, :3] - nc[lit, :3], axis=1)
        assert np.quantile(d, 0.99) <= 1e-4 and d.max() <= 2e-2, (np.quantile(d, 0.99), d.max())
        crease = np.abs(ng[lit, 3] - nc[lit, 3])
        assert np.quantile(crease, 0.99) <= 1e-4 and crease.max() <= 2e-2, (np.quantile(crease, 0.99), crease.max())
        np.testing.assert_allclose(_buffer(cpu.wrinkle_buffer, n, 4), _buffer(gpu.wrinkle_buffer, n, 4),
                                   atol=1e-6)


def test_the_cpu_passes_draw_the_same_picture(pair):
    gpu, cpu = pair
    r = _states()[1]
    cam = Camera.framed(gpu.face, "front", 1.0)
    images = []
    for fr in (gpu, cpu):
        fr.update(r)
        fr.draw(cam, (256, 256))
        images.append(fr.read_image().astype(np.int16))
    diff = np.abs(images[0] - images[1])
    assert images[0].std() > 10  # a face was drawn, not a flat backdrop
    # Equal to a level or two of 255 but for a handful of pixels, at vertices whose triangles cancel (the
    # proxy's fins; see above): rounding noise decides their normal on the GPU.
    assert (diff > 2).mean() < 2e-4, (diff > 2).mean()


def test_ring_normals_follow_the_normal_pass_definition():
    """On a tetrahedron-like fan and a mesh with a hole, the fans' normal is the area-weighted normal of
    facecore.deform.vertex_normals and the crease measure is 0 on a plane, positive in a dent."""
    # a square grid bent into a trough along x: the middle row is a crease (concave up, normal +z)
    nx, ny = 7, 5
    xs, ys = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float), indexing="ij")
    flat = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    quads = [(i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1)
             for i in range(nx - 1) for j in range(ny - 1)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    rn = RingNormals.of(*fan_lists(faces, len(flat)))
    out = rn(flat)
    np.testing.assert_allclose(out[:, :3], fc.vertex_normals(flat, faces), atol=1e-6)
    assert np.abs(out[:, 3]).max() < 1e-6  # a plane has no crease
    trough = flat.copy()
    trough[:, 2] = 0.3 * (trough[:, 0] - 3.0) ** 2  # a valley along y, lowest at x = 3
    out = rn(trough)
    np.testing.assert_allclose(out[:, :3], fc.vertex_normals(trough, faces), atol=1e-6)
    middle = np.flatnonzero((trough[:, 0] == 3.0) & (trough[:, 1] > 0) & (trough[:, 1] < ny - 1))
    assert (out[middle, 3] > 0.05).all()  # concave: positive


def test_position_pairs_carry_float64_precision():
    p = np.random.default_rng(1).normal(0.0, 0.1, (100, 3)) + 0.123456789012345
    pairs = position_pairs(p)
    back = pairs[:, 0].astype(np.float64) + pairs[:, 1].astype(np.float64)
    assert np.abs(back - p).max() < 1e-13


@pytest.mark.parametrize(("name", "software"), [
    ("llvmpipe (LLVM 15.0.6, 256 bits)", True), ("softpipe", True), ("Google SwiftShader", True),
    ("Software Rasterizer", True), ("NVIDIA GeForce RTX 4090/PCIe/SSE2", False),
    ("AMD Radeon Pro W6800 (radeonsi, navi21, LLVM 15.0.7, DRM 3.49)", False), ("Apple M2", False)])
def test_software_renderers_are_recognised(name, software):
    assert software_renderer(name) is software


def test_an_unknown_pass_mode_is_refused_and_a_change_deforms_again(ctx):
    face = fc.synthetic_face(n_lat=8, n_lon=12)
    fr = FaceRenderer(ctx, face)
    try:
        with pytest.raises(ValueError, match="passes"):
            fr.passes = "magic"
        assert fr.passes == "gpu"
        r = np.random.default_rng(2).uniform(fc.LO, fc.HI)
        fr.update(r)
        fr.ensure_deformed()
        rev = fr.revision
        fr.passes = "cpu"
        assert fr.ensure_deformed() and fr.revision == rev + 1  # the same state, deformed again on the CPU
        np.testing.assert_allclose(fr.positions(), fc.deform(face, r), atol=1e-12)
    finally:
        fr.release()


def test_mien_passes_forces_the_choice(monkeypatch):
    from app.render import cpu_passes
    from app.render.cpu_passes import auto_passes

    monkeypatch.setattr(cpu_passes, "_kernel", lambda: object())  # as if numba were there (MIEN_NO_JIT unset)
    monkeypatch.delenv("MIEN_PASSES", raising=False)
    assert auto_passes("NVIDIA GeForce RTX 4090/PCIe/SSE2") == "gpu"
    assert auto_passes("llvmpipe (LLVM 15.0.6, 256 bits)") == "cpu"
    monkeypatch.setenv("MIEN_PASSES", "gpu")
    assert auto_passes("llvmpipe (LLVM 15.0.6, 256 bits)") == "gpu"
    monkeypatch.setenv("MIEN_PASSES", "CPU")
    assert auto_passes("NVIDIA GeForce RTX 4090/PCIe/SSE2") == "cpu"
    monkeypatch.delenv("MIEN_PASSES")
    monkeypatch.setattr(cpu_passes, "_kernel", lambda: None)  # no numba: the numpy normals are no faster
    assert auto_passes("llvmpipe (LLVM 15.0.6, 256 bits)") == "gpu"


@pytest.mark.skipif(__import__("app.render.cpu_passes", fromlist=["_walks"])._walks() is None,
                    reason="the compiled walks are not here")
def test_walking_only_the_fans_around_what_moved_gives_the_whole_walk_bit_for_bit():
    """RingNormals.update (what the renderer's CPU passes run during a gesture) against the whole walk,
    over a smile, a jaw and a blink on the built-in head's proxy: every row equal, and far fewer walked."""
    from app.render.partial import changed_vertices
    from facecore.head import default_face
    from facecore.lod import proxy_for

    face = proxy_for(default_face()).face
    rn = RingNormals.of(*fan_lists(face.faces, face.n_vertices))
    r = fc.zeros()
    prev_p = face.rest
    prev = rn(prev_p)
    for name, value in (("zygomatic_major_l", 0.2), ("zygomatic_major_l", 0.3), ("jaw_open", 10.0),
                        ("eyelid_r", 0.8)):
        r = r.copy()
        r[fc.INDEX[name]] = value
        p = fc.deform(face, r)
        moved = changed_vertices(position_pairs(prev_p), position_pairs(p))
        assert moved is not None and 0 < moved.mean() < 0.5
        got = rn.update(p, prev, moved, face.faces)
        want = rn(p)
        assert np.array_equal(got, want), name
        assert not np.array_equal(got, prev)  # something did change
        prev_p, prev = p, got
