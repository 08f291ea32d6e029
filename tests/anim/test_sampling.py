"""Key sampling: T6 search/lerp, T7 looping bounds, T8 matrix lerp, T9 slerp, T13 key composition, T15 names."""

import numpy as np
import pytest

from kinema.anim import SceneAnimator, bound_ticks
from kinema.math import mat4, quat
from kinema.scene import Animation

from .scenes import chain, rot_y_quat, scene, set_of, track


def _one_bone(*anims, tps=None, **opts):
    fr = chain([mat4.translation([7, 7, 7])], names=["bone"])
    return SceneAnimator(scene(fr, [], [set_of("s", *anims, tps=tps)]), **opts)


def test_t6_key_search_and_lerp():
    a = _one_bone(Animation("bone", position=track([0, 1000, 2000], [[0, 0, 0], [10, 0, 0], [10, 20, 0]])))
    for t, exp in [(500, [5, 0, 0]), (1000, [10, 0, 0]), (1500, [10, 10, 0])]:
        np.testing.assert_allclose(a.evaluate_ticks(t).local[0, 3, :3], exp, atol=1e-12)
    np.testing.assert_allclose(a.evaluate_ticks(2500, loop=False).local[0, 3, :3], [10, 20, 0], atol=1e-12)
    # the book's worked example: keys 500 / 1200, T = 648
    k = _one_bone(Animation("bone", position=track([500, 1200], [[0, 0, 0], [1, 0, 0]])))
    assert k.evaluate_ticks(648).local[0, 3, 0] == pytest.approx(0.2114286, abs=1e-7)


def test_t7_looping_bounds():
    L = 4960
    assert bound_ticks(4960, L, True) == 4960
    assert bound_ticks(4961, L, True) == 0
    assert bound_ticks(5000, L, True) == 39
    assert bound_ticks(5000, L, False) == 4960
    assert bound_ticks(2000 * 3, L, True) == 1039  # Chap05: elapsed 2000 ms x 3
    np.testing.assert_array_equal(bound_ticks([5000, 6000], L, "book"), [39, 1039])
    # modern modes
    assert bound_ticks(5000, L, "repeat") == 40
    assert bound_ticks(5000, L, "pingpong") == 4920
    assert bound_ticks(10000, L, "pingpong") == 80
    assert bound_ticks(-5, L, "clamp") == 0 and bound_ticks(9999, L, "once") == L


def test_t7_through_the_animator():
    a = _one_bone(Animation("bone", position=track([0, 4960], [[0, 0, 0], [4960, 0, 0]])), tps=3000)
    assert a.evaluate(2.0).local[0, 3, 0] == pytest.approx(1039)
    assert a.evaluate(2.0).ticks["s"] == pytest.approx(1039)


def test_t8_matrix_lerp_and_rigid_option():
    anim = Animation("bone", matrix=track([0, 100], [np.eye(4), mat4.rotation_y(np.pi / 2)]))
    m = _one_bone(anim).evaluate_ticks(50).local[0]
    np.testing.assert_allclose(m, np.eye(4) + 0.5 * (mat4.rotation_y(np.pi / 2) - np.eye(4)), atol=1e-12)
    assert np.linalg.det(m[:3, :3]) == pytest.approx(0.5)
    assert np.linalg.norm(m[0, :3]) == pytest.approx(0.70711, abs=1e-5)
    r = _one_bone(anim, matrix_interpolation="rigid").evaluate_ticks(50).local[0]
    np.testing.assert_allclose(r, mat4.rotation_y(np.pi / 4), atol=1e-12)


def test_t9_slerp_shortest_arc_and_near_equal():
    q0, q1 = quat.identity(), rot_y_quat(90)
    for q in (q1, -q1):
        a = _one_bone(Animation("bone", rotation=track([0, 10], [q0, q])))
        np.testing.assert_allclose(a.evaluate_ticks(5).local[0, :3, :3], mat4.rotation_y(np.pi / 4)[:3, :3], atol=1e-6)
    near = rot_y_quat(0.01)
    a = _one_bone(Animation("bone", rotation=track([0, 10], [q0, near])))
    m = a.evaluate_ticks(5).local[0]
    assert np.all(np.isfinite(m))
    np.testing.assert_allclose(m[:3, :3], mat4.rotation_y(np.radians(0.005))[:3, :3], atol=1e-6)


def test_t13_key_composition_order():
    anim = Animation("bone", scale=track([0], [[2, 2, 2]]), rotation=track([0], [rot_y_quat(90)]), position=track([0], [[1, 0, 0]]))
    m = _one_bone(anim).evaluate_ticks(0).local[0]
    np.testing.assert_allclose(mat4.transform_points(np.array([[1.0, 0, 0]]), m)[0], [1, 0, -2], atol=1e-12)
    anim.matrix = track([0], [mat4.translation([0, 5, 0])])
    m = _one_bone(anim).evaluate_ticks(0).local[0]
    np.testing.assert_allclose(mat4.transform_points(np.array([[1.0, 0, 0]]), m)[0], [1, 5, -2], atol=1e-12)


def test_clamp_versus_book_extrapolation_before_first_key():
    anim = Animation("bone", position=track([100, 200], [[0, 0, 0], [10, 0, 0]]))
    assert _one_bone(anim).evaluate_ticks(50).local[0, 3, 0] == 0.0
    assert _one_bone(anim, clamp=False).evaluate_ticks(50).local[0, 3, 0] == pytest.approx(-5.0)


def test_t15_names_unmatched_and_unknown_sets():
    fr = chain([np.eye(4), np.eye(4)], names=["Bip01", "bip01_arm"])
    walk = set_of("Walk", Animation("Bip01", position=track([0, 2000], [[0, 0, 0], [1, 0, 0]])), Animation("Missing", position=track([0], [[5, 5, 5]])), Animation("BIP01_ARM", position=track([0], [[9, 9, 9]])))
    with pytest.warns(UserWarning, match="name no frame"):
        a = SceneAnimator(scene(fr, [], [walk]))
    assert a.clip("walk").name == "Walk"  # set lookup is case-insensitive
    assert a.unmatched == {"Walk": ["Missing", "BIP01_ARM"]}  # frame lookup is case-sensitive
    p = a.evaluate_ticks(1000, "WALK")
    np.testing.assert_allclose(p.local[0, 3, :3], [0.5, 0, 0])
    np.testing.assert_array_equal(p.local[1], np.eye(4))  # the unmatched one was not bound to anything
    assert a.clip("Walk").length == 2000
    with pytest.raises(KeyError):
        a.evaluate(0.0, "run")
    b = SceneAnimator(scene(fr, [], [walk]), unknown_set="ignore", warn=False)
    np.testing.assert_array_equal(b.evaluate(0.3, "run").local, fr.local)


def test_unnamed_set_is_first_and_empty_animations_skipped():
    fr = chain([mat4.translation([1, 2, 3])], names=["bone"])
    s0 = set_of(None, Animation("bone"), Animation("bone", position=track([0], [[4, 5, 6]])))
    a = SceneAnimator(scene(fr, [], [s0]))
    assert a.set_names == [None] and a.clips[0].empty == ["bone"]
    np.testing.assert_allclose(a.evaluate(0.0).local[0, 3, :3], [4, 5, 6])
    # blending a set whose only animation of a bone is empty leaves that bone at rest (no w·(I - O))
    s1 = set_of("e", Animation("bone"))
    b = SceneAnimator(scene(fr, [], [s1]))
    np.testing.assert_array_equal(b.evaluate_blend(0.0, {"e": 1.0}, mode="book").local, fr.local)


def test_tick_rate_precedence():
    fr = chain([np.eye(4)], names=["bone"])
    pos = Animation("bone", position=track([0, 100000], [[0, 0, 0], [100000, 0, 0]]))
    assert SceneAnimator(scene(fr, [], [set_of("a", pos, tps=4800)], tps=30)).evaluate(1.0).local[0, 3, 0] == pytest.approx(4800)
    assert SceneAnimator(scene(fr, [], [set_of("a", pos)], tps=30)).evaluate(1.0).local[0, 3, 0] == pytest.approx(30)
    assert SceneAnimator(scene(fr, [], [set_of("a", pos)])).evaluate(1.0).local[0, 3, 0] == pytest.approx(1000)


def test_many_times_at_once_match_one_by_one():
    from kinema.assets import character

    a = SceneAnimator(character())
    ts = np.array([0.0, 0.13, 0.5, 0.99, 2.7])
    many = a.evaluate(ts, "walk")
    for i, t in enumerate(ts):
        np.testing.assert_allclose(many.model[i], a.evaluate(t, "walk").model, atol=1e-12)
