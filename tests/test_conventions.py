"""The LH row-vector → GL mapping (kinema.conventions), checked numerically."""

import math

import numpy as np

from kinema import conventions
from kinema.math import mat4


def _to_ndc(p, world, view, proj_gl):
    clip = np.append(p, 1.0) @ world @ view @ proj_gl
    return clip[:3] / clip[3]


def test_rotation_y_plus_90_moves_plus_x_to_minus_z_as_d3dx_says():
    # D3DX RotationY(90°): rows [c,0,-s],[0,1,0],[s,0,c] -> (1,0,0) goes to (0,0,-1).
    p = mat4.transform_points(np.array([[1.0, 0, 0]]), mat4.rotation_y(math.pi / 2))[0]
    np.testing.assert_allclose(p, [0, 0, -1], atol=1e-12)


def test_gl_pipeline_shows_plus_x_on_the_right_and_near_points_in_front():
    cam_view = mat4.look_at_lh([0, 0, -10], [0, 0, 0])
    proj = conventions.gl_projection(mat4.perspective_fov_lh(math.pi / 4, 1.0, 1.0, 100.0))
    right = _to_ndc([1, 0, 0], mat4.identity(), cam_view, proj)
    assert right[0] > 0 and abs(right[1]) < 1e-12
    up = _to_ndc([0, 1, 0], mat4.identity(), cam_view, proj)
    assert up[1] > 0
    # After RotY(+90°) the +X point sits at -Z: in the centre and nearer the camera (smaller depth).
    rotated = _to_ndc([1, 0, 0], mat4.rotation_y(math.pi / 2), cam_view, proj)
    assert abs(rotated[0]) < 1e-12
    assert rotated[2] < right[2]
    # GL depth range: near plane -> -1, far plane -> +1.
    near = _to_ndc([0, 0, -9], mat4.identity(), cam_view, proj)
    far = _to_ndc([0, 0, 90], mat4.identity(), cam_view, proj)
    assert near[2] == np.float64(-1.0) or abs(near[2] + 1) < 1e-9
    assert abs(far[2] - 1) < 1e-9


def test_clockwise_front_face_stays_clockwise_on_screen():
    # A triangle facing the camera in LH (normal cross(v1-v0, v2-v0) toward the viewer).
    tri = np.array([[0, 1, 0], [1, -1, 0], [-1, -1, 0]], float)
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    assert n[2] < 0  # points at the camera at -Z
    view = mat4.look_at_lh([0, 0, -5], [0, 0, 0])
    proj = conventions.gl_projection(mat4.perspective_fov_lh(1.0, 1.0, 0.1, 10))
    s = np.array([_to_ndc(p, mat4.identity(), view, proj)[:2] for p in tri])
    (ax, ay), (bx, by) = s[1] - s[0], s[2] - s[0]
    signed_area = ax * by - ay * bx
    assert signed_area < 0  # clockwise in NDC (x right, y up)
    assert conventions.FRONT_FACE == "cw"


def test_gl_matrix_bytes_are_row_major_so_glsl_sees_the_transpose():
    m = mat4.translation([1, 2, 3])
    floats = np.frombuffer(conventions.gl_matrix_bytes(m), np.float32)
    glsl = floats.reshape(4, 4).T  # GLSL reads column-major
    v = np.array([0, 0, 0, 1.0])
    np.testing.assert_allclose(glsl @ v, v @ m)


def test_right_handed_column_matrix_mapping_round_trip():
    rng = np.random.default_rng(1)
    a = np.eye(4)
    a[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    a[:3, 3] = [1, 2, 3]
    m = conventions.matrix_from_rh_columns(a)
    # A point transformed in RH column form equals the LH row form on mirrored points.
    p_rh = np.array([0.5, -1.0, 2.0])
    q_rh = (a @ np.append(p_rh, 1))[:3]
    q_lh = mat4.transform_points(conventions.points_from_rh(p_rh)[None], m)[0]
    np.testing.assert_allclose(q_lh, conventions.points_from_rh(q_rh), atol=1e-12)
    np.testing.assert_allclose(conventions.matrix_to_rh_columns(m), a, atol=1e-12)
