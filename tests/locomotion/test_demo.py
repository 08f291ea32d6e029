"""The locomotion demo, headless: on its route, driven by root motion, feet on the ground, runs on straights."""

import numpy as np
import pytest

from kinema.anim.retarget import canonical_name
from kinema.demos import get, run_headless
from kinema.demos.locomotion import GAIT, ground_height
from kinema.math import mat4


@pytest.fixture(scope="module")
def frames():
    demo = get("locomotion")(None)
    return demo, run_headless(demo, demo.duration, 10)


def test_character_stays_on_its_route_facing_along_it(frames):
    demo, f = frames
    root = f.data["root"]
    d = f.data["distance"][:, 0]
    want = demo.route.position(d)
    np.testing.assert_allclose(root[:, 3, [0, 2]], want[:, [0, 2]], atol=1e-9)
    fwd = np.einsum("i,nij->nj", [0.0, 0.0, -1.0], root[:, :3, :3])
    np.testing.assert_allclose(np.einsum("nj,nj->n", fwd, demo.route.direction(d)), 1.0, atol=1e-9)


def test_root_motion_drives_the_distance(frames):
    demo, f = frames
    d = f.data["distance"][:, 0]
    v = f.data["speed"][:, 0]
    assert np.all(np.diff(d) >= -1e-12)
    # distance per frame = the blended clips' stride rate  Σ wᵢ·strideᵢ / Σ wᵢ·cycleᵢ  (not the
    # speed parameter itself: between idle and walk a blend space travels slower than its parameter)
    sp = demo.space
    strides = np.array([GAIT[m.set_name].speed * GAIT[m.set_name].period for m in sp.motions])
    w = sp.weights(v)
    rate = (w @ strides) / (w @ sp.durations)
    step = np.diff(d) * 10
    moving = (v[1:] > 0.5) & (np.abs(np.diff(v)) < 0.2)  # the 10 Hz trapezoid is off while it accelerates hard
    assert moving.sum() > 80
    np.testing.assert_allclose(step[moving], 0.5 * (rate[1:] + rate[:-1])[moving], rtol=0.03)
    # it runs on the straights and walks in the bends
    w = f.data["weights"]
    assert w[:, 2].max() > 0.6 and (v > 0).any() and v.max() > 3.0
    assert d[-1] > 20.0


def test_feet_planted_on_the_rolling_ground(frames):
    demo, f = frames
    model = f.data["model"]  # world matrices of every joint
    sk = demo.animator.skeleton
    feet = [sk.index("L_Foot"), sk.index("R_Foot")]
    ank = model[:, feet, 3, :3]
    clearance = ank[..., 1] - ground_height(ank[..., 0], ank[..., 2])
    # the lower ankle of each frame sits at the clip's flat-ground ankle height (0.09 m) above the ground under it
    low = clearance.min(axis=1)
    walking = (f.data["speed"][:, 0] > 0.2) & (f.data["weights"][:, 2] < 0.3)  # no flight phase
    assert walking.sum() > 30
    np.testing.assert_allclose(low[walking], 0.09, atol=0.02)
    assert clearance.min() > 0.06


def test_ik_key_changes_the_pose():
    demo = get("locomotion")(None)
    demo.snapshot(3.0)
    a = demo.poses(3.0)["model"].copy()
    demo.on_key("i")
    demo.snapshot(3.0)
    b = demo.poses(3.0)["model"]
    assert np.abs(a - b).max() > 1e-3
