"""The ragdoll demo's scene: long runs at the largest step, determinism, the demo itself."""

import numpy as np
import pytest

from kinema import demos
from kinema.assets import character
from kinema.demos.ragdoll import RagdollDemo, book_spheres, demo_world
from kinema.physics import MAX_DT, MAX_SUBSTEP
from kinema.physics.ragdoll import RagdollTemplate

LARGEST = dict(dt=MAX_DT, substeps=int(round(MAX_DT / MAX_SUBSTEP)))


def test_1e5_steps_at_the_largest_step_no_nan_no_sinking_deterministic():
    t = RagdollTemplate.from_scene(character())
    world, doll, _ = demo_world(t, seed=3, config=LARGEST)
    lowest = np.inf
    state_1e4 = None
    for k in range(1, 100_001):
        world.step(1)
        lowest = min(lowest, float(world.lowest_point().min()))
        if k == 10_000:
            state_1e4 = world.bodies.state().copy()
    s = world.bodies.state()
    assert np.isfinite(s).all()
    assert lowest > -0.01  # no body below the ground by more than 1 cm, after any step
    # same seed, same result: a second world replays the first 10^4 steps bit for bit
    again, _, _ = demo_world(t, seed=3, config=LARGEST)
    again.step(10_000)
    assert np.array_equal(again.bodies.state(), state_1e4)
    assert doll.joint_gaps().max() < 0.01


def test_demo_scene_settles_spec_test_24():
    t = RagdollTemplate.from_scene(character())
    world, doll, _ = demo_world(t, seed=0)
    worst_gap, lowest = 0.0, np.inf
    for _ in range(600):  # 10 s at 60 Hz
        world.step(1)
        worst_gap = max(worst_gap, float(doll.joint_gaps().max()))
        lowest = min(lowest, float(world.bodies.x[doll.bodies, 1].min()))
    assert np.isfinite(world.bodies.state()).all()
    assert lowest > -0.05
    # joints stretch a little during the hardest impacts (limbs wedged between spheres and the
    # ground: the ground wins), then close (measured: 4-6 mm worst, seeds 0-2)
    assert worst_gap < 0.015
    assert doll.joint_gaps().max() < 1e-3
    assert np.linalg.norm(world.bodies.v[doll.bodies[0]]) < 0.05


def test_book_spheres_follow_the_book_ranges():
    s = book_spheres(5)
    assert s.shape == (15, 4)
    assert s[:, 0].min() >= -10 and s[:, 0].max() <= 9 and s[:, 1].min() >= 0 and s[:, 1].max() <= 19
    assert set(np.unique(s[:, 3])) <= {1, 2, 3, 4, 5}
    assert np.array_equal(book_spheres(5), s)


def test_demo_runs_headless_with_keys(tmp_path):
    d = RagdollDemo(tmp_path)  # no book data there: the built-in character
    assert d.source == "built-in character"
    frames = demos.run_headless(d, 2.0, 15, keys_at={0.6: "k", 1.0: "b", 1.5: "r"})
    assert frames.data["bodies"].shape == (30, len(d.template), 4, 4)
    assert frames.data["local"].shape == (30, len(d.scene.frames), 4, 4)
    assert np.isfinite(frames.data["bodies"]).all()
    snap = d.snapshot(2.0)
    assert len(snap.drawables) == 1 + 15 + len(d.template)  # ground, spheres, boxes (key k)
    assert snap.text.startswith("book solver") and d.solver == "book"  # 'b' switched, 'r' kept it
    d.on_key("k")
    assert len(d.snapshot(2.1).drawables) == 1 + 15 + 1  # the skinned mesh


def test_demo_uses_the_cd_doll(shared):
    data = shared("book", "cd")
    d = RagdollDemo(data)
    assert d.source.endswith("ragdoll.x")
    d.snapshot(0.5)
    assert np.isfinite(d.body_matrices()).all()


def test_demo_walks_then_goes_limp_keeping_its_motion(tmp_path):
    d = RagdollDemo(tmp_path)
    d.on_key("a")
    d.snapshot(0.0)
    d.snapshot(d.walk_time - 0.1)
    assert d._walking
    hips_walk = d.body_matrices()[0, 3, :3].copy()
    d.snapshot(d.walk_time + 1 / 60)  # switched to rag doll one frame ago
    assert not d._walking
    v = d.world.bodies.v[d.doll.bodies[0]]
    assert v[2] == pytest.approx(-d.walk_speed, abs=0.3)  # still walking forward (-Z) at the switch
    assert np.linalg.norm(d.body_matrices()[0, 3, :3] - hips_walk) < 0.3
    d.snapshot(4.0)
    assert d.world.bodies.x[d.doll.bodies[0], 1] < 0.5  # it fell
    assert np.isfinite(d.world.bodies.state()).all()


def test_the_dropped_doll_ends_lying_on_the_ground(tmp_path):
    """The book's Ragdoll demo (ch. 7): dropped with a spin through the spheres, the doll comes to
    rest on the ground. After the demo's whole default run every body's centre is above the
    ground plane (y = 0) and below 0.4 m (lying, not standing: the hips start above 1 m), and
    nothing moves faster than 5 cm/s."""
    d = RagdollDemo(tmp_path)
    start = d.world.bodies.x[d.doll.bodies, 1].max()
    for t in np.arange(0.0, d.duration + 1e-9, 1 / 30):
        d.snapshot(float(t))
    x = d.world.bodies.x[d.doll.bodies]
    v = d.world.bodies.v[d.doll.bodies]
    assert start > 1.0
    assert 0.0 < x[:, 1].min() and x[:, 1].max() < 0.4, x[:, 1]
    assert np.abs(v).max() < 0.05
