"""Contacts: resting without jitter or sinking, restitution, Coulomb friction, no sticking."""

import numpy as np
import pytest

from kinema.math import quat
from kinema.physics import World, box, capsule, sphere


@pytest.mark.parametrize("shape", [box((0.4, 0.2, 0.3)), sphere(0.15), capsule(0.08, 0.2)])
def test_dropped_body_comes_to_rest_on_the_plane(shape):
    w = World(dt=1 / 240, substeps=4)
    w.add_plane(restitution=0.2, friction=0.6)
    w.add_body(shape, (0, 1.0, 0), quat.from_axis_angle([1, 1, 0], 0.4), restitution=0.2, friction=0.6)
    w.step(240 * 3)
    worst_v = 0.0
    lows = []
    for _ in range(120):  # one more second, watched step by step
        w.step(2)
        worst_v = max(worst_v, float(np.linalg.norm(w.bodies.v[0])), float(np.linalg.norm(w.bodies.w[0]) * w.bodies.bound[0]))
        lows.append(w.lowest_point()[0])
    assert abs(min(lows)) < 1e-3 and abs(max(lows)) < 1e-3  # within 1 mm of the plane
    assert worst_v < 1e-4  # no jitter
    assert max(lows) - min(lows) < 1e-6  # no creeping


def _bounce_ratio(shape, e, velocity_iterations=4):
    w = World(dt=1 / 480, substeps=1, velocity_iterations=velocity_iterations)
    w.add_plane(restitution=e, friction=0.0)
    w.add_body(shape, (0, 1.5, 0), restitution=e, friction=0.0)
    prev = 0.0
    for _ in range(480):
        w.step(1)
        vy = w.bodies.v[0, 1]
        if prev < -1.0 and vy > prev + 1.0:  # the impact step
            return vy / -prev, w
        prev = vy
    raise AssertionError("no bounce")


@pytest.mark.parametrize("e", [0.0, 0.3, 0.6, 0.9])
def test_restitution_gives_the_bounce_ratio(e):
    ratio, w = _bounce_ratio(sphere(0.2), e)
    assert ratio == pytest.approx(e, abs=0.02 * max(e, 0.05))


@pytest.mark.parametrize("e", [0.4, 0.8])
def test_flat_landing_box_bounces_with_e_and_no_spin(e):
    # spec test 11: a 2×1×1 box landing flat (the book's averaging gives 0.0566 instead of 0.4)
    ratio, w = _bounce_ratio(box((2, 1, 1)), e)
    assert ratio == pytest.approx(e, rel=0.02)
    assert np.abs(w.bodies.w[0, [0, 2]]).max() < 1e-6  # no tumbling: the block solve keeps the symmetry
    assert np.abs(w.bodies.w[0]).max() < 5e-3


def test_coulomb_friction_stopping_distance():
    # spec test 14: v0 = 5 m/s, mu = 0.5 -> d = v²/(2 mu g) = 2.548 m
    w = World(dt=1 / 240, substeps=4)
    w.add_plane(friction=0.5)
    w.add_body(box((0.4, 0.2, 0.4)), (0, 0.1, 0), friction=0.5, velocity=(5.0, 0, 0))
    w.step(240 * 3)
    assert w.bodies.x[0, 0] == pytest.approx(25 / (2 * 0.5 * 9.81), rel=0.02)
    assert np.linalg.norm(w.bodies.v[0]) < 1e-3


def test_separating_contact_is_not_pulled_in():
    # spec test 13: a corner inside the plane but moving out gets no inward impulse
    w = World(dt=1 / 240, substeps=1, gravity=(0, 0, 0))
    w.add_plane(restitution=0.0, friction=0.0)
    w.add_body(box((0.2, 0.2, 0.2)), (0, 0.095, 0), velocity=(0, 0.5, 0), friction=0.0, restitution=0.0)
    w.step(1)
    assert w.bodies.v[0, 1] >= 0.5 - 1e-12


def test_energy_never_increases_through_bounces():
    # spec test 12: e < 1, no damping, drops on a plane and a sphere
    w = World(dt=1 / 240, substeps=4)
    w.add_plane(restitution=0.5, friction=0.3)
    w.add_sphere((0.3, 0.4, 0.0), 0.4, restitution=0.5, friction=0.3)
    w.add_body(box((0.3, 0.2, 0.25)), (0.1, 2.0, 0.05), quat.from_axis_angle([0.2, 0.1, 1], 0.5), restitution=0.5, friction=0.3)
    e_prev = w.energy()
    worst = 0.0
    for _ in range(240 * 5):
        w.step(1)
        e = w.energy()
        worst = max(worst, (e - e_prev) / abs(e_prev))
        e_prev = e
    assert worst < 1e-3


def test_sphere_obstacle_and_box_obstacle_hold_bodies():
    w = World(dt=1 / 240, substeps=4)
    w.add_sphere((0, 0.5, 0), 0.5)
    w.add_box((2, 0.25, 0), (1.0, 0.5, 1.0), quat.from_axis_angle([0, 1, 0], 0.3))
    a = w.add_body(sphere(0.1), (0.0, 1.5, 0.0))
    b = w.add_body(box((0.2, 0.2, 0.2)), (2.0, 1.5, 0.0))
    w.step(240)
    assert np.linalg.norm(w.bodies.x[a] - [0, 0.5, 0]) > 0.6 - 2e-3  # outside the sphere
    assert w.bodies.x[b, 1] > 0.5 + 0.1 - 2e-3  # on top of the box


def test_box_stack_rests_and_capsules_collide():
    w = World(dt=1 / 240, substeps=4, iterations=2)
    w.add_plane()
    lo = w.add_body(box((0.5, 0.2, 0.5)), (0, 0.1, 0))
    hi = w.add_body(box((0.3, 0.2, 0.3)), (0.05, 0.32, 0.02), quat.from_axis_angle([0, 1, 0], 0.5))
    c1 = w.add_body(capsule(0.05, 0.2), (2, 0.05, 0), quat.from_axis_angle([0, 0, 1], np.pi / 2))
    c2 = w.add_body(capsule(0.05, 0.2), (2, 0.3, 0), quat.from_axis_angle([1, 0, 0], np.pi / 2))
    w.step(240 * 2)
    assert w.bodies.x[hi, 1] == pytest.approx(0.3, abs=2e-3)
    assert w.bodies.x[lo, 1] == pytest.approx(0.1, abs=2e-3)
    assert w.bodies.x[c2, 1] == pytest.approx(0.15, abs=3e-3)  # crossed capsules: 2 radii
    assert w.bodies.x[c1, 1] == pytest.approx(0.05, abs=2e-3)
    assert np.abs(w.bodies.v[[lo, hi]]).max() < 1e-3


def test_no_tunnelling_through_a_plate_at_demo_speeds():
    # the demo's fastest bodies: a drop from its full height (about 5.4 m, 10 m/s); here 20 m/s
    w = World(dt=1 / 60, substeps=16, iterations=2)
    w.add_box((0, 0.0, 0), (1.0, 0.04, 1.0))  # a 4 cm plate
    w.add_body(box((0.1, 0.05, 0.1)), (0, 3.0, 0), velocity=(0, -20.0, 0))
    w.add_body(sphere(0.05), (0.3, 3.0, 0.2), velocity=(0, -20.0, 0))
    w.step(60)
    assert (w.bodies.x[:, 1] > 0.02).all()  # both still on top of the plate
