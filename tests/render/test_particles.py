"""Particles on the GPU: the three drawing paths agree, sizes are the projected ones, the book's
colour key, alpha test and blend modes, back-to-front sorting and soft depth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.assets.props import ground
from kinema.scene import Camera, Drawable, ParticleBatch, Snapshot

pytestmark = pytest.mark.gl

METHODS = ("instanced", "points", "cpu")
SIZE = (200, 150)


def _cam():
    return Camera(eye=np.array([4.0, 3.0, -12.0]), target=np.array([0.5, 0.5, 0.0]), near=0.5, far=100.0)


def _project(cam, p, size):
    """Pixel centre (x right, y down) and pixel side of a particle of world size ``size`` at ``p``."""
    v = cam.view()
    proj = cam.projection(SIZE[0] / SIZE[1])
    c = np.append(p, 1.0) @ v @ proj
    ndc = c[:2] / c[3]
    px = ((ndc[0] + 1) / 2 * SIZE[0], (1 - ndc[1]) / 2 * SIZE[1])
    return px, size * proj[1, 1] * SIZE[1] / 2 / c[3]


def _render(make_renderer, batches, drawables=(), background=(0.0, 0.0, 0.0), cam=None, samples=0):
    r = make_renderer(SIZE, samples=samples)
    return r.render_image(Snapshot(list(drawables), cam or _cam(), background=background, particles=batches)).astype(np.int32)


def test_one_particle_is_a_camera_facing_square_of_the_projected_size(make_renderer):
    cam = _cam()
    for p, size in (((0.5, 0.5, 0.0), 2.0), ((-2.0, 1.0, 5.0), 3.0), ((1.5, -0.5, -3.0), 0.7)):
        (cx, cy), side = _project(cam, np.array(p), size)
        for m in METHODS:
            img = _render(make_renderer, [ParticleBatch(np.array([p]), np.array([size]), np.ones((1, 4)), method=m)], cam=cam)
            ys, xs = np.nonzero(img[..., 0] > 127)
            w, h = xs.max() - xs.min() + 1, ys.max() - ys.min() + 1
            assert abs(w - side) <= 1 and abs(h - side) <= 1, (m, p, w, h, side)
            assert abs((xs.min() + xs.max() + 1) / 2 - cx) <= 1 and abs((ys.min() + ys.max() + 1) / 2 - cy) <= 1
            # A filled axis-aligned square: the camera-facing quad has no perspective skew.
            assert len(xs) >= (w - 1) * (h - 1)
            assert len(xs) <= w * h


def _texture():
    """A 32x32 RGB image: a coloured disc on opaque black (the book's keyed particle textures)."""
    y, x = np.mgrid[0:32, 0:32]
    img = np.zeros((32, 32, 3), np.uint8)
    disc = (x - 15.5) ** 2 + (y - 15.5) ** 2 < 14**2
    img[disc] = np.stack([x[disc] * 8, y[disc] * 8, np.full(disc.sum(), 200)], axis=1)
    return img


def _scene(method, seed=1):
    rng = np.random.default_rng(seed)
    n = 60
    pos = rng.uniform([-4, -2, -3], [4, 3, 6], (n, 3))
    tex = _texture()
    return [
        ParticleBatch(pos[:20], rng.uniform(0.5, 1.5, 20), np.c_[rng.uniform(0.3, 1, (20, 3)), np.ones(20)], image=tex, color_key=True, method=method),
        ParticleBatch(pos[20:40], rng.uniform(0.5, 1.5, 20), np.c_[rng.uniform(0.3, 1, (20, 3)), rng.uniform(0.3, 0.9, 20)], image=tex, blend="alpha", method=method,
                      rotations=rng.uniform(0, math.pi, 20)),
        ParticleBatch(pos[40:], rng.uniform(0.5, 1.5, 20), np.c_[rng.uniform(0.1, 0.4, (20, 3)), np.ones(20)], image=tex, blend="additive", color_key=True, method=method),
    ]


def test_the_three_paths_give_the_same_picture(make_renderer):
    imgs = {m: _render(make_renderer, _scene(m), drawables=[Drawable(ground(12, 4).meshes[0])], background=(0.1, 0.1, 0.3)) for m in METHODS}
    base = imgs["instanced"]
    assert (np.abs(base - _render(make_renderer, [], drawables=[Drawable(ground(12, 4).meshes[0])], background=(0.1, 0.1, 0.3))) > 8).mean() > 0.05
    for m in ("points", "cpu"):
        diff = np.abs(imgs[m] - base).max(axis=2)
        # Same rasterisation up to the odd edge pixel (points interpolate uv from gl_PointCoord).
        assert (diff > 24).mean() < 0.004, (m, (diff > 24).mean())
        assert diff.mean() < 0.6, (m, diff.mean())


def test_color_key_removes_black_texels(make_renderer):
    tex = _texture()
    for m in METHODS:
        keyed = _render(make_renderer, [ParticleBatch(np.array([[0.5, 0.5, 0]]), np.array([4.0]), np.ones((1, 4)), image=tex, color_key=True, method=m)], background=(0.0, 1.0, 0.0))
        plain = _render(make_renderer, [ParticleBatch(np.array([[0.5, 0.5, 0]]), np.array([4.0]), np.ones((1, 4)), image=tex, color_key=False, method=m)], background=(0.0, 1.0, 0.0))
        (cx, cy), side = _project(_cam(), np.array([0.5, 0.5, 0]), 4.0)
        corner = (int(cy - side * 0.45), int(cx - side * 0.45))     # black texel of the image
        centre = (int(cy), int(cx))
        assert tuple(keyed[corner]) == (0, 255, 0), m                 # keyed: the background shows
        assert tuple(plain[corner]) == (0, 0, 0), m                   # not keyed: drawn black
        assert keyed[centre][2] > 150 and tuple(keyed[centre]) == tuple(plain[centre])


def test_alpha_test_and_additive_blend(make_renderer):
    def one(alpha, color=1.0, blend="additive", bg=(0.0, 0.0, 0.0), m="instanced"):
        b = ParticleBatch(np.array([[0.5, 0.5, 0]]), np.array([3.0]), np.array([[color, color, color, alpha]]), blend=blend, method=m)
        img = _render(make_renderer, [b], background=bg)
        (cx, cy), _ = _project(_cam(), np.array([0.5, 0.5, 0]), 3.0)
        return img[int(cy), int(cx)]

    for m in METHODS:
        assert tuple(one(7 / 255, m=m)) == (0, 0, 0)                   # alpha 7 discarded
        assert one(8 / 255, m=m)[0] == 8                               # alpha 8 kept (adds 8/255)
        # ONE, ONE for opaque texels: 0.3 + 0.5 = 0.8, and clamped at 1.
        assert abs(int(one(1.0, 0.5, bg=(0.3, 0.3, 0.3), m=m)[0]) - round(0.8 * 255)) <= 1
        assert one(1.0, 0.8, bg=(0.7, 0.7, 0.7), m=m)[0] == 255


def test_alpha_particles_are_sorted_back_to_front(make_renderer):
    near = ([0.5, 0.5, -2.0], [1.0, 0.0, 0.0, 0.5], 2.0)
    far = ([0.5, 0.5, 3.0], [0.0, 0.0, 1.0, 0.5], 6.0)
    (cx, cy), _ = _project(_cam(), np.array(near[0]), 2.0)
    for m in METHODS:
        pics = []
        for order in ((near, far), (far, near)):
            pos = np.array([o[0] for o in order])
            col = np.array([o[1] for o in order])
            sizes = np.array([o[2] for o in order])
            pics.append(_render(make_renderer, [ParticleBatch(pos, sizes, col, blend="alpha", method=m)]))
        np.testing.assert_array_equal(pics[0], pics[1])
        # far over black, then near over that: red 0.5, blue 0.25.
        np.testing.assert_allclose(pics[0][int(cy), int(cx)], [128, 0, 64], atol=2)


@pytest.mark.parametrize("samples", [0, 4])
def test_particles_are_depth_tested_and_soft_depth_fades_at_the_ground(make_renderer, samples):
    floor = Drawable(ground(40, 2).meshes[0])
    cam = Camera(eye=np.array([0.0, 2.0, -10.0]), target=np.array([0.0, 1.0, 0.0]), near=0.5, far=100.0)
    under = ParticleBatch(np.array([[0.0, -3.0, 0.0]]), np.array([2.0]), np.ones((1, 4)), method="instanced")
    img_floor = _render(make_renderer, [], drawables=[floor], cam=cam, samples=samples)
    np.testing.assert_array_equal(_render(make_renderer, [under], drawables=[floor], cam=cam, samples=samples), img_floor)
    for m in METHODS:
        hard = ParticleBatch(np.array([[0.0, 0.5, 0.0]]), np.array([3.0]), np.array([[1.0, 0.2, 0.2, 1.0]]), method=m)
        soft = ParticleBatch(hard.positions, hard.sizes, hard.colors, method=m, soft_depth=2.0)
        a = _render(make_renderer, [hard], drawables=[floor], cam=cam, samples=samples)
        b = _render(make_renderer, [soft], drawables=[floor], cam=cam, samples=samples)
        red_a, red_b = a[..., 0] - img_floor[..., 0], b[..., 0] - img_floor[..., 0]
        ys, xs = np.nonzero(red_a > 100)
        low, high = ys.max() - 1, ys.min() + 1                        # rows just above the ground, and the top
        col = int(np.median(xs))
        assert red_b[high, col] > 0.6 * red_a[high, col], m            # far from the floor: nearly unchanged
        assert red_b[low, col] < 0.25 * red_a[low, col], m             # where it meets the floor: faded out


def test_points_too_big_for_the_driver_fall_back_to_quads(make_renderer):
    b = ParticleBatch(np.array([[0.5, 0.5, 0]]), np.array([30.0]), np.ones((1, 4)), method="points")
    r = make_renderer(SIZE)
    img = _render(make_renderer, [b])
    ref = _render(make_renderer, [ParticleBatch(b.positions, b.sizes, b.colors, method="instanced")])
    np.testing.assert_array_equal(img, ref)
    assert r._particles.fallbacks >= 1


def test_bad_batches_are_refused(make_renderer):
    with pytest.raises(ValueError, match="method"):
        _render(make_renderer, [ParticleBatch(np.zeros((1, 3)), np.ones(1), np.ones((1, 4)), method="sprites")])
    with pytest.raises(ValueError, match="blend"):
        _render(make_renderer, [ParticleBatch(np.zeros((1, 3)), np.ones(1), np.ones((1, 4)), blend="multiply")])
    with pytest.raises(ValueError, match="sizes"):
        _render(make_renderer, [ParticleBatch(np.zeros((3, 3)), np.ones(2), np.ones((3, 4)))])
    with pytest.raises(ValueError, match="positions"):
        _render(make_renderer, [ParticleBatch(np.zeros((3, 2)), np.ones(3), np.ones((3, 4)))])


@pytest.mark.parametrize("name", ["particles", "particlesvs"])
def test_demo_renders_through_the_cli(name, tmp_path, gl_context):
    """One moment of each demo on the built-in assets: trees (green), people (blue) and the sky."""
    from PIL import Image

    from kinema.cli import main

    out = tmp_path / "one.png"
    assert main(["demo", name, "--headless", "-o", str(out), "--time", "4", "--size", "160x120", "--samples", "0",
                 "--data", str(tmp_path)]) == 0
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    green = (img[..., 1] > img[..., 0] + 40) & (img[..., 1] > img[..., 2] + 40)
    blue = (img[..., 2] > img[..., 0] + 60) & (img[..., 2] > img[..., 1] + 60)
    assert green.mean() > 0.05 and blue.sum() > 5


def test_axis_billboards_stay_upright_and_the_paths_agree(make_renderer):
    from kinema.math import mat4
    from kinema.render.particles import billboard_axes, cpu_quads, instance_records

    cam = Camera(eye=np.array([3.0, 12.0, -9.0]), target=np.array([0.0, 0.0, 0.0]), near=0.5, far=100.0)  # looking down
    b = ParticleBatch(np.array([[0.0, 1.0, 0.0], [2.0, 1.5, 1.0]]), np.array([2.0, 1.0]), np.ones((2, 4)), axis=(0.0, 1.0, 0.0))
    q = cpu_quads(instance_records(b), cam.view(), b.axis)[:, :3].reshape(2, 4, 3)
    np.testing.assert_allclose(q[:, 0] - q[:, 2], [[0, 2, 0], [0, 1, 0]], atol=1e-6)   # top-left over bottom-left
    right, up = billboard_axes(cam.view(), (0, 1, 0))
    assert abs(right[1]) < 1e-12 and right @ (cam.target - cam.eye) == pytest.approx(0.0, abs=1e-9)  # turned about y only
    assert right @ mat4.inverse(cam.view())[0, :3] > 0.9                                            # still the camera's right
    # The spherical default tilts the same quad back toward the camera.
    tilt = cpu_quads(instance_records(b), cam.view())[:, :3].reshape(2, 4, 3)
    assert abs((tilt[0, 0] - tilt[0, 2])[2]) > 0.5
    imgs = {m: _render(make_renderer, [ParticleBatch(b.positions, b.sizes, b.colors, axis=b.axis, method=m)], cam=cam) for m in METHODS}
    assert (imgs["instanced"][..., 0] > 127).sum() > 100
    np.testing.assert_array_equal(imgs["points"], imgs["instanced"])                  # points fall back to quads
    assert (np.abs(imgs["cpu"] - imgs["instanced"]).max(axis=2) > 24).mean() < 0.002
    with pytest.raises(ValueError, match="axis"):
        billboard_axes(cam.view(), (0, 0, 0))
