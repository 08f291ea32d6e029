"""Camera controllers (GL-free): framing keeps the bounds in view, orbit/pan/zoom, --camera values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.render.camera import OrbitCamera, auto_camera, parse_camera


def ndc(points, cam, aspect):
    m = cam.view() @ cam.projection(aspect)
    c = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ m
    return c[:, :3] / c[:, 3:4]


def corners(lo, hi):
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)


@pytest.mark.parametrize("aspect", [4 / 3, 0.5, 2.5])
@pytest.mark.parametrize("box", [((-1, 0, -1), (1, 1.8, 1)), ((-150, -350, 10), (150, 110, 140)), ((0, 0, 0), (0.01, 5, 0.01))])
def test_auto_camera_sees_the_whole_box(aspect, box):
    lo, hi = np.array(box[0], float), np.array(box[1], float)
    cam = auto_camera(lo, hi, aspect)
    p = ndc(corners(lo, hi), cam, aspect)
    assert np.all(np.abs(p[:, :2]) <= 1.0) and np.all((p[:, 2] > 0) & (p[:, 2] < 1))
    assert np.abs(p[:, :2]).max() > 0.35  # and it is not needlessly far away


def test_orbit_directions_are_left_handed():
    o = OrbitCamera(np.zeros(3), 5.0, yaw=0.0, pitch=0.0)
    np.testing.assert_allclose(o.eye, [0, 0, -5], atol=1e-12)  # D3D's default view along +Z
    o.yaw = math.pi / 2
    np.testing.assert_allclose(o.eye, [5, 0, 0], atol=1e-12)   # positive yaw moves the eye to +X
    o.yaw, o.pitch = 0.0, math.pi / 6
    assert o.eye[1] > 0
    o.orbit(0.0, 10.0)
    assert o.pitch <= 1.5  # stays short of the pole


def test_pan_moves_the_target_along_screen_axes_and_zoom_scales_distance():
    o = OrbitCamera(np.zeros(3), 4.0, yaw=0.0, pitch=0.0, radius=1.0)
    o.pan(0.25, 0.0)
    p = ndc(np.array([o.target]), OrbitCamera(np.zeros(3), 4.0, 0.0, 0.0).camera(), 1.0)[0]
    assert p[0] > 0 and abs(p[1]) < 1e-9  # panned right: the new target is right of the old view centre
    o.pan(0.0, 0.5)
    assert o.target[1] > 0
    o.zoom(0.5)
    assert o.distance == pytest.approx(2.0)
    cam = o.camera()
    assert 0 < cam.near < o.distance < cam.far


def test_parse_camera_values():
    lo, hi = np.array([-1.0, 0, -1]), np.array([1.0, 2, 1])
    c = parse_camera("eye=0,1,-10 target=0,1,0 fov=30", lo, hi, 1.0)
    np.testing.assert_allclose(c.eye, [0, 1, -10])
    assert c.fov_y == pytest.approx(math.radians(30)) and 0 < c.near < 10 < c.far
    c = parse_camera("orbit=90,0,7", lo, hi, 1.0)
    np.testing.assert_allclose(c.eye, [7, 1, 0], atol=1e-9)
    c = parse_camera("eye=3,3,3;near=0.5;far=99", lo, hi, 1.0)
    assert (c.near, c.far) == (0.5, 99.0)
    assert parse_camera("auto", lo, hi, 1.0).fov_y == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("text", ["eye=1,2", "fov=200 eye=0,0,-5", "orbit=1", "target=0,0,0", "eye=0,1,0 target=0,1,0",
                                  "eye=0.5,5,0.5", "eye=0.5,0.5,-5 up=0,0,1", "near=5 far=1 eye=0,0,-9", "look=1,2,3", "eye"])
def test_parse_camera_errors(text):
    with pytest.raises(InputError):
        parse_camera(text, np.zeros(3), np.ones(3), 1.0)
