"""The ch. 12 demos, GL-free: the CD's setup, the ducking rule against the chopper's path, the
rotor wash following it, determinism; on the CD data and on the built-in fallback."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import shared_path
from kinema.demos import get
from kinema.demos.chapter12 import PEOPLE1, PEOPLE2, SMOKE, TREE1, TREE3, bystanders
from kinema.particles import book


def test_bystanders_follow_the_cd_setup():
    pos, size, kind = bystanders(0)
    assert len(pos) == 100
    trees = (kind >= TREE1) & (kind <= TREE3)
    assert trees.sum() == 50 and (kind == PEOPLE1).sum() == 50
    np.testing.assert_array_equal(kind[trees][:6], [1, 2, 3, 1, 2, 3])
    np.testing.assert_allclose(pos[:, 1] - size / 2, 0.0)                 # bottoms on the ground
    assert (np.hypot(pos[:, 0], pos[:, 2]) < 400).all()
    assert set(size[trees]) == {50.0} and set(size[~trees]) == {15.0}


@pytest.mark.parametrize("name", ["particles", "particlesvs"])
def test_demo_on_builtin_assets(name, tmp_path):
    demo = get(name)(data_dir=tmp_path)            # a folder without the CD data
    assert demo.source == "built-in assets" and demo.audio_track() is None
    _check(demo)


@pytest.mark.shared
def test_demo_on_the_cd_data():
    cd = shared_path("book", "cd")
    demo = get("particles")(data_dir=cd)
    assert demo.source == "Chap12/Data"
    assert demo.audio_track() is not None and demo.audio_track().name.lower() == "chopper.wav" and demo.audio_loop
    assert len(demo.meshes["chopper"]) == 8 and demo.images[TREE1].shape[2] == 4
    _check(demo)


def _check(demo):
    ducked = 0
    for t in np.arange(0.0, 12.0, 0.5):
        snap = demo.snapshot(float(t))
        pool = demo.system.pool
        chopper = book.chopper_position(t * 1000, (0, 50, 0))
        people = pool.live("pos")[np.isin(pool.live("kind"), [PEOPLE1, PEOPLE2])]
        kinds = pool.live("kind")[np.isin(pool.live("kind"), [PEOPLE1, PEOPLE2])]
        assert len(people) == 50
        # The behaviour ran at the last fixed step, whose time is within one step of t.
        step_pos = book.chopper_position(demo.system.time * 1000, (0, 50, 0))
        np.testing.assert_array_equal(kinds == PEOPLE2, book.ducking(people[:, [0, 2]], step_pos[[0, 2]]))
        ducked += int((kinds == PEOPLE2).sum())
        smoke = pool.live("pos")[pool.live("kind") == SMOKE]
        if t >= 1.5:
            assert 12 <= len(smoke) <= 18                         # 15.15 puffs/s living 1 s
            d = np.hypot(smoke[:, 0] - chopper[0], smoke[:, 2] - chopper[2])
            assert d.max() < 2 + 20 + 40                         # blown out of the ring under the chopper
        assert snap.camera.eye[1] == 80 and snap.camera.eye[2] == pytest.approx(chopper[2] - 150)
        assert {b.method for b in snap.particles} == {demo.method}
        assert all(b.color_key and b.image is not None for b in snap.particles)
        assert [b.blend for b in snap.particles][-1] == ("additive" if len(smoke) else "alpha")
        assert np.isfinite(np.concatenate([b.positions for b in snap.particles])).all()
    assert ducked > 0                                              # the chopper passes over someone
    # Deterministic, and going back in time replays from the start.
    a = demo.snapshot(3.0).particles[-1].positions.copy()
    b = demo.snapshot(3.0).particles[-1].positions
    np.testing.assert_array_equal(a, b)
    other = type(demo)(data_dir=demo.data_dir)
    np.testing.assert_array_equal(other.snapshot(3.0).particles[-1].positions, a)
    demo.on_key("m")
    assert demo.snapshot(3.0).particles[0].method != other.method
    assert all(b.axis is None for b in demo.snapshot(3.0).particles)
    demo.on_key("u")
    axes = [b.axis for b in demo.snapshot(3.0).particles]
    assert axes[:-1] == [(0.0, 1.0, 0.0)] * (len(axes) - 1) and axes[-1] is None     # not the dust
