"""Facing the direction of travel (spec §6 item 6) and the cinematic camera (item 41)."""

import math

import numpy as np
import pytest

from kinema.math import mat4
from kinema.paths import CinematicCamera, Facing, Route, StraightPath, book_example_route, facing_matrix, forward_yaw, yaw_from_direction, yaws_along
from kinema.scene import Camera


def test_yaw_formula():
    np.testing.assert_allclose(yaw_from_direction([[0, 0, 1], [1, 0, 0], [0, 0, -1], [-1, 0, 0]]), [0, math.pi / 2, math.pi, -math.pi / 2])
    # Still or vertical movement keeps the previous angle.
    assert float(yaw_from_direction([0, 0, 0], previous=0.7)) == 0.7
    assert float(yaw_from_direction([0, 5, 0], previous=-0.3)) == -0.3
    np.testing.assert_allclose(yaws_along([[0, 0, 0], [0, 0, 0], [1, 0, 1], [1, 3, 1], [1, 0, 0]], initial=0.5), [0.5, 0.5, math.pi / 4, math.pi / 4, math.pi])


def test_facing_matrix_turns_forward_axis_onto_direction():
    for forward in [(0, 0, 1), (1, 0, 0), (-1, 0, 0)]:
        for yaw in np.linspace(-3, 3, 7):
            m = facing_matrix((1, 2, 3), yaw, forward)
            fw = mat4.transform_points(np.array([forward], float), m)[0] - (1, 2, 3)
            np.testing.assert_allclose(fw, (math.sin(yaw), 0, math.cos(yaw)), atol=1e-12)
    assert forward_yaw((1, 0, 0)) == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(facing_matrix(np.zeros((5, 3)), np.zeros(5)).shape, (5, 4, 4))


def test_facing_tracker_is_the_books_method():
    f = Facing(yaw=0.25)
    assert f.update((0, 0, 0)) == 0.25  # first update: no previous position
    assert f.update((0, 0, 0)) == 0.25
    assert f.update((-2, 0, 0)) == pytest.approx(-math.pi / 2)
    assert f.update((-2, 7, 0)) == pytest.approx(-math.pi / 2)


def test_cinematic_camera_follows_both_routes():
    eye = Route([StraightPath((0, 50, -100), (100, 50, -100))], "Camera")
    target = book_example_route()
    cam = CinematicCamera(eye, target, eye_speed=10.0, target_speed=20.0)
    np.testing.assert_allclose(cam.eye(2.0), (20, 50, -100))
    np.testing.assert_allclose(cam.target(1.0), target.position(20.0))
    c = cam.camera(2.0)
    assert isinstance(c, Camera)
    np.testing.assert_allclose(c.view(), mat4.look_at_lh((20, 50, -100), target.position(40.0), (0, 1, 0)))
    # The target projects to the centre of the view (on the view's +z axis).
    v = mat4.transform_points(np.array([c.target]), c.view())[0]
    np.testing.assert_allclose(v[:2], 0, atol=1e-9)
    assert v[2] > 0
    # Looping: after one lap of the eye route, the same eye.
    np.testing.assert_allclose(cam.eye(2.0 + eye.period(10.0)), cam.eye(2.0), atol=1e-9)
    # Vectorised over time.
    assert cam.eye(np.linspace(0, 5, 11)).shape == (11, 3)


def test_cinematic_camera_period_and_degenerate_view():
    a = Route([StraightPath((0, 0, 0), (10, 0, 0))])
    b = Route([StraightPath((0, 0, 0), (0, 0, 40))])
    cam = CinematicCamera.with_period(a, b, 4.0)
    assert cam.eye_speed == pytest.approx(2.5) and cam.target_speed == pytest.approx(10.0)
    c0 = cam.camera(0.0)  # eye == target: keeps a valid (default +z) direction
    np.testing.assert_allclose(c0.target - c0.eye, (0, 0, 1))
    assert np.all(np.isfinite(c0.view()))
    c1 = cam.camera(1.0)
    np.testing.assert_allclose(c1.target, (0, 0, 10))
    with pytest.raises(ValueError):
        CinematicCamera.with_period(a, b, 0)
