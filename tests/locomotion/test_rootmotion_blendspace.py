"""Root motion (loops accumulate exactly) and blend spaces (weights, phase-synchronised feet)."""

import math

import numpy as np
import pytest

from kinema.anim import SceneAnimator
from kinema.anim.blendspace import BlendSpace, Motion, weights_1d, weights_2d
from kinema.anim.rootmotion import extract, motion_matrix
from kinema.assets.gaits import GAITS, locomotion_character
from kinema.math import mat4
from kinema.scene import Animation, AnimationSet, FrameHierarchy, KeyTrack, Scene

GAIT = {g.name: g for g in GAITS}


@pytest.fixture(scope="module")
def animator():
    return SceneAnimator(locomotion_character(), warn=False)


def turning_scene(yaw_per_loop=0.6, step=(0.4, -1.5)):
    """A root that walks a curve: yaw ramps by yaw_per_loop and the root moves per loop."""
    times = np.linspace(0, 1000, 21)
    s = times / 1000
    rot = [mat4.rotation_y(yaw_per_loop * x) for x in s]
    from kinema.math import quat

    pos = np.stack([[step[0] * x, 1.0 + 0.05 * math.sin(2 * math.pi * x), step[1] * x] for x in s])
    frames = FrameHierarchy(["Hips", "Leg"], np.array([-1, 0]), np.stack([mat4.translation([0, 1, 0]), mat4.translation([0.1, -0.5, 0])]))
    a = Animation("Hips", rotation=KeyTrack(times, quat.from_matrix(np.stack(rot))), position=KeyTrack(times, pos))
    return Scene(frames, [], [AnimationSet("curve", [a], ticks_per_second=1000)], ticks_per_second=1000)


def test_ten_loops_equal_ten_times_one_loop(animator):
    rm = extract(animator, "walk_forward")
    one = rm.at(rm.period)
    np.testing.assert_allclose(one[3, [0, 2]], [0.0, -1.2 * 0.9], atol=1e-9)  # 1.2 m/s for 0.9 s, toward -Z
    np.testing.assert_allclose(rm.at(10 * rm.period)[3, :3], 10 * one[3, :3], atol=1e-9)
    np.testing.assert_allclose(rm.at(10 * rm.period + 0.3)[3, :3], rm.at(0.3)[3, :3] + 10 * one[3, :3], atol=1e-9)
    assert rm.velocity() == pytest.approx(1.2, abs=1e-9)


def test_turning_loops_compose():
    an = SceneAnimator(turning_scene(), warn=False)
    rm = extract(an, "curve")
    loop = rm.at(rm.period)
    assert math.atan2(-loop[0, 2], loop[0, 0]) == pytest.approx(0.6, abs=1e-9)
    ten = np.linalg.matrix_power(loop, 10)
    np.testing.assert_allclose(rm.at(10 * rm.period), ten, atol=1e-9)
    np.testing.assert_allclose(rm.at(10 * rm.period + 0.25), rm.at(0.25) @ ten, atol=1e-9)
    # delta between two times chains back to the absolute motion
    np.testing.assert_allclose(rm.delta(3.1, 7.4) @ rm.at(3.1), rm.at(7.4), atol=1e-9)


def test_in_place_plus_motion_is_the_original():
    an = SceneAnimator(turning_scene(), warn=False)
    rm = extract(an, "curve")
    t = np.linspace(0, 0.999, 37)
    local = an.evaluate(t, "curve").local
    ip = rm.in_place(local, t)
    # horizontal root position and heading stay at their t=0 values
    np.testing.assert_allclose(ip[:, 0, 3, [0, 2]], np.broadcast_to(local[0, 0, 3, [0, 2]], (37, 2)), atol=2e-3)
    np.testing.assert_allclose(ip[:, 0] @ rm.within(t), local[:, 0], atol=1e-9)


def test_weights_1d_and_2d_are_exact_at_samples_and_sum_to_one():
    w = weights_1d([0.0, 1.2, 3.6], np.array([-1.0, 0.0, 0.6, 1.2, 2.4, 3.6, 9.0]))
    np.testing.assert_allclose(w, [[1, 0, 0], [1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0.5, 0.5], [0, 0, 1], [0, 0, 1]], atol=1e-12)
    pts = np.array([[0, 0], [0, -1.2], [0, -3.6], [0.8, 0], [-0.8, 0], [0, 0.9]])
    np.testing.assert_allclose(weights_2d(pts, pts), np.eye(6), atol=1e-12)
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, (200, 2)) * [0.8, 2.0]
    w2 = weights_2d(pts, q)
    np.testing.assert_allclose(w2.sum(-1), 1.0, atol=1e-12)
    assert np.all(w2 >= 0)


def _heel_strikes(an, bs, clip_index, foot, cycle_phases):
    """Blended phases at which clip `clip_index`'s `foot` is furthest forward of the hips (heel strike),
    measured on the clip's own poses at the phases the blend space plays it."""
    clip = bs.clips[clip_index]
    psi = bs.clip_phase(clip_index, cycle_phases)
    local = an._sample(clip, psi * clip.length)
    full = an.skeleton.rest_pose(len(cycle_phases))
    full[:, clip.joints] = local
    m = an.skeleton.model(full)
    fwd = -(m[:, foot, 3, 2] - m[:, an.skeleton.index("Hips"), 3, 2])
    i = int(np.argmax(fwd))
    # parabolic refinement
    y0, y1, y2 = fwd[i - 1], fwd[i], fwd[(i + 1) % len(fwd)]
    off = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return (cycle_phases[i] + off * (cycle_phases[1] - cycle_phases[0])) % 1.0


@pytest.mark.parametrize("sync", [True, False])
def test_feet_contacts_synchronised_between_walk_and_run(animator, sync):
    motions = [Motion(n, GAIT[n].speed, GAIT[n].contacts) for n in ("walk_forward", "run")]
    bs = BlendSpace(animator, motions, sync=sync, root_motion=True)
    w = bs.weights(np.array([2.4]))
    np.testing.assert_allclose(w, [[0.5, 0.5]])
    phases = np.linspace(0, 1, 4000, endpoint=False)
    lf = animator.skeleton.index("L_Foot")
    a = _heel_strikes(animator, bs, 0, lf, phases)
    b = _heel_strikes(animator, bs, 1, lf, phases)
    err = abs((a - b + 0.5) % 1.0 - 0.5)
    if sync:
        assert err < 0.01, f"left heel strikes {a:.4f} vs {b:.4f}"
        assert a == pytest.approx(0.0, abs=0.01) or a == pytest.approx(1.0, abs=0.01)  # marker 0 at blended phase 0
    else:
        assert err > 0.1  # the unsynchronised blend is off by the clips' contact offset (0.15)


def test_blended_cycle_and_pose(animator):
    motions = [Motion(n, GAIT[n].speed, GAIT[n].contacts) for n in ("idle", "walk_forward", "run")]
    bs = BlendSpace(animator, motions, root_motion=True)
    speed = np.array([0.0, 1.2, 2.4, 3.6])
    np.testing.assert_allclose(bs.cycle(bs.weights(speed)), [2.0, 0.9, 0.81, 0.72])
    pose = bs.pose(np.array([0.1, 0.2, 0.3, 0.4]), speed)
    assert pose.model.shape == (4, len(animator.skeleton), 4, 4)
    # played in place: hips keep their horizontal position
    hips = animator.skeleton.index("Hips")
    np.testing.assert_allclose(pose.model[:, hips, 3, [0, 2]], 0.0, atol=2e-3)
    # the blended root motion over one whole cycle is the weighted stride
    d = bs.root_delta(np.zeros(4), np.full(4, 0.999999), speed)
    np.testing.assert_allclose(-d[:, 3, 2], np.array([0.0, 1.2 * 0.9, 0.5 * 1.2 * 0.9 + 0.5 * 3.6 * 0.72, 3.6 * 0.72]), atol=1e-4)
