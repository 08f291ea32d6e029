"""T1 hierarchy composition, joint lookup, rest pose, masks, skeleton lines."""

import numpy as np

from kinema.anim import Skeleton
from kinema.math import mat4


def _t1():
    # root -> A -> B, and C a sibling of A (child of root)
    names = ["root", "A", "B", "C"]
    parents = [-1, 0, 1, 0]
    loc = np.stack([mat4.translation([0, 10, 0]), mat4.rotation_z(np.pi / 2), mat4.translation([5, 0, 0]), mat4.translation([1, 0, 0])])
    return Skeleton.from_arrays(names, parents, loc), loc


def test_t1_combined_order_and_origin():
    sk, loc = _t1()
    m = sk.model()
    np.testing.assert_allclose(m[2], loc[2] @ loc[1] @ loc[0], atol=1e-12)
    np.testing.assert_allclose(m[2, 3, :3], [0, 15, 0], atol=1e-12)
    # the sibling of A gets the root's matrix, not A's
    np.testing.assert_allclose(m[3], loc[3] @ loc[0], atol=1e-12)
    np.testing.assert_allclose(m[3, 3, :3], [1, 10, 0], atol=1e-12)


def test_t1_root_matrix_shifts_all_origins():
    sk, _ = _t1()
    m0 = sk.model()
    m1 = sk.model(root=mat4.translation([1, 2, 3]))
    np.testing.assert_allclose(m1[:, 3, :3] - m0[:, 3, :3], np.tile([1, 2, 3], (4, 1)), atol=1e-12)


def test_batched_characters_match_single():
    sk, loc = _t1()
    rng = np.random.default_rng(1)
    many = np.stack([loc @ mat4.rotation_x(a) for a in rng.random(5)])
    out = sk.model(many)
    for i in range(5):
        np.testing.assert_allclose(out[i], sk.model(many[i]), atol=1e-12)


def test_find_is_case_sensitive_and_unnamed_never_found():
    sk = Skeleton.from_arrays(["Hip", "", "hip"], [-1, 0, 0], np.tile(np.eye(4), (3, 1, 1)))
    assert sk.find("Hip") == 0
    assert sk.find("hip") == 2
    assert sk.find("") is None and sk.find(None) is None
    assert sk.find("HIP") is None


def test_rest_pose_is_a_copy_and_masks_cover_subtrees():
    sk, loc = _t1()
    r = sk.rest_pose()
    r[0] = 0
    np.testing.assert_array_equal(sk.rest, loc)
    np.testing.assert_array_equal(sk.mask(["A"]), [0, 1, 1, 0])
    np.testing.assert_array_equal(sk.mask(["A"], subtree=False), [0, 1, 0, 0])
    lines = sk.lines(sk.model())
    assert lines.shape == (3, 2, 3)
    np.testing.assert_allclose(lines[1], [[0, 10, 0], [0, 15, 0]], atol=1e-12)
