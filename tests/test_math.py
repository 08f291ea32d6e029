"""Math core against hand-worked values (spec ch04-06 §0.3 and §5, ch01-03 §5)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinema.math import mat4, quat

ATOL = 1e-9


def test_rotation_primitives_match_d3dx_rows():
    a = 0.3
    c, s = math.cos(a), math.sin(a)
    np.testing.assert_allclose(mat4.rotation_x(a)[:3, :3], [[1, 0, 0], [0, c, s], [0, -s, c]], atol=ATOL)
    np.testing.assert_allclose(mat4.rotation_y(a)[:3, :3], [[c, 0, -s], [0, 1, 0], [s, 0, c]], atol=ATOL)
    np.testing.assert_allclose(mat4.rotation_z(a)[:3, :3], [[c, s, 0], [-s, c, 0], [0, 0, 1]], atol=ATOL)
    t = mat4.translation([1, 2, 3])
    np.testing.assert_allclose(t[3], [1, 2, 3, 1])
    np.testing.assert_allclose(mat4.scaling([2, 3, 4]).diagonal(), [2, 3, 4, 1])


def test_book_rotz_keyframe_values():
    # ch01-03 item 18: RotZ(1.57) then translate (50,0,0)
    m = mat4.rotation_z(1.57) @ mat4.translation([50, 0, 0])
    np.testing.assert_allclose(m[0, :2], [0.000796, 1.0], atol=1e-6)
    np.testing.assert_allclose(m[1, :2], [-1.0, 0.000796], atol=1e-6)
    np.testing.assert_allclose(m[3, :3], [50, 0, 0])


def test_vectorised_over_n():
    angles = np.linspace(0, 3, 7)
    ms = mat4.rotation_y(angles)
    assert ms.shape == (7, 4, 4)
    for a, m in zip(angles, ms):
        np.testing.assert_allclose(m, mat4.rotation_y(a), atol=ATOL)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 2, -3)])
@pytest.mark.parametrize("angle", [0.0, 0.5, math.pi / 2, 2.5, math.pi])
def test_rotation_quaternion_of_axis_angle_equals_rotation_axis(axis, angle):
    q = quat.from_axis_angle(axis, angle)
    np.testing.assert_allclose(mat4.rotation_quaternion(q), mat4.rotation_axis(axis, angle), atol=1e-12)


def test_rotation_axis_matches_principal_rotations():
    np.testing.assert_allclose(mat4.rotation_axis([0, 1, 0], 0.7), mat4.rotation_y(0.7), atol=1e-12)
    np.testing.assert_allclose(mat4.rotation_axis([0, 0, 1], -1.1), mat4.rotation_z(-1.1), atol=1e-12)


def test_perspective_fov_lh_t1_4():
    m = mat4.perspective_fov_lh(math.pi / 4, 640 / 480, 1.0, 10000.0)
    assert m[0, 0] == pytest.approx(1.8106602, abs=1e-6)
    assert m[1, 1] == pytest.approx(2.4142136, abs=1e-6)
    assert m[2, 2] == pytest.approx(1.00010001, abs=1e-7)
    assert m[2, 3] == 1.0
    assert m[3, 2] == pytest.approx(-1.00010001, abs=1e-7)
    assert m[3, 3] == 0.0


def test_look_at_lh_maps_eye_to_origin_and_target_to_plus_z():
    eye, at = np.array([3.0, 4.0, -5.0]), np.array([0.0, 1.0, 0.0])
    v = mat4.look_at_lh(eye, at)
    np.testing.assert_allclose(mat4.transform_points(eye[None], v)[0], 0, atol=1e-12)
    p = mat4.transform_points(at[None], v)[0]
    np.testing.assert_allclose(p[:2], 0, atol=1e-12)
    assert p[2] == pytest.approx(np.linalg.norm(at - eye))


def test_hierarchy_composition_t1():
    # ch04-06 T1: origin of B maps to (0,15,0)
    l_root, l_a, l_b = mat4.translation([0, 10, 0]), mat4.rotation_z(math.pi / 2), mat4.translation([5, 0, 0])
    combined_b = l_b @ l_a @ l_root
    np.testing.assert_allclose(combined_b[3, :3], [0, 15, 0], atol=1e-12)


def test_slerp_endpoints_half_and_d3dx_weights():
    q0 = quat.identity()
    q1 = quat.from_axis_angle([0, 1, 0], math.pi / 2)
    np.testing.assert_allclose(quat.slerp(q0, q1, 0.0), q0, atol=1e-12)
    np.testing.assert_allclose(quat.slerp(q0, q1, 1.0), q1, atol=1e-12)
    half = quat.slerp(q0, q1, 0.5)
    # T9: identity vs RotY(90) at 0.5 -> RotY(45)
    np.testing.assert_allclose(mat4.rotation_quaternion(half), mat4.rotation_y(math.pi / 4), atol=1e-6)
    np.testing.assert_allclose(half, [0, math.sin(math.pi / 8), 0, math.cos(math.pi / 8)], atol=1e-12)


def test_slerp_shortest_arc_across_the_flip():
    q0 = quat.identity()
    q1 = quat.from_axis_angle([0, 1, 0], math.pi / 2)
    a = quat.slerp(q0, q1, 0.5)
    b = quat.slerp(q0, -q1, 0.5)  # same rotation, opposite sign: must take the short way
    np.testing.assert_allclose(a, b, atol=1e-12)
    # Rotations 170° and -170° about Y are 20° apart; the midpoint is 180°, not 0°.
    qa, qb = quat.from_axis_angle([0, 1, 0], math.radians(170)), quat.from_axis_angle([0, 1, 0], math.radians(-170))
    mid = quat.slerp(qa, qb, 0.5)
    np.testing.assert_allclose(mat4.rotation_quaternion(mid), mat4.rotation_y(math.pi), atol=1e-9)


def test_slerp_nearly_equal_uses_lerp_without_nan():
    q0 = quat.from_axis_angle([1, 0, 0], 0.3)
    q1 = quat.from_axis_angle([1, 0, 0], 0.3 + 1e-7)
    out = quat.slerp(q0, q1, np.array([0.0, 0.25, 0.5, 1.0]))
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out[2], 0.5 * (q0 + q1), atol=1e-15)
    exact = quat.slerp(q0, q0, 0.5)
    np.testing.assert_allclose(exact, q0, atol=1e-15)


def test_slerp_is_not_renormalized_but_variant_is():
    # Non-unit input stays non-unit like D3DX; the normalised variant returns unit length.
    q0 = quat.identity() * 2.0
    q1 = quat.from_axis_angle([0, 0, 1], 1.0)
    assert np.linalg.norm(quat.slerp(q0, q1, 0.3)) != pytest.approx(1.0)
    assert np.linalg.norm(quat.slerp(q0, q1, 0.3, normalize=True)) == pytest.approx(1.0)


def test_multiply_order_documented():
    a = quat.from_axis_angle([1, 0, 0], 0.4)
    b = quat.from_axis_angle([0, 1, 0], 0.9)
    np.testing.assert_allclose(
        mat4.rotation_quaternion(quat.multiply(a, b)), mat4.rotation_quaternion(b) @ mat4.rotation_quaternion(a), atol=1e-12
    )
    np.testing.assert_allclose(quat.multiply(a, quat.conjugate(a)), quat.identity(), atol=1e-12)


def test_rotate_matches_matrix():
    q = quat.from_axis_angle([1, 2, 3], 1.3)
    v = np.array([[0.3, -1.0, 2.0], [1, 0, 0]])
    np.testing.assert_allclose(quat.rotate(q, v), mat4.transform_points(v, mat4.rotation_quaternion(q)), atol=1e-12)


unit_quats = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=300, deadline=None)
@given(unit_quats)
def test_matrix_quaternion_matrix_round_trip(v):
    q = quat.normalize(np.array(v))
    m = mat4.rotation_quaternion(q)
    q2 = quat.from_matrix(m)
    np.testing.assert_allclose(mat4.rotation_quaternion(q2), m, atol=1e-10)
    assert abs(quat.dot(q2, q)) == pytest.approx(1.0, abs=1e-9)  # same rotation up to sign


def test_from_matrix_handles_180_degree_rotations():
    for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]):
        m = mat4.rotation_axis(axis, math.pi)
        np.testing.assert_allclose(mat4.rotation_quaternion(quat.from_matrix(m)), m, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    unit_quats,
    st.tuples(*[st.floats(0.05, 20)] * 3),
    st.tuples(*[st.floats(-100, 100)] * 3),
)
def test_decompose_scaled_rotated_translated(v, s, t):
    q = quat.normalize(np.array(v))
    m = mat4.compose(s, q, t)
    s2, q2, t2 = mat4.decompose(m)
    np.testing.assert_allclose(s2, s, rtol=1e-9)
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_allclose(mat4.compose(s2, q2, t2), m, atol=1e-8 * max(1.0, max(s)))


def test_decompose_hand_example_and_mirror():
    m = mat4.scaling([2, 3, 4]) @ mat4.rotation_y(math.pi / 3) @ mat4.translation([1, -2, 5])
    s, q, t = mat4.decompose(m)
    np.testing.assert_allclose(s, [2, 3, 4])
    np.testing.assert_allclose(t, [1, -2, 5])
    np.testing.assert_allclose(mat4.rotation_quaternion(q), mat4.rotation_y(math.pi / 3), atol=1e-12)
    mirrored = mat4.scaling([-1, 1, 1]) @ mat4.rotation_x(0.5)
    s, q, t = mat4.decompose(mirrored)
    np.testing.assert_allclose(mat4.compose(s, q, t), mirrored, atol=1e-12)
    with pytest.raises(ValueError):
        mat4.decompose(mat4.scaling([0, 1, 1]))


def test_element_lerp_is_not_rigid_but_rigid_lerp_is():
    # T8: I to RotY(90) at s=0.5: det 0.5, row norm 0.70711; rigid variant gives RotY(45)
    m = mat4.lerp(mat4.identity(), mat4.rotation_y(math.pi / 2), 0.5)
    assert np.linalg.det(m[:3, :3]) == pytest.approx(0.5)
    assert np.linalg.norm(m[0, :3]) == pytest.approx(0.70711, abs=1e-5)
    r = mat4.rigid_lerp(mat4.identity(), mat4.rotation_y(math.pi / 2), 0.5)
    np.testing.assert_allclose(r, mat4.rotation_y(math.pi / 4), atol=1e-12)


def test_normals_use_inverse_transpose_t5():
    n = mat4.transform_normals(np.array([[1.0, 1.0, 0.0]]) / math.sqrt(2), mat4.scaling([2, 1, 1]))[0]
    np.testing.assert_allclose(n, [0.4472136, 0.8944272, 0], atol=1e-6)


def test_x_rotation_key_convention_t10():
    # Frame matrix rows (0.1,0,0) (0,0,0.1) (0,-0.1,0): scale 0.1 then RotX(+90°) in row form.
    frame = np.array([[0.1, 0, 0, 0], [0, 0, 0.1, 0], [0, -0.1, 0, 0], [0, 0, 0, 1]])
    key = [-0.707107, 0.707107, 0, 0]  # w, x, y, z as stored in the file
    good = mat4.scaling(0.1) @ mat4.rotation_quaternion(quat.from_x_rotation_key(key))
    np.testing.assert_allclose(good, frame, atol=1e-6)
    book = mat4.scaling(0.1) @ mat4.rotation_quaternion(quat.from_x_rotation_key(key, "book"))
    assert np.abs(book - frame).max() > 0.1
    np.testing.assert_allclose(quat.to_x_rotation_key(quat.from_x_rotation_key(key)), key, atol=0)
