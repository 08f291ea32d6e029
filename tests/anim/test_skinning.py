"""Skinning: T2 bind identity, T3 joint pivot, T4 13.898° LBS, T5 normals, T18 detection; numba == NumPy; DQ."""

import numpy as np
import pytest

from kinema.anim import SceneAnimator, dqs, lbs, lbs_numpy
from kinema.anim.skinning import SkinBinding, normal_palette
from kinema.math import mat4

from .scenes import chain, point_mesh, scene, set_of, track


def test_t2_bind_pose_identity():
    rng = np.random.default_rng(2)
    loc = [mat4.translation(rng.normal(size=3)) @ mat4.rotation_axis(rng.normal(size=3), rng.random()) for _ in range(4)]
    fr = chain(loc)
    comb = fr.model()
    offs = np.linalg.inv(comb)
    pts = rng.normal(size=(6, 3)) * 10
    infl = [(v, b, w) for v in range(6) for b, w in zip(rng.choice(4, 2, replace=False), (0.3, 0.7))]
    mesh = point_mesh(pts, fr.names, offs, infl)
    anim = SceneAnimator(scene(fr, [mesh]))
    np.testing.assert_allclose(anim.palette(anim.rest_pose(), 0), np.tile(np.eye(4), (4, 1, 1)), atol=1e-12)
    p, _ = anim.skin(anim.rest_pose(), 0)
    assert np.abs(p - pts).max() < 1e-5


def _t3_scene(offset=True):
    fr = chain([mat4.translation([2, 0, 0])], names=["bone"])
    off = mat4.translation([-2, 0, 0]) if offset else np.eye(4)
    mesh = point_mesh([[3, 0, 0], [2, 0, 0], [0, 0, 0]], ["bone"], [off], [(0, 0, 1.0), (1, 0, 1.0), (2, 0, 1.0)])
    rot = set_of("r", __import__("kinema").scene.Animation("bone", matrix=track([0], [mat4.rotation_z(np.pi / 2) @ mat4.translation([2, 0, 0])])))
    return SceneAnimator(scene(fr, [mesh], [rot]), dtype=np.float64)


def test_t3_rotation_about_joint():
    anim = _t3_scene()
    p, _ = anim.skin(anim.evaluate(0.0), 0)
    np.testing.assert_allclose(p[0], [2, 1, 0], atol=1e-12)
    np.testing.assert_allclose(p[1], [2, 0, 0], atol=1e-12)
    anim = _t3_scene(offset=False)
    p, _ = anim.skin(anim.evaluate(0.0), 0)
    np.testing.assert_allclose(p[0], [2, 3, 0], atol=1e-12)


def _two_bone(w_static=0.75, angle=60.0):
    pal = np.stack([np.eye(4), mat4.rotation_z(np.radians(angle))])
    pos = np.array([[1.0, 0, 0]])
    idx = np.array([[0, 1]], np.uint8)
    w = np.array([[w_static, 1 - w_static]])
    return pos, idx, w, pal


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_t4_two_bone_lbs_angle_and_radius(backend):
    pos, idx, w, pal = _two_bone()
    p, _ = lbs(pos.astype(np.float64), None, idx, w, pal, backend=backend)
    ang = np.degrees(np.arctan2(p[0, 1], p[0, 0]))
    assert ang == pytest.approx(13.8979, abs=5e-5)
    assert np.linalg.norm(p[0]) == pytest.approx(0.901388, abs=5e-7)
    # weights summing to 1 on identical bones reproduce the single-bone result exactly
    same = np.stack([pal[1], pal[1]])
    p2, _ = lbs(pos, None, idx, w, same, backend=backend)
    np.testing.assert_allclose(p2[0], pos[0] @ pal[1][:3, :3], atol=1e-15)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_t5_normals_inverse_transpose(backend):
    n = np.array([[1.0, 1.0, 0.0]]) / np.sqrt(2)
    idx = np.zeros((1, 1), np.uint8)
    w = np.ones((1, 1))
    _, nn = lbs(np.zeros((1, 3)), n, idx, w, mat4.scaling([2, 1, 1])[None], backend=backend)
    np.testing.assert_allclose(nn[0], [0.4472136, 0.8944272, 0], atol=1e-6)
    r = mat4.rotation_axis([1, 2, 3], 0.7)
    _, nr = lbs(np.zeros((1, 3)), n, idx, w, r[None], backend=backend)
    np.testing.assert_allclose(nr[0], n[0] @ r[:3, :3], atol=1e-12)


def test_normal_palette_is_inverse_transpose():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(5, 4, 4))
    np.testing.assert_allclose(normal_palette(m)[:, :3, :3], np.swapaxes(np.linalg.inv(m[:, :3, :3]), -1, -2), atol=1e-10)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_numba_matches_numpy_many_influences_and_characters(dtype):
    rng = np.random.default_rng(3)
    V, K, P, N = 300, 5, 40, 3
    pos = rng.normal(size=(V, 3)).astype(dtype)
    nrm = rng.normal(size=(V, 3)).astype(dtype)
    idx = rng.integers(0, P, (V, K)).astype(np.uint8)
    w = rng.random((V, K)).astype(dtype)
    pal = rng.normal(size=(N, P, 4, 4))
    pal[..., :, 3] = [0, 0, 0, 1]
    a, an = lbs(pos, nrm, idx, w, pal, backend="numba")
    b, bn = lbs_numpy(pos, nrm, idx, w, pal)
    assert a.shape == (N, V, 3) and a.dtype == dtype
    tol = 1e-4 if dtype == np.float32 else 1e-10
    np.testing.assert_allclose(a, b, atol=tol * np.abs(b).max())
    np.testing.assert_allclose(an, bn, atol=tol * 10)
    idx16 = idx.astype(np.uint16)
    c, _ = lbs(pos, None, idx16, w, pal[0], backend="numba")
    np.testing.assert_allclose(c, b[0], atol=tol * np.abs(b).max())


def test_t18_skinned_static_detection_and_missing_bone():
    from kinema.scene import Skin

    fr = chain([mat4.translation([0, 1, 0])], names=["A"])
    static = point_mesh([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [], [], [], frame=0)
    static.skin = Skin([], np.zeros((0, 4, 4)), [], [], [])
    off = mat4.translation([5, 0, 0])
    skinned = point_mesh([[1, 0, 0], [0, 1, 0], [0, 0, 1]], ["Nope"], [off], [(0, 0, 1.0), (1, 0, 1.0), (2, 0, 1.0)])
    anim = SceneAnimator(scene(fr, [static, skinned]), dtype=np.float64)
    assert anim.skins[0] is None and anim.palette(anim.rest_pose(), 0) is None
    assert anim.skins[1].missing_bones == ["Nope"]
    np.testing.assert_allclose(anim.palette(anim.rest_pose(), 1)[0], off)
    # static meshes move with their frame
    p, _ = anim.skin(anim.rest_pose(), 0)
    np.testing.assert_allclose(p, [[1, 1, 0], [0, 2, 0], [0, 1, 1]], atol=1e-12)


def test_unweighted_vertices_follow_mesh_frame_and_weights_normalised():
    fr = chain([mat4.translation([0, 3, 0]), mat4.translation([1, 0, 0])], names=["M", "B"])
    comb = fr.model()
    mesh = point_mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], ["B"], [np.linalg.inv(comb[1])], [(0, 0, 0.5), (1, 0, 2.0)], frame=0)
    b = SkinBinding.from_mesh(mesh, __import__("kinema").anim.Skeleton(fr), dtype=np.float64)
    assert b.report.unnormalized == 2 and b.report.unweighted == 1
    p, _ = b.skin(comb)
    np.testing.assert_allclose(p[:2], [[0, 0, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(p[2], [2, 3, 0], atol=1e-12)  # moved by its mesh's frame


def _twist_case(angle):
    # a bar along x from 0 to 2, joint at x=1, second bone twisted about x
    pal = np.stack([np.eye(4), mat4.translation([-1, 0, 0]) @ mat4.rotation_x(angle) @ mat4.translation([1, 0, 0])])
    pos = np.array([[1.0, 0.5, 0.0], [1.0, 0.0, 0.5]])
    idx = np.array([[0, 1], [0, 1]], np.uint8)
    w = np.full((2, 2), 0.5)
    return pos, idx, w, pal


def test_dual_quaternion_no_candy_wrapper():
    pos, idx, w, pal = _twist_case(np.radians(170))
    lin, _ = lbs_numpy(pos, None, idx, w, pal)
    dq, _ = dqs(pos, None, idx, w, pal)
    r_lin = np.linalg.norm(lin[:, 1:], axis=1)
    r_dq = np.linalg.norm(dq[:, 1:], axis=1)
    assert np.all(r_lin < 0.1)  # LBS collapses the cross-section
    np.testing.assert_allclose(r_dq, 0.5, atol=1e-9)  # DQ keeps the radius
    # rigid single-bone case: identical to LBS; stretch bones: linear stretch then rigid
    pos2 = np.random.default_rng(0).normal(size=(4, 3))
    idx1 = np.ones((4, 1), np.uint8)
    w1 = np.ones((4, 1))
    np.testing.assert_allclose(dqs(pos2, None, idx1, w1, pal)[0], lbs_numpy(pos2, None, idx1, w1, pal)[0], atol=1e-12)
    sp = np.stack([np.eye(4), mat4.scaling([2, 1, 1]) @ mat4.rotation_y(0.4) @ mat4.translation([1, 2, 3])])
    np.testing.assert_allclose(dqs(pos2, None, idx1, w1, sp)[0], lbs_numpy(pos2, None, idx1, w1, sp)[0], atol=1e-12)


def test_skin_render_splits_normals_per_corner():
    from kinema.math import quat
    from kinema.scene import Animation, Mesh, Skin

    # a cube corner: 3 faces share vertex 0 with 3 different normals
    fr = chain([np.eye(4)], names=["b"])
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([0, 1, 2, 0, 2, 3, 0, 3, 1])
    nrm = np.eye(3)[[2, 0, 1]]
    mesh = Mesh("corner", pos, [3, 3, 3], faces, normals=nrm, face_normal_indices=np.repeat([0, 1, 2], 3),
                skin=Skin(["b"], np.eye(4)[None], np.arange(4), np.zeros(4, int), np.ones(4)))
    rot = set_of("r", Animation("b", rotation=track([0], [quat.from_axis_angle([0, 1, 0], 0.5)])))
    an = SceneAnimator(scene(fr, [mesh], [rot]), dtype=np.float64)
    pose = an.evaluate(0.0)
    p, n = an.skin_render(pose, 0)
    ra = mesh.render_arrays()
    R = mat4.rotation_y(0.5)
    np.testing.assert_allclose(p, ra.positions @ R[:3, :3], atol=1e-12)
    np.testing.assert_allclose(n, ra.normals @ R[:3, :3], atol=1e-12)
    assert len(p) > 4  # vertex 0 was split
