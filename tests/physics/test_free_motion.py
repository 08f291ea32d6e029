"""Free motion with analytic answers: free fall, damping, torque-free spin, torque handedness."""

import math

import numpy as np
import pytest

from kinema.math import quat
from kinema.physics import World, box


def test_free_fall_position_and_velocity():
    dt, sub, steps = 1 / 240, 4, 240
    w = World(dt=dt, substeps=sub)
    w.add_body(box((0.4, 0.2, 0.3)), (0.0, 20.0, 0.0), velocity=(1.0, 2.0, 0.0))
    w.step(steps)
    t, h, g = steps * dt, dt / sub, 9.81
    n = steps * sub
    b = w.bodies
    # velocity: exact; position: symplectic Euler's closed form y0 + v0 t - g h² n(n+1)/2 ...
    np.testing.assert_allclose(b.v[0], [1.0, 2.0 - g * t, 0.0], atol=1e-11)
    assert b.x[0, 1] == pytest.approx(20.0 + 2.0 * t - g * h * h * n * (n + 1) / 2, abs=1e-8)
    assert b.x[0, 0] == pytest.approx(1.0 * t, abs=1e-12)
    # ... which is the analytic answer to within ½ g t h (first order in the substep)
    analytic = 20.0 + 2.0 * t - 0.5 * g * t * t
    assert abs(b.x[0, 1] - analytic) <= 0.5 * g * t * h + 1e-8


def test_linear_and_angular_damping_are_exponential():
    w = World(dt=1 / 100, substeps=2, gravity=(0, 0, 0), linear_damping=0.5, angular_damping=0.3)
    w.add_body(box((1, 1, 1)), (0, 0, 0), velocity=(10.0, 0, 0), angular_velocity=(0, 0, 2.0))
    w.step(100)
    assert w.bodies.v[0, 0] == pytest.approx(10 * math.exp(-0.5), rel=1e-12)
    assert w.bodies.w[0, 2] == pytest.approx(2 * math.exp(-0.3), rel=1e-12)


def test_torque_free_cube_spins_at_constant_rate():
    w = World(dt=1 / 100, substeps=2, gravity=(0, 0, 0))
    w.add_body(box((1, 1, 1)), (0, 0, 0), density=1.0)
    w.bodies.w[0] = [0.0, 0.0, 6.0]  # L = (0, 0, 1) with the correct inertia 1/6
    np.testing.assert_allclose(w.bodies.angular_momentum()[0], [0, 0, 1.0])
    w.step(1000)
    _, angle = quat.to_axis_angle(w.bodies.q[0])
    assert (6.0 * 10.0) % (2 * math.pi) == pytest.approx(float(angle) if quat.to_axis_angle(w.bodies.q[0])[0][2] > 0 else 2 * math.pi - float(angle), abs=1e-9)
    np.testing.assert_allclose(w.bodies.w[0], [0, 0, 6.0], atol=1e-12)


@pytest.mark.parametrize("dt, substeps", [(1 / 100, 2), (1 / 240, 4)])
def test_torque_free_asymmetric_box_conserves_momentum_and_energy(dt, substeps):
    # spec test 6: box (1, 2, 3), R0 = Rz(0.5) Rx(0.3), L ∝ (0.3, 1, -0.5) · 50, here over 10 s
    w = World(dt=dt, substeps=substeps, gravity=(0, 0, 0))
    q0 = quat.multiply(quat.from_axis_angle([0, 0, 1], 0.5), quat.from_axis_angle([1, 0, 0], 0.3))
    w.add_body(box((1, 2, 3)), (0, 0, 0), q0, density=1.0)
    L0 = np.array([0.3, 1.0, -0.5]) * 50
    w.bodies.w[0] = np.linalg.solve(w.bodies.world_inertia()[0], L0)
    e0 = w.bodies.kinetic_energy()[0]
    worst_l = worst_e = 0.0
    for _ in range(10):
        w.step(int(round(1 / dt)))
        worst_l = max(worst_l, np.linalg.norm(w.bodies.angular_momentum()[0] - L0) / np.linalg.norm(L0))
        worst_e = max(worst_e, abs(w.bodies.kinetic_energy()[0] / e0 - 1))
    assert worst_l < 1e-3 and worst_l < 1e-9  # conserved to round-off by the splitting
    assert worst_e < 1e-3


def test_torque_handedness_spec_test_7():
    # a +x push at the top of a box: the top moves +x, omega_z < 0, v gains F dt / m
    w = World(dt=1 / 100, substeps=2, gravity=(0, 0, 0))
    w.add_body(box((1, 1, 1)), (0, 0, 0), density=1.0)
    top = np.array([0.0, 0.5, 0.0])
    w.apply_force(0, (1.0, 0.0, 0.0), point=top)
    w.step(1)
    assert w.bodies.w[0, 2] < 0
    assert w.bodies.point_velocity(0, top)[0] > w.bodies.v[0, 0] > 0
    assert w.bodies.v[0, 0] == pytest.approx(0.01, rel=1e-12)
    assert not w.bodies.force.any()  # forces last one step() call


def test_impulse_at_point():
    w = World(gravity=(0, 0, 0))
    w.add_body(box((1, 1, 1)), (0, 0, 0), mass=2.0)
    w.apply_impulse(0, (0.0, 0.0, 4.0), point=(0.5, 0.0, 0.0))
    np.testing.assert_allclose(w.bodies.v[0], [0, 0, 2.0])
    # angular: I⁻¹ (r × J) = (1 / (2 · 2/12)) · (0, -2, 0)
    np.testing.assert_allclose(w.bodies.w[0], [0, -6.0, 0], atol=1e-12)


def test_advance_is_frame_rate_independent():
    def make():
        w = World(dt=1 / 240, substeps=2)
        w.add_plane()
        w.add_body(box((0.3, 0.2, 0.4)), (0, 1.0, 0), quat.from_axis_angle([1, 0.3, 0], 0.7), angular_velocity=(1, 2, 3))
        return w

    a, b = make(), make()
    for _ in range(30):
        a.advance(1 / 30)
    for _ in range(60):
        b.advance(1 / 60)
    assert np.array_equal(a.bodies.state(), b.bodies.state())
