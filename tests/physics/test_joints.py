"""Ball joints, limits and drives (joints are solved with the contacts in every substep)."""

import math

import numpy as np
import pytest

from kinema.math import quat
from kinema.physics import World, box


def test_two_body_pendulum_joint_gap():
    L = 0.5
    w = World(dt=1 / 240, substeps=4, iterations=2)
    a = w.add_body(box((L, 0.05, 0.05)), (L / 2, 2, 0))
    b = w.add_body(box((L, 0.05, 0.05)), (1.5 * L, 2, 0))
    w.add_ball_joint(-1, a, (0, 2, 0))
    w.add_ball_joint(a, b, (L, 2, 0))
    worst = 0.0
    for _ in range(240 * 5):
        w.step(1)
        worst = max(worst, w.joints.gaps(w.bodies).max())
    assert worst < 1e-3 * L


def test_pendulum_period_small_amplitude():
    # a cube of side s on a pivot l above its centre: T = 2 pi sqrt((l² + s²/6) / (g l)) for small swings
    w = World(dt=1 / 240, substeps=4, iterations=2)
    l, s = 1.0, 0.2
    bob = w.add_body(box((s, s, s)), (math.sin(0.05) * l, 3 - math.cos(0.05) * l, 0))
    w.add_ball_joint(-1, bob, (0, 3, 0))
    xs = []
    for _ in range(240 * 5):
        w.step(1)
        xs.append(w.bodies.x[bob, 0])
    xs = np.array(xs)
    crossings = np.flatnonzero((xs[:-1] > 0) & (xs[1:] <= 0))
    period = np.diff(crossings).mean() / 240
    assert period == pytest.approx(2 * math.pi * math.sqrt((l * l + s * s / 6) / (9.81 * l)), rel=0.005)
    assert xs.max() < math.sin(0.05) * l * 1.01  # no energy gain


def test_swing_limit_holds():
    w = World(dt=1 / 240, substeps=4, iterations=2)
    a = w.add_body(box((0.1, 0.4, 0.1)), (0, 2.2, 0), static=True)
    b = w.add_body(box((0.1, 0.4, 0.1)), (0, 1.8, 0))
    w.add_ball_joint(a, b, (0, 2.0, 0), axis=(0, -1, 0), swing=0.5)
    w.bodies.w[b] = (0, 0, 8.0)
    worst = 0.0
    for _ in range(480):
        w.step(1)
        d = quat.rotate(w.bodies.q[b], [0, -1.0, 0])
        worst = max(worst, math.acos(np.clip(-d[1], -1, 1)))
    assert worst < 0.5 + 0.02


def test_twist_limit_holds():
    w = World(dt=1 / 240, substeps=4, iterations=2, gravity=(0, 0, 0))
    a = w.add_body(box((0.1, 0.4, 0.1)), (0, 2.2, 0), static=True)
    b = w.add_body(box((0.1, 0.4, 0.1)), (0, 1.8, 0))
    w.add_ball_joint(a, b, (0, 2.0, 0), axis=(0, -1, 0), twist=(-0.3, 0.3))
    w.bodies.w[b] = (0, 5.0, 0)  # spin about the bone
    worst = 0.0
    for _ in range(240):
        w.step(1)
        _, ang = quat.to_axis_angle(w.bodies.q[b])
        worst = max(worst, float(ang))
    assert worst < 0.3 + 0.02


def test_drive_pulls_toward_target_and_compliance_is_soft():
    w = World(dt=1 / 240, substeps=4, gravity=(0, 0, 0), angular_damping=2.0)
    a = w.add_body(box((0.1, 0.4, 0.1)), (0, 2.2, 0), static=True)
    b = w.add_body(box((0.1, 0.4, 0.1)), (0, 1.8, 0))
    j = w.add_ball_joint(a, b, (0, 2.0, 0), drive_compliance=1e-3)
    target = quat.from_axis_angle([0, 0, 1], 0.6)
    w.joints.set_drive_targets(target[None], [j])
    w.step(240 * 4)
    rel = w.joints.relative_orientation(w.bodies)[j]
    assert abs(quat.dot(rel, target)) > 1 - 1e-4
    assert w.joints.gaps(w.bodies)[j] < 1e-4


def test_limbs_push_the_torso_two_way_coupling():
    # spec test 20 (modern): a heavy arm swinging moves the torso
    w = World(dt=1 / 240, substeps=4, gravity=(0, 0, 0))
    torso = w.add_body(box((0.3, 0.5, 0.2)), (0, 1, 0))
    arm = w.add_body(box((0.6, 0.1, 0.1)), (0.45, 1.2, 0), mass=20.0)
    w.add_ball_joint(torso, arm, (0.15, 1.2, 0))
    w.bodies.v[arm] = (0, -2.0, 0)
    w.step(60)
    assert np.linalg.norm(w.bodies.v[torso]) > 0.1
    # total linear momentum is conserved by the joint
    p = (w.bodies.v / w.bodies.inv_mass[:, None]).sum(axis=0)
    np.testing.assert_allclose(p, [0, -40.0, 0], atol=1e-6)
