"""Blending: T11 single-set blend == update, T12 additive (book) blending, normalised, additive layers, masks."""

import numpy as np
import pytest

from kinema.anim import SceneAnimator
from kinema.assets import character
from kinema.math import mat4
from kinema.scene import Animation

from .scenes import chain, rot_y_quat, scene, set_of, track


@pytest.fixture(scope="module")
def walker():
    return SceneAnimator(character())


@pytest.mark.parametrize("t", [0.0, 0.37, 1.9])
def test_t11_blend_equals_update(walker, t):
    for name in ("walk", "wave"):
        up = walker.evaluate(t, name)
        for mode in ("book", "normalized"):
            bl = walker.evaluate_blend(t, {name: 1.0}, mode=mode)
            np.testing.assert_allclose(bl.local, up.local, atol=1e-6)


def test_t11_bones_outside_the_set_keep_rest():
    fr = chain([mat4.translation([0, 1, 0]), mat4.translation([0, 2, 0])], names=["a", "b"])
    s = set_of("s", Animation("a", rotation=track([0, 10], [rot_y_quat(0), rot_y_quat(40)])))
    an = SceneAnimator(scene(fr, [], [s]))
    p = an.blend_ticks(5, {"s": 1.0})
    np.testing.assert_array_equal(p.local[1], fr.local[1])


def _t12():
    fr = chain([np.eye(4)], names=["bone"])
    R = mat4.rotation_y(np.pi / 2)
    B = mat4.rotation_x(0.3) @ mat4.translation([1, 2, 3])
    sa = set_of("A", Animation("bone", matrix=track([0], [R])))
    sb = set_of("B", Animation("bone", matrix=track([0], [B])))
    return SceneAnimator(scene(fr, [], [sa, sb])), R, B


def test_t12_book_difference_blending():
    an, R, B = _t12()
    np.testing.assert_allclose(an.blend_ticks(0, {"A": 0.5}).local[0], np.eye(4) + 0.5 * (R - np.eye(4)), atol=1e-12)
    np.testing.assert_allclose(an.blend_ticks(0, {"A": 0.3, "B": 0.7}).local[0], 0.3 * R + 0.7 * B, atol=1e-12)
    np.testing.assert_allclose(an.blend_ticks(0, {"A": 1.0, "B": 1.0}).local[0], R + B - np.eye(4), atol=1e-12)


def test_t12_disjoint_sets_commute():
    fr = chain([np.eye(4), mat4.translation([1, 0, 0])], names=["a", "b"])
    s1 = set_of("one", Animation("a", matrix=track([0], [mat4.rotation_z(0.4)])))
    s2 = set_of("two", Animation("b", matrix=track([0], [mat4.rotation_x(0.9)])))
    an = SceneAnimator(scene(fr, [], [s1, s2]))
    p12 = an.blend_ticks(0, {"one": 0.6, "two": 1.0})
    p21 = an.blend_ticks(0, {"two": 1.0, "one": 0.6})
    np.testing.assert_allclose(p12.local, p21.local, atol=1e-15)


def test_normalized_blend_is_rigid_and_normalises():
    an, R, B = _t12()
    p = an.blend_ticks(0, {"A": 0.5, "B": 0.5}, mode="normalized")
    m = p.local[0, :3, :3]
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(p.local[0, 3, :3], 0.5 * B[3, :3], atol=1e-12)
    # weights 2 + 2 behave as 0.5 + 0.5, and the report says the sum was 4
    q = an.blend_ticks(0, {"A": 2.0, "B": 2.0}, mode="normalized")
    np.testing.assert_allclose(q.local, p.local, atol=1e-12)
    assert q.weight_sum[0] == pytest.approx(4.0)
    # a weight below 1 mixes in the rest pose: half way to RotationY(90°) is RotationY(45°)
    h = an.blend_ticks(0, {"A": 0.5}, mode="normalized")
    np.testing.assert_allclose(h.local[0], mat4.rotation_y(np.pi / 4), atol=1e-12)


def test_two_weights_summing_to_one_crossfade(walker):
    # the matrix cross-fade of the book: w·A + (1 - w)·B for bones both sets drive
    t = 0.4
    a = walker.evaluate(t, "walk").local
    b = walker.evaluate(t, "wave").local
    p = walker.evaluate_blend(t, {"walk": 0.25, "wave": 0.75}, mode="book").local
    np.testing.assert_allclose(p, 0.25 * a + 0.75 * b, atol=1e-12)


def test_masks_partial_body(walker):
    sk = walker.skeleton
    upper = sk.mask(["Spine"])
    lower = 1.0 - upper
    t = 0.6
    p = walker.evaluate_blend(t, {"walk": 1.0, "wave": 1.0}, masks={"walk": lower, "wave": upper})
    wave = walker.evaluate(t, "wave").local
    walk = walker.evaluate(t, "walk").local
    up = np.flatnonzero(upper)
    lo = [i for i in np.flatnonzero(lower) if walker.clip("walk").joint_mask[i]]
    np.testing.assert_allclose(p.local[up], wave[up], atol=1e-12)
    np.testing.assert_allclose(p.local[lo], walk[lo], atol=1e-12)


def test_additive_layer():
    fr = chain([np.eye(4)], names=["bone"])
    base = set_of("base", Animation("bone", rotation=track([0], [rot_y_quat(30)]), position=track([0], [[1, 0, 0]])))
    add = set_of("nod", Animation("bone", rotation=track([0], [rot_y_quat(20)]), position=track([0], [[0, 2, 0]])))
    an = SceneAnimator(scene(fr, [], [base, add]))
    p = an.blend_ticks(0, {"base": 1.0}, mode="normalized", additive={"nod": 0.5})
    np.testing.assert_allclose(p.local[0, :3, :3], mat4.rotation_y(np.radians(40))[:3, :3], atol=1e-12)
    np.testing.assert_allclose(p.local[0, 3, :3], [1, 1, 0], atol=1e-12)
    # relative to a reference pose equal to the additive clip itself, it adds nothing
    ref = an.evaluate_ticks(0, "nod").local
    q = an.blend_ticks(0, {"base": 1.0}, mode="normalized", additive={"nod": 1.0}, reference=ref)
    np.testing.assert_allclose(q.local, an.evaluate_ticks(0, "base").local, atol=1e-12)


def test_per_set_times_and_batched_weights(walker):
    p = walker.evaluate_blend({"walk": 0.2, "wave": 1.1}, {"walk": 0.5, "wave": 0.5}, mode="book")
    exp = 0.5 * walker.evaluate(0.2, "walk").local + 0.5 * walker.evaluate(1.1, "wave").local
    np.testing.assert_allclose(p.local, exp, atol=1e-12)
    ts = np.array([0.1, 0.5, 0.9])
    batch = walker.evaluate_blend(ts, {"walk": 0.7, "wave": 0.3})
    for i, t in enumerate(ts):
        np.testing.assert_allclose(batch.model[i], walker.evaluate_blend(t, {"walk": 0.7, "wave": 0.3}).model, atol=1e-12)
