"""The book's solver reproduced (spec ch07 §4, book mode) next to kinema's."""

import numpy as np
import pytest

from kinema.math import mat4
from kinema.physics import Colliders, World, box
from kinema.physics.book import BookRagdoll
from kinema.physics.ragdoll import Ragdoll, RagdollTemplate
from kinema.scene import FrameHierarchy, Scene


def _template(shapes, frame_local, body_centres):
    n = len(shapes)
    frames = FrameHierarchy([f"b{i}" for i in range(n)], np.arange(n) - 1, np.stack([mat4.translation(p) for p in frame_local]))
    scene = Scene(frames, [])
    offsets = np.stack([mat4.translation(c) for c in body_centres])
    masses = np.array([s.mass_inertia(1.0)[0] for s in shapes])
    return RagdollTemplate(scene, np.arange(n), shapes, offsets, np.arange(n) - 1, masses, 1.0, 1.0, frames.model(), [f"b{i}" for i in range(n)])


def test_book_free_fall_is_explicit_euler():
    t = _template([box((1, 1, 1))], [(0, 20, 0)], [(0, 0, 0)])
    b = BookRagdoll(t)
    b.resolve(1.0, c_lin=0.0, c_ang=0.0, gravity=(0, -9.8, 0))  # 100 slices of 10 ms
    assert b.c[0, 1] == pytest.approx(20 - 9.8 * 1e-4 * 100 * 99 / 2, abs=1e-9)  # 15.149
    assert b.v[0, 1] == pytest.approx(-9.8, abs=1e-12)


def test_book_limb_sinks_into_the_floor_kinema_does_not():
    # spec test 23: a 2×1×2 root with a 1×2×1 child hanging straight down, dropped on the floor
    t = _template([box((2, 1, 2)), box((1, 2, 1))], [(0, 0.5, 0), (0, -0.5, 0)], [(0, 0, 0), (0, -1, 0)])
    drop = mat4.translation([0, 2.5, 0])
    col = Colliders()
    col.add_plane()
    b = BookRagdoll(t, placement=drop)
    for _ in range(600):
        b.resolve(1 / 60, colliders=col)
    assert b.lowest_corner() < -1.5  # the joint snap wins over the floor: the child ends 2 m under it
    assert b.joint_gaps().max() < 1e-9  # ... and the joint is exact (spec test 15, book)
    w = World(dt=1 / 60, substeps=8, iterations=2)
    w.add_plane()
    doll = Ragdoll(w, t, placement=drop)
    for _ in range(600):
        w.step(1)
        assert w.lowest_point().min() > -0.01
    assert doll.joint_gaps().max() < 1e-3
    assert w.bodies.x[1, 1] > 0.4  # the child toppled and lies beside the root


def test_kinema_recovers_a_doll_started_inside_the_floor():
    # the same doll placed as the book places it (child 2 m deep): pushed out at a bounded speed
    t = _template([box((2, 1, 2)), box((1, 2, 1))], [(0, 0.5, 0), (0, -0.5, 0)], [(0, 0, 0), (0, -1, 0)])
    w = World(dt=1 / 60, substeps=8, iterations=2)
    w.add_plane()
    Ragdoll(w, t)
    w.step(300)
    assert w.lowest_point().min() > -0.01  # out within 5 s
    w.step(600)
    assert np.abs(w.bodies.v).max() < 0.1  # and settled


def test_book_inertia_is_twelve_times_too_large():
    t = _template([box((2, 1, 3))], [(0, 0, 0)], [(0, 0, 0)])
    b = BookRagdoll(t)
    mass = 6.0
    np.testing.assert_allclose(1 / b.inv_inertia[0], [mass * 10, mass * 13, mass * 5])
