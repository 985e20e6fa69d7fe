"""FaceRenderer behaviour: deform only on change, draw into its own texture or a caller's framebuffer,
picking, overlays, wireframe, and pictures that show what they should (eyes, skin, background).

The renderer's numpy parts (materials, fans, overlay geometry) are tested without GL in
tests/test_render_parts.py."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.benchmarks.gpu import DeformInDraw
from app.render.camera import Camera
from app.render.context import NoGLContextError, headless_context
from app.render.image import render_image
from app.render.renderer import FaceRenderer

pytestmark = pytest.mark.gl

SIZE = (160, 160)


@pytest.fixture(scope="module")
def face():
    return fc.synthetic_face()


@pytest.fixture(scope="module")
def ctx():
    return headless_context()


@pytest.fixture(scope="module")
def fr(ctx, face):
    r = FaceRenderer(ctx, face)
    yield r
    r.release()


def pupil(face: fc.Face, side: str) -> np.ndarray:
    e = face.rig.eyes[side]
    pts = face.rest[face.labels == fc.face.PARTS.index(f"eye_{side}")]
    return e.centre + np.array([0.0, 0.0, np.linalg.norm(pts - e.centre, axis=1).max()])


def test_update_deforms_only_when_the_state_changes(fr):
    r = fc.zeros()
    r[fc.INDEX["jaw_open"]] = 0.5
    fr.update(r)
    fr.ensure_deformed()
    rev = fr.revision
    assert fr.update(r.copy()) is False
    cam = Camera.framed(fr.face, "front")
    fr.draw(cam, SIZE)
    fr.positions()
    assert fr.revision == rev, "an unchanged state must not run the deformation again"
    r2 = r.copy()
    r2[fc.INDEX["jaw_open"]] = 0.6
    assert fr.update(r2) is True
    assert fr.revision == rev, "the deformation is lazy: it runs at the next draw or read-back"
    fr.draw(cam, SIZE)
    assert fr.revision == rev + 1


def test_deforming_in_the_drawing_shader_draws_the_same_face(fr, face):
    """The benchmark's single-pass variant must draw the same deformed face (it uses rest normals, so
    only the silhouette is compared)."""
    r = fc.zeros()
    r[fc.INDEX["jaw_open"]] = 1.0
    r[fc.INDEX["head_yaw"]] = 30.0
    fr.update(r)
    cam = Camera.framed(face, "front")
    fr.draw(cam, SIZE, background=None)  # cleared to black
    a = fr.read_image().sum(axis=2) > 0
    heavy = DeformInDraw(fr)
    heavy.draw(cam, SIZE)
    heavy.release()
    b = fr.read_image().astype(int)
    b = np.abs(b - np.array([41, 43, 48])).sum(axis=2) > 6  # not the clear colour
    assert a.sum() > 1000 and (a ^ b).sum() < 0.02 * a.sum()


def test_picture_shows_skin_eyes_and_background(face):
    img = render_image(face, fc.zeros(), SIZE, "front", supersample=1)
    assert img.shape == (SIZE[1], SIZE[0], 3) and img.dtype == np.uint8
    centre = img[SIZE[1] // 2, SIZE[0] // 2].astype(int)
    assert centre[0] > centre[1] > centre[2] and centre[0] > 150, f"skin should be warm and light: {centre}"
    corner = img[2, 2].astype(int)
    assert abs(corner[0] - corner[2]) < 40 and corner.max() < 140, f"background should be a dark grey: {corner}"
    cam = Camera.framed(face, "front", aspect=1.0)
    for side in ("l", "r"):
        x, y = cam.project(pupil(face, side)[None], SIZE)[0]
        patch = img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].astype(int)
        assert patch.min() < 60, f"the {side} pupil should be dark, got {patch.min()}"


def test_eyes_turn_with_the_gaze(face):
    cam = Camera.framed(face, "front", aspect=1.0)
    r = fc.zeros()
    r[fc.INDEX["eye_yaw_l"]] = r[fc.INDEX["eye_yaw_r"]] = 35.0
    img = render_image(face, r, SIZE, camera=cam, supersample=1)
    x, y = cam.project(pupil(face, "l")[None], SIZE)[0]
    assert img[int(y), int(x)].min() > 60, "after a 35 degree turn the rest pupil spot shows iris or sclera"


def test_overlays_and_wireframe_change_the_picture(face):
    base = render_image(face, fc.zeros(), SIZE, supersample=1).astype(int)
    over = render_image(face, fc.zeros(), SIZE, overlays=("muscles", "points"), supersample=1).astype(int)
    wire = render_image(face, fc.zeros(), SIZE, wireframe=True, supersample=1).astype(int)
    red = (over[..., 0] - over[..., 1] > 120) & ~(base[..., 0] - base[..., 1] > 120)
    assert red.sum() > 30, "muscle lines are drawn in red"
    assert (wire.sum(axis=2) < base.sum(axis=2) - 30).sum() > 200, "wireframe darkens the edges"
    with pytest.raises(ValueError, match="unknown overlay"):
        render_image(face, fc.zeros(), SIZE, overlays=("bones",))


def test_pick_finds_the_triangle_under_the_pixel(fr, face):
    fr.update(fc.zeros())
    cam = Camera.framed(face, "front", aspect=1.0)
    fr.draw(cam, SIZE, pick=True)
    assert fr.pick(1, 1) is None  # background
    assert fr.pick(-5, 3) is None and fr.pick(SIZE[0] + 3, 3) is None
    x, y = cam.project(pupil(face, "l")[None], SIZE)[0]
    hit = fr.pick(x, y)
    assert hit is not None and hit.part == "eye_l"
    assert np.linalg.norm(hit.position - pupil(face, "l")) < 0.004
    assert hit.vertex in face.faces[hit.triangle]
    # The picked point is on the deformed surface: open the jaw and pick the chin.
    r = fc.zeros()
    r[fc.INDEX["jaw_open"]] = 1.0
    fr.update(r)
    chin = face.landmarks["2.1"]
    fr.draw(cam, SIZE, pick=True)
    moved = fr.vertex_position(chin)
    x, y = cam.project(moved[None], SIZE)[0]
    hit = fr.pick(x, y)
    assert hit is not None and np.linalg.norm(hit.position - moved) < 0.006


def test_pick_images_name_the_faces_triangles_as_pick_does(ctx):
    """The whole id buffer as the face's triangles (the automatic feature points read it): at every
    pixel the triangle pick() names, -1 over the background, though the draw order is not the face's."""
    from facecore.head import default_face

    face = default_face()
    fr = FaceRenderer(ctx, face)
    try:
        assert not np.array_equal(fr._draw_triangles, np.arange(len(fr._draw_triangles)))  # lean first
        cam = Camera.framed(face, "three_quarter", aspect=1.0)
        fr.draw(cam, SIZE, pick=True)
        tri, world = fr.pick_images()
        assert tri.shape == (SIZE[1], SIZE[0]) and world.shape == (SIZE[1], SIZE[0], 3)
        assert tri[0, 0] == -1 and (tri >= 0).mean() > 0.2
        for x in range(5, SIZE[0], 23):
            for y in range(5, SIZE[1], 19):
                hit = fr.pick(x, y)
                assert tri[y, x] == (-1 if hit is None else hit.triangle), (x, y)
                if hit is not None:
                    np.testing.assert_allclose(world[y, x], hit.position, atol=1e-6)
    finally:
        fr.release()


def test_picks_name_the_triangle_drawn_in_every_range_of_the_index_buffer(ctx):
    """The index buffer holds the triangles no wrinkle region reaches, then those one can reach, then the
    transparent ones, each range its own draw call: while wrinkles show, every pick over the face must
    name a triangle whose deformed corners lie around the picked point (a wrong primitive offset in any
    range names a triangle elsewhere on the head)."""
    from facecore.head import default_face

    face = default_face()  # the synthetic face has no wrinkle regions
    fr = FaceRenderer(ctx, face)
    r = fc.zeros()
    for name in ("zygomatic_major_l", "zygomatic_major_r", "frontalis_inner_l", "frontalis_inner_r"):
        r[fc.INDEX[name]] = 0.8 * fc.HI[fc.INDEX[name]]
    fr.update(r)
    assert fr.wrinkled() and 0 < fr._n_plain < fr._n_opaque
    cam = Camera.framed(face, "front", aspect=1.0, region="face")
    fr.draw(cam, SIZE, pick=True)
    where = {"plain": 0, "wrinkle": 0}
    n_plain = fr._n_plain
    order = {int(t): k for k, t in enumerate(fr._draw_triangles)}
    for x in range(3, SIZE[0], 6):
        for y in range(3, SIZE[1], 6):
            hit = fr.pick(x, y)
            if hit is None:
                continue
            corners = np.stack([fr.vertex_position(int(v)) for v in face.faces[hit.triangle]])
            reach = np.linalg.norm(corners - corners.mean(axis=0), axis=1).max()
            assert np.linalg.norm(hit.position - corners.mean(axis=0)) <= reach + 1e-4, (x, y, hit.triangle)
            where["plain" if order[hit.triangle] < n_plain else "wrinkle"] += 1
    fr.release()
    assert where["plain"] > 20 and where["wrinkle"] > 20, where  # both ranges were picked from


def test_draw_into_a_callers_framebuffer(ctx, fr, face):
    """The studio draws into its own framebuffer; the renderer restores the caller's binding."""
    fbo = ctx.simple_framebuffer(SIZE)
    other = ctx.simple_framebuffer((4, 4))
    other.use()
    assert fr.draw(Camera.framed(face, "front"), SIZE, framebuffer=fbo) is None
    assert ctx.fbo == other
    img = np.frombuffer(fbo.read(components=3), dtype=np.uint8).reshape(SIZE[1], SIZE[0], 3)
    assert img[SIZE[1] // 2, SIZE[0] // 2, 0] > 150
    with pytest.raises(RuntimeError, match="pick"):
        fr.pick(10, 10)
    fbo.release()
    other.release()


def test_supersampling_smooths_edges(face):
    a = render_image(face, fc.zeros(), SIZE, supersample=1).astype(int)
    b = render_image(face, fc.zeros(), SIZE, supersample=2).astype(int)
    # Same picture...
    assert np.abs(a - b).mean() < 6
    # ...with softer steps along the silhouette: a hard step J split in two costs J^2 / 2 in this sum.
    energy = lambda im: (np.diff(im.sum(axis=2), axis=1).astype(float) ** 2).sum()  # noqa: E731
    assert energy(b) < 0.85 * energy(a)


def test_no_context_is_one_line_naming_the_packages(monkeypatch):
    import moderngl

    import app.render.context as c

    def boom(*a, **k):
        raise Exception("eglGetDisplay failed\nmore detail")

    monkeypatch.setattr(moderngl, "create_standalone_context", boom)
    with pytest.raises(NoGLContextError) as e:
        c.headless_context(shared=False)
    msg = str(e.value)
    assert "\n" not in msg and "libegl1" in msg and "libgl1-mesa-dri" in msg and "eglGetDisplay" in msg
    assert isinstance(e.value, fc.MienError)


def test_a_bare_face_renders_and_deforms(ctx):
    """A rig without eyes, jaw, tongue, head or feature points (a scanned mask, say) still draws, and the
    GPU still matches the CPU."""
    import copy

    face = copy.deepcopy(fc.synthetic_face(n_lat=24, n_lon=32))
    rig = face.rig
    rig.eyes, rig.eyelids, rig.jaw, rig.tongue, rig.head = {}, {}, None, None, None
    face.landmarks = {}
    face.labels = np.zeros(face.n_vertices, dtype=np.int16)
    fr = FaceRenderer(ctx, face)
    try:
        r = np.random.default_rng(2).uniform(fc.LO, fc.HI)
        fr.update(r)
        np.testing.assert_allclose(fr.positions(), fc.deform(face, r), atol=1e-5 * face.height)
        fr.draw(Camera.framed(face, "three_quarter"), SIZE, overlays=("muscles", "zones", "sphincters", "points"))
        img = fr.read_image()
        assert img[SIZE[1] // 2, SIZE[0] // 2, 0] > 120
    finally:
        fr.release()


def test_highlight_draws_one_muscle_brighter(fr, face):
    fr.update(fc.zeros())
    cam = Camera.framed(face, "front")
    fr.draw(cam, SIZE, overlays=("muscles",))
    plain = fr.read_image().astype(int)
    fr.draw(cam, SIZE, overlays=("muscles",), highlight="zygomatic_major_l")
    lit = fr.read_image().astype(int)
    changed = np.abs(lit - plain).sum(axis=2) > 30
    assert changed.sum() > 20
    # Only on the subject's left (image right in the front view).
    ys, xs = np.nonzero(changed)
    assert xs.mean() > SIZE[0] / 2
    fr.draw(cam, SIZE, overlays=("muscles",), highlight="no_such_muscle")  # ignored, not an error


def test_drawing_the_unwrinkled_triangles_with_the_plain_program_changes_no_pixel(ctx):
    """While wrinkles show, the triangles no wrinkle region reaches are drawn with the plain program, and
    those without an eye or hair corner with the lean shading (materials.lean_first): the picture equals
    the one with every opaque triangle drawn by the whole wrinkle program (what the renderer did before it
    split the index buffer)."""
    from facecore.head import default_face

    face = default_face()
    fr = FaceRenderer(ctx, face)
    try:
        r = fc.zeros()
        for name in ("zygomatic_major_l", "frontalis_inner_l", "frontalis_inner_r", "corrugator_l"):
            r[fc.INDEX[name]] = 0.8 * fc.HI[fc.INDEX[name]]
        fr.update(r)
        assert fr.wrinkled() and fr._n_plain > 0
        assert 0 < fr._cuts[1] < fr._cuts[2] and fr._cuts[2] < fr._cuts[3] < fr._cuts[4]  # lean and not, each range
        cam = Camera.framed(face, "three_quarter", aspect=1.0)
        fr.draw(cam, (240, 240))
        split = fr.read_image()
        variant = fr._variant
        fr._variant = lambda wrinkled, lean, subset: variant(True, False, subset)  # type: ignore[method-assign]
        try:
            fr.draw(cam, (240, 240))
            whole = fr.read_image()
        finally:
            del fr._variant
        assert split.std() > 10
        np.testing.assert_array_equal(split, whole)
    finally:
        fr.release()
