"""Partial redraw (app/render/partial.py and FaceRenderer.draw): when only the face's vertices changed since
the last draw, the renderer repaints the rectangle they touched, and the picture, the triangle ids and the
world positions equal a full redraw's bit for bit, on the built-in head's proxy (what the studio draws
during a gesture), the synthetic face and ICT-FaceKit's head with its own materials (the gather path, with
transparent helper shells); anything else that changed draws it all."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render import partial
from app.render.camera import Camera
from app.render.context import headless_context
from app.render.renderer import FaceRenderer

SIZE = (320, 240)
BACKGROUND = ((0.36, 0.38, 0.42), (0.16, 0.17, 0.19))

# ------------------------------------------------------------------------------------------ no GL


def test_projection_is_gl_window_coordinates():
    face = fc.synthetic_face()
    cam = Camera.framed(face, "three_quarter", SIZE[0] / SIZE[1])
    s = partial.project(face.rest, cam.view_projection(SIZE[0] / SIZE[1]), SIZE)
    mouse = cam.project(face.rest, SIZE)  # pixel centres, y down from the top
    assert s.front.all()
    np.testing.assert_allclose(s.xy[:, 0], mouse[:, 0] + 0.5, atol=1e-9)
    np.testing.assert_allclose(s.xy[:, 1], SIZE[1] - (mouse[:, 1] + 0.5), atol=1e-9)


def test_changed_vertices_compares_bits_and_knows_when_it_cannot():
    a = np.zeros((5, 4), dtype=np.float32)
    b = a.copy()
    b[1, 3] = 1e-30
    b[3, 0] = -0.0  # equal as a number, not as bits: it is drawn the same, but counting it costs nothing
    assert partial.changed_vertices(a, b).tolist() == [False, True, False, True, False]
    assert partial.changed_vertices(None, b) is None
    assert partial.changed_vertices(a[:4], b) is None
    pairs = np.zeros((3, 2, 3), dtype=np.float32)  # the CPU passes' (hi, lo) positions
    moved = pairs.copy()
    moved[2, 1, 2] = 1e-12
    assert partial.changed_vertices(pairs, moved).tolist() == [False, False, True]


def _screen(xy, front=None) -> partial.Screen:
    xy = np.asarray(xy, dtype=np.float64)
    return partial.Screen(xy, np.ones(len(xy), dtype=bool) if front is None else np.asarray(front))


@pytest.mark.parametrize("numpy", [False, True], ids=["compiled", "numpy"])
def test_dirty_rect_covers_the_changed_triangles_before_and_after(numpy):
    # Two triangles sharing vertex 2; vertex 0 moves from (10, 10) to (40, 12).
    corners = np.array([[0, 1, 2], [2, 3, 4], [5, 6, 7]])
    old = _screen([[10, 10], [20, 10], [15, 20], [30, 30], [25, 40], [200, 200], [210, 200], [205, 210]])
    new = _screen(np.vstack([[40, 12], old.xy[1:]]))
    changed = np.zeros(8, dtype=bool)
    changed[0] = True
    x, y, w, h = partial.dirty_rect(corners, changed, old, new, (300, 300), numpy=numpy)
    m = partial.MARGIN
    assert (x, y) == (10 - m, 10 - m) and (x + w, y + h) == (40 + m, 20 + m)  # triangle 0 at both frames only
    assert partial.dirty_rect(corners, np.zeros(8, dtype=bool), old, new, (300, 300), numpy=numpy) is None
    # A changed vertex no drawn triangle uses changes no pixel.
    lonely = np.zeros(9, dtype=bool)
    lonely[8] = True
    still = _screen(np.zeros((9, 2)))
    assert partial.dirty_rect(corners, lonely, still, still, (300, 300), numpy=numpy) is None
    # Behind the eye, or most of the picture: draw it all.
    behind = _screen(new.xy, front=[False] + [True] * 7)
    assert partial.dirty_rect(corners, changed, old, behind, (300, 300), numpy=numpy) == "all"
    wide = _screen(np.vstack([[290, 280], old.xy[1:]]))
    assert partial.dirty_rect(corners, changed, old, wide, (300, 300), numpy=numpy) == "all"


@pytest.mark.parametrize("numpy", [False, True], ids=["compiled", "numpy"])
def test_triangles_in_keeps_every_triangle_that_can_reach_the_rectangle(numpy):
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 200, size=(300, 2))
    corners = rng.integers(0, 300, size=(400, 3))
    rect = (60, 70, 30, 20)
    got = set(partial.triangles_in(corners, _screen(xy), rect, numpy=numpy).tolist())
    lo, hi = xy[corners].min(axis=1), xy[corners].max(axis=1)
    m = partial.MARGIN
    reach = (hi[:, 0] >= rect[0] - m) & (lo[:, 0] <= rect[0] + rect[2] + m) \
        & (hi[:, 1] >= rect[1] - m) & (lo[:, 1] <= rect[1] + rect[3] + m)
    assert got == set(np.flatnonzero(reach).tolist()) and 0 < len(got) < 400
    # Clockwise on screen is a back face: left out with culling, kept within rounding of edge-on.
    tri = np.array([[0, 1, 2], [0, 2, 1], [3, 4, 5]])
    pts = _screen([[60, 70], [80, 70], [60, 85], [60, 75], [80, 75], [70, 75 - 1e-9]])  # clockwise by rounding
    assert partial.triangles_in(tri, pts, rect, cull_back=True, numpy=numpy).tolist() == [0, 2]
    assert partial.triangles_in(tri, pts, rect, numpy=numpy).tolist() == [0, 1, 2]
    # A corner behind the eye: kept wherever its box seems to be.
    far = _screen([[500, 500], [510, 500], [505, 510]], front=[True, False, True])
    assert partial.triangles_in(np.array([[0, 1, 2]]), far, rect, numpy=numpy).tolist() == [0]


def test_the_compiled_walks_are_the_numpy_ones_on_a_head():
    from facecore.head import default_face
    from facecore.lod import proxy_for

    face = proxy_for(default_face()).face
    cam = Camera.framed(face, "three_quarter", SIZE[0] / SIZE[1])
    mvp = cam.view_projection(SIZE[0] / SIZE[1])
    r = fc.zeros()
    r[fc.INDEX["zygomatic_major_l"]] = 0.3
    old, new = partial.project(face.rest, mvp, SIZE), partial.project(fc.deform(face, r), mvp, SIZE)
    changed = np.abs(fc.deform(face, r) - face.rest).max(axis=1) > 0
    corners = face.faces.astype(np.int64)
    rect = partial.dirty_rect(corners, changed, old, new, SIZE)
    assert isinstance(rect, tuple) and rect == partial.dirty_rect(corners, changed, old, new, SIZE, numpy=True)
    for cull in (False, True):
        got = partial.triangles_in(corners, new, rect, cull_back=cull)
        assert np.array_equal(got, partial.triangles_in(corners, new, rect, cull_back=cull, numpy=True))
        assert 0 < len(got) < len(corners)


# ------------------------------------------------------------------------------------------ GL

gl = pytest.mark.gl


@pytest.fixture(scope="module")
def ctx():
    return headless_context()


def _face(request) -> fc.Face:
    if request.param == "synthetic":
        return fc.synthetic_face()
    if request.param == "ict_obj":
        return request.getfixturevalue("ict_obj_face")
    if request.param == "ict_clear":  # the same with its eyes, teeth and gums seen through (blended)
        import copy
        import dataclasses

        face = copy.deepcopy(request.getfixturevalue("ict_obj_face"))
        assert face.surface is not None
        face.surface.materials = [dataclasses.replace(m, alpha=0.55) if m.name in CLEAR else m
                                  for m in face.surface.materials]
        return face
    from facecore.head import default_face
    from facecore.lod import proxy_for

    return proxy_for(default_face()).face


CLEAR = ("M_ScleraLeft", "M_IrisLeft", "M_Teeth", "M_GumsTongue")


@pytest.fixture(scope="module", params=["proxy", "synthetic", "ict_obj", "ict_clear"])
def pair(request, ctx):
    """A renderer that redraws partially and one that always draws all, both with the CPU passes (the
    studio's mode on a software rasteriser, and the one that knows which vertices changed)."""
    face = _face(request)
    fp64 = request.param != "proxy"
    part, whole = FaceRenderer(ctx, face, fp64=fp64), FaceRenderer(ctx, face, fp64=fp64)
    for fr in (part, whole):
        fr.passes = "cpu"
    whole.partial = False
    yield part, whole
    part.release()
    whole.release()


def _pictures(fr: FaceRenderer, pick: bool) -> list[np.ndarray]:
    t = fr._target
    assert t is not None
    out = [fr.read_image()]
    if pick:
        out += [np.frombuffer(t.ids.read(), dtype=np.int32), np.frombuffer(t.world.read(), dtype=np.float32)]
    return out


def _same(a: FaceRenderer, b: FaceRenderer, pick: bool, what: str) -> None:
    for pa, pb, name in zip(_pictures(a, pick), _pictures(b, pick), ("colour", "ids", "world"), strict=False):
        assert np.array_equal(pa, pb), f"{what}: {name} differs at {int(np.count_nonzero(pa != pb))} values"


def _gesture() -> list[np.ndarray]:
    """What a drag does: one control, then a few at once (a teach solve), a blink, a jaw, and a head turn
    (which moves every vertex)."""
    steps = []
    r = fc.zeros()
    for k in range(4):
        r = r.copy()
        r[fc.INDEX["zygomatic_major_l"]] = 0.05 + 0.05 * k
        steps.append(r)
    for k in range(3):
        r = r.copy()
        r[fc.INDEX["risorius_l"]] += 0.1
        r[fc.INDEX["depressor_anguli_l"]] += 0.05
        r[fc.INDEX["levator_labii_l"]] = 0.1 * k
        steps.append(r)
    for name, value in (("eyelid_l", 0.7), ("frontalis_inner_r", 0.5), ("jaw_open", 0.3 * fc.HI[fc.INDEX["jaw_open"]]),
                        ("head_yaw", 0.2 * fc.HI[fc.INDEX["head_yaw"]])):
        r = r.copy()
        r[fc.INDEX[name]] = value
        steps.append(r)
    return steps


@gl
@pytest.mark.parametrize("pick", [False, True])
def test_partial_redraws_equal_full_ones_bit_for_bit(pair, pick):
    part, whole = pair
    cam = Camera.framed(part.face, "three_quarter", SIZE[0] / SIZE[1])
    kinds = []
    if part.face.surface is not None and any(m.alpha < 1 for m in part.face.surface.materials):
        assert part._cuts[6] > part._cuts[4]  # the blended range is drawn (and repainted) too
    for k, r in enumerate([fc.zeros(), *_gesture()]):
        for fr in (part, whole):
            fr.update(r)
            fr.draw(cam, SIZE, pick=pick, background=BACKGROUND)
        kinds.append(part.last_draw)
        _same(part, whole, pick, f"step {k} ({part.last_draw}, {part.last_rect})")
        assert whole.last_draw == "full"
    assert kinds.count("partial") >= 5, kinds  # most steps of the gesture are partial...
    if kinds[-1] == "partial":  # ...but a head turn moves the whole face: all of it is repainted
        assert part.last_rect is not None and part._p64 is not None
        s = partial.project(part._p64, cam.view_projection(SIZE[0] / SIZE[1]), SIZE)
        x, y, w, h = part.last_rect
        lo, hi = np.clip(s.xy.min(axis=0), 0, SIZE), np.clip(s.xy.max(axis=0), 0, SIZE)
        assert x <= lo[0] and y <= lo[1] and x + w >= hi[0] and y + h >= hi[1], (part.last_rect, lo, hi)


@gl
def test_anything_but_the_vertices_changing_draws_it_all(ctx):
    face = fc.synthetic_face()
    fr = FaceRenderer(ctx, face)
    fr.passes = "cpu"
    cam = Camera.framed(face, "front", SIZE[0] / SIZE[1])
    r = fc.zeros()

    def step(**kw) -> str:
        nonlocal r
        r = r.copy()
        r[fc.INDEX["zygomatic_major_l"]] = 0.25 - r[fc.INDEX["zygomatic_major_l"]]  # 0.25, 0, 0.25, ...
        fr.update(r)
        fr.draw(kw.pop("camera", cam), kw.pop("size", SIZE), **{"background": BACKGROUND, **kw})
        return fr.last_draw

    try:
        assert step() == "full"  # the first
        assert step() == "partial"
        assert step(camera=cam.orbit(5.0, 0.0)) == "full"
        assert step(size=(200, 160)) == "full"
        assert step() == "full"  # back at SIZE: a new target
        assert step() == "partial"
        assert step(wireframe=True) == "full"
        assert step() == "full"  # the wireframe is gone: all of it
        assert step(overlays=("muscles",)) == "full"
        assert step() == "full"
        assert step(pick=True) == "full"
        assert step(pick=True) == "partial"
        assert step(background=None) == "full"
        assert step() == "full"
        fr.key_light = (20.0, 0.0, 1.0)
        assert step() == "full"
        fr.write_materials(fr.shade_program)  # a shading uniform written from outside
        assert step() == "full"
        fr.passes = "gpu"  # the deformation's buffers are not on the CPU any more
        assert step() == "full" and step() == "full"
        fr.passes = "cpu"
        assert step() == "full" and step() == "partial"
        fr.render_target((100, 80))  # another size asked of it: a new, blank target...
        assert step() == "full"  # ...and back at SIZE another: drawn all
        assert step() == "partial"
        fr.invalidate()  # what code drawing into the target itself must call
        assert step() == "full" and step() == "partial"
        fr.update(r)
        fr.draw(cam, SIZE, background=BACKGROUND)
        assert fr.last_draw == "kept"  # nothing changed at all
    finally:
        fr.release()


@gl
def test_a_partial_redraw_is_smaller_than_the_picture(ctx):
    """A smile on the proxy repaints a rectangle around the mouth corner, not the face."""
    from facecore.head import default_face
    from facecore.lod import proxy_for

    face = proxy_for(default_face()).face
    fr = FaceRenderer(ctx, face, fp64=False)
    fr.passes = "cpu"
    try:
        cam = Camera.framed(face, "front", SIZE[0] / SIZE[1])
        r = fc.zeros()
        for k in range(3):
            r = r.copy()
            r[fc.INDEX["zygomatic_major_l"]] = 0.1 * (k + 1)
            fr.update(r)
            fr.draw(cam, SIZE)
        assert fr.last_draw == "partial" and fr.last_rect is not None
        x, y, w, h = fr.last_rect
        assert w * h < 0.2 * SIZE[0] * SIZE[1], fr.last_rect
        assert x + w / 2 > SIZE[0] / 2  # the subject's left is the image's right
        assert fr.draw_counts["partial_triangles"] < 0.5 * len(fr._draw_triangles) * 2
    finally:
        fr.release()
