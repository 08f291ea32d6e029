"""The spec's chapter-12 acceptance numbers (ch12-14.md §6, items 1-13), worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.math import mat4
from kinema.particles import Kind, ParticlePool, book


def test_quad_corners_size_10():  # §6.1
    np.testing.assert_array_equal(book.quad_corners(10.0), [[-5, 5, 0], [5, 5, 0], [-5, -5, 0], [5, -5, 0]])
    np.testing.assert_array_equal(book.quad_uvs(), [[0, 0], [1, 0], [0, 1], [1, 1]])
    np.testing.assert_array_equal(book.quad_corners(20, 50)[[0, 3]], [[-10, 25, 0], [10, -25, 0]])


def _views(n=20, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eye = rng.uniform(-100, 100, 3)
        at = eye + rng.standard_normal(3) * 30
        yield mat4.look_at_lh(eye, at, (0, 1, 0)), rng.uniform(-50, 50, 3), float(rng.uniform(1, 30))


def test_billboard_faces_the_camera():  # §6.2
    for view, pos, size in _views():
        c = book.billboard_corners(view, pos, size)
        right = view[:3, 0] / np.linalg.norm(view[:3, 0])
        up = view[:3, 1] / np.linalg.norm(view[:3, 1])
        expect = pos + book.quad_corners(size)[:, :1] * right + book.quad_corners(size)[:, 1:2] * up
        np.testing.assert_allclose(c, expect, atol=1e-5)
        vs = np.c_[c, np.ones(4)] @ view
        assert np.ptp(vs[:, 2]) < 1e-6 * max(1.0, abs(vs[0, 2]))           # same view depth
        np.testing.assert_allclose(np.linalg.norm(vs[1, :3] - vs[0, :3]), size, rtol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(vs[0, :3] - vs[2, :3]), size, rtol=1e-9)
        n = np.cross(vs[1, :3] - vs[0, :3], vs[2, :3] - vs[0, :3])
        np.testing.assert_allclose(np.abs(n / np.linalg.norm(n)), [0, 0, 1], atol=1e-9)  # parallel to the view axis


def test_shader_path_equals_inverse_view_path():  # §6.3
    for view, pos, size in _views():
        vp = view @ mat4.perspective_fov_lh(math.pi / 4, 4 / 3, 1, 1000)
        a = np.c_[book.billboard_corners(view, pos, size), np.ones(4)] @ vp
        b = np.c_[book.shader_corners(view, pos, size), np.ones(4)] @ vp
        np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(a).max())


def test_index_buffer():  # §6.4
    ib = book.index_buffer(4)
    assert len(ib) == 24 and ib.max() == 15 and ib.dtype == np.uint16
    np.testing.assert_array_equal(ib[:12], [0, 1, 2, 3, 2, 1, 4, 5, 6, 7, 6, 5])
    # Both triangles of a particle wind the same way on screen (corners TL, TR, BL, BR).
    c = book.quad_corners(2)
    tri = ib[:6].reshape(2, 3)
    area = [np.cross(c[t[1]] - c[t[0]], c[t[2]] - c[t[0]])[2] for t in tri]
    assert np.sign(area[0]) == np.sign(area[1]) != 0
    with pytest.raises(ValueError):
        book.index_buffer(16385)


def test_byte_layouts():  # §6.5
    assert book.QUAD_VERTEX.itemsize == 24 and 4 * book.QUAD_VERTEX.itemsize == 96
    assert book.POINT_VERTEX.itemsize == 20
    assert book.SHADER_VERTEX.itemsize == 32
    assert [book.SHADER_VERTEX.fields[f][1] for f in ("pos", "offset", "diffuse", "uv")] == [0, 12, 20, 24]


def test_batching():  # §6.6
    draws = book.batches(np.zeros(100), 6, 32)
    assert [n for _, n in draws] == [32, 32, 32, 4]
    assert [4 * n for _, n in draws] == [128, 128, 128, 16]
    kinds = [1] * 10 + [4] * 5
    assert book.batches(kinds, 6, 32) == [(1, 10), (4, 5)]


@pytest.mark.parametrize("stable", [True, False])
def test_life_steps_and_removal(stable):  # §6.7
    pool = ParticlePool(8, [Kind("a")], stable=stable)
    pool.add(0, [[0, 0, 0]], life=1.0)
    pool.add(0, [[1, 0, 0]], life=0.0)            # immortal
    remaining = []
    for _ in range(3):
        pool.step(0.4)
        mortal = pool.life[: pool.count] > 0
        remaining.append(pool.life[: pool.count][mortal] - pool.age[: pool.count][mortal])
    np.testing.assert_allclose(remaining[0], [0.6], atol=1e-6)
    np.testing.assert_allclose(remaining[1], [0.2], atol=1e-6)
    assert len(remaining[2]) == 0 and pool.count == 1 and pool.pos[0, 0] == 1.0
    pool.step(1.0, steps=1000)
    assert pool.count == 1
    # Head, middle and tail expire: the rest survive (in order for a stable pool: the linked list
    # "stays well linked"); explicit removal by mask is always stable.
    for gone in ([0], [2], [4], [0, 2, 4], [3, 4], [0, 1, 2, 3, 4]):
        p = ParticlePool(8, [Kind("a")], stable=stable)
        p.add(0, np.arange(5)[:, None] * [1.0, 0, 0], life=[0.5 if i in gone else 0.0 for i in range(5)])
        assert p.step(0.5) == len(gone)
        left = p.pos[: p.count, 0]
        keep = [i for i in range(5) if i not in gone]
        np.testing.assert_array_equal(left if stable else np.sort(left), keep)
        q = ParticlePool(8, [Kind("a")], stable=stable)
        q.add(0, np.arange(5)[:, None] * [1.0, 0, 0])
        mask = np.zeros(5, bool)
        mask[gone] = True
        assert q.remove(mask) == len(gone)
        np.testing.assert_array_equal(q.pos[: q.count, 0], keep)


def test_motion():  # §6.8
    pool = ParticlePool(2, [Kind("a")])
    pool.add(0, [0, 0, 0], vel=(20, 0, 0))
    pool.step(0.066)
    assert pool.pos[0, 0] == pytest.approx(1.32, abs=1e-5)
    g = ParticlePool(2, [Kind("g", accel=tuple(book.accel_from_book((0, -0.02, 0))))])
    g.add(0, [0, 0, 0])
    g.step(0.050)
    assert g.vel[0, 1] == pytest.approx(-1.0, abs=1e-6)


def test_smoke_timer():  # §6.9
    for frame, period in ((16, 80), (17, 68)):
        timer = book.SmokeTimer()
        emits = [t for t in range(frame, 2000, frame) if timer.update(frame)]
        assert emits[0] == period
        assert np.all(np.diff(emits) == period)
    # A puff lives 1000 ms and moves 20 units in xz.
    pool = ParticlePool(4, [Kind("smoke")])
    r = 0.7
    pool.add(0, [0, 5, 0], vel=(math.cos(r) * 20, 0, math.sin(r) * 20), life=1.0)
    for _ in range(99):
        pool.step(0.010)
    assert pool.count == 1
    assert np.hypot(pool.pos[0, 0], pool.pos[0, 2]) == pytest.approx(19.8, abs=1e-3)
    pool.step(0.010)
    assert pool.count == 0


def test_ducking():  # §6.10
    assert book.ducking([39.99, 0], [0, 0])
    assert not book.ducking([40.0, 0], [0, 0])
    pool = ParticlePool(4, [Kind("stand"), Kind("duck")])
    pool.add(0, [[39.99, 7.5, 0], [40.0, 7.5, 0], [0, 500, 0]])
    assert pool.switch_near((0, 50, 0), 40.0, 0, 1) == 2        # y is ignored
    np.testing.assert_array_equal(pool.kind[:3], [1, 0, 1])


def test_chopper_circle():  # §6.11
    pos = np.array([0.0, 0.0, 0.0])
    xs = []
    for t in range(0, 60000):
        pos, _ = book.chopper_step(pos, t, 1.0)
        if t % 1000 == 0:
            xs.append(pos.copy())
    xs = np.array(xs)
    r = np.hypot(xs[:, 0], xs[:, 2] + 5000 / 30)
    np.testing.assert_allclose(r, 166.67, atol=0.1)
    np.testing.assert_allclose(book.chopper_position(30000.0, (0, 0, 0))[[0, 2]],
                               [5000 / 30 * math.sin(6), 5000 / 30 * (math.cos(6) - 1)])


def test_alpha_test_color_key_and_blends():  # §6.12, §6.13
    assert not book.alpha_test(7) and book.alpha_test(8)
    img = np.array([[[0, 0, 0], [1, 0, 0]]], np.uint8)
    keyed = book.color_key(img)
    assert keyed[0, 0, 3] == 0 and keyed[0, 1, 3] == 255
    assert book.blend_additive(0.3, 0.5) == pytest.approx(0.8)
    assert book.blend_additive(0.7, 0.5) == 1.0
    assert book.blend_book(0.5, 0.5) == pytest.approx(0.5)   # src² + dst², not src + dst
