"""Camera math: standard views, framing, orbit/pan/zoom, projection and rays (no GL needed)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render.camera import VIEWS, Camera, framing_points, look_at, perspective


@pytest.fixture(scope="module")
def face():
    return fc.synthetic_face(n_lat=24, n_lon=32)


def test_look_at_is_a_rigid_motion_that_puts_the_target_ahead():
    eye, target = np.array([0.3, 0.2, 1.0]), np.array([0.0, 0.1, 0.0])
    m = look_at(eye, target, np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-12)
    t = m @ np.append(target, 1.0)
    assert t[0] == pytest.approx(0.0, abs=1e-12) and t[1] == pytest.approx(0.0, abs=1e-12) and t[2] < 0


def test_perspective_maps_near_and_far_to_the_depth_range():
    p = perspective(30.0, 1.5, 0.1, 10.0)
    for z, want in ((-0.1, -1.0), (-10.0, 1.0)):
        c = p @ np.array([0.0, 0.0, z, 1.0])
        assert c[2] / c[3] == pytest.approx(want)


@pytest.mark.parametrize("view", list(VIEWS))
def test_framed_views_contain_the_whole_head_with_a_margin(face, view):
    size = (640, 480)
    cam = Camera.framed(face, view, aspect=size[0] / size[1])
    px = cam.project(framing_points(face), size)
    assert px[:, 0].min() >= 0 and px[:, 0].max() <= size[0]
    assert px[:, 1].min() >= 0 and px[:, 1].max() <= size[1]
    # ...and fill it: the head spans most of the height or the width.
    span = max((px[:, 1].max() - px[:, 1].min()) / size[1], (px[:, 0].max() - px[:, 0].min()) / size[0])
    assert span > 0.75


def test_views_look_from_where_they_say(face):
    front = Camera.framed(face, "front")
    side = Camera.framed(face, "side")
    tq = Camera.framed(face, "three_quarter")
    assert front.eye()[2] > 0 and abs(front.eye()[0]) < 1e-9
    assert side.eye()[0] > 0 and abs(side.eye()[2] - side.target[2]) < 1e-9  # the subject's left profile
    assert tq.eye()[0] > 0 and tq.eye()[2] > 0
    with pytest.raises(fc.MienError, match="unknown view"):
        Camera.framed(face, "top")


def test_project_and_ray_are_inverse():
    cam = Camera(target=np.array([0.0, 0.0, 0.0]), distance=1.0, yaw_deg=20.0, pitch_deg=-10.0)
    size = (300, 200)
    p = np.array([[0.05, -0.03, 0.02]])
    x, y = cam.project(p, size)[0]
    o, d = cam.ray(x, y, size)
    # The point lies on the ray through its own pixel.
    t = float((p[0] - o) @ d)
    np.testing.assert_allclose(o + t * d, p[0], atol=1e-9)


def test_orbit_pan_zoom():
    cam = Camera(target=np.zeros(3), distance=1.0)
    o = cam.orbit(10.0, 0.0)
    assert o.yaw_deg == pytest.approx(-4.0) and o.distance == cam.distance
    assert cam.orbit(0.0, 1000.0).pitch_deg == 89.0  # never flips over the pole
    assert Camera(target=np.zeros(3), distance=1.0, yaw_deg=179.0).orbit(-10.0, 0).yaw_deg == pytest.approx(-177.0)
    z = cam.zoom(0.5)
    assert z.distance == pytest.approx(0.5) and cam.zoom(0.0).distance > 0
    # Panning right by the viewport's height in pixels moves the target left by the visible height.
    p = cam.pan(100.0, 0.0, 100.0)
    visible_h = 2.0 * np.tan(np.radians(cam.fov_deg) / 2.0)
    assert p.target[0] == pytest.approx(-visible_h)
    assert cam.target[0] == 0.0  # the camera is a value: the original is unchanged


def test_face_framing_is_tighter_than_head_framing_and_keeps_the_features():
    from facecore.head import default_face

    face = default_face()
    size = (400, 400)
    head = Camera.framed(face, "front", region="head")
    tight = Camera.framed(face, "front", region="face")
    assert tight.distance < head.distance
    feats = face.rest[[face.landmarks[k] for k in face.landmarks if k.split(".")[0] in ("2", "3", "4", "5", "8", "9")]]
    px = tight.project(feats, size)
    assert px.min() >= 0 and px.max() <= size[0]
    assert len(framing_points(face, region="face")) < len(framing_points(face, region="head"))
    with pytest.raises(fc.MienError, match="unknown framing"):
        framing_points(face, region="torso")
