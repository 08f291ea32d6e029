"""IK against geometry: reach to 1e-6, clamping along the line, bone lengths kept, aim limits exact."""

import numpy as np
import pytest

from kinema.anim import Skeleton
from kinema.anim.ik import Leg, aim_ik, chain_ik, fabrik, place_feet, rotation_between, two_bone_ik
from kinema.assets import character
from kinema.math import mat4


def chain_skeleton(l1=1.0, l2=0.7):
    names = ["root", "hip", "knee", "ankle", "toe"]
    parents = [-1, 0, 1, 2, 3]
    rest = np.stack([mat4.translation([0, 0, 0]), mat4.translation([0, 2.0, 0]), mat4.translation([0, -l1, 0]),
                     mat4.translation([0, -l2, 0]), mat4.translation([0, 0, -0.2])])
    return Skeleton.from_arrays(names, parents, rest)


def test_rotation_between_maps_directions_including_opposite():
    a = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    b = np.array([[0, 1.0, 0], [0, -1.0, 0], [0.6, 0.8, 0]])
    R = rotation_between(a, b)
    np.testing.assert_allclose(np.einsum("ni,nij->nj", a, R), b, atol=1e-12)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


def test_two_bone_reaches_every_reachable_target():
    sk = chain_skeleton()
    rng = np.random.default_rng(7)
    n = 500
    local = sk.rest_pose(n)
    model = sk.model(local)
    hip = model[:, 1, 3, :3]
    # targets uniformly inside the reachable shell |l1-l2| < d < l1+l2
    d = rng.uniform(0.31, 1.69, n)
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    target = hip + dirs * d[:, None]
    pole = hip + np.array([0, 0, -1.0])
    l2, m2, reached = two_bone_ik(sk, local, model, (1, 2, 3), target, pole)
    assert reached.all()
    np.testing.assert_allclose(m2[:, 3, 3, :3], target, atol=1e-6)
    # lengths kept, recomputed model agrees with locals, rotations stay rotations
    np.testing.assert_allclose(np.linalg.norm(m2[:, 2, 3, :3] - m2[:, 1, 3, :3], axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(m2[:, 3, 3, :3] - m2[:, 2, 3, :3], axis=1), 0.7, atol=1e-9)
    np.testing.assert_allclose(sk.model(l2), m2, atol=1e-9)
    r = m2[:, 1, :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-9)


def test_two_bone_bends_toward_the_pole():
    sk = chain_skeleton()
    local = sk.rest_pose()
    model = sk.model(local)
    target = model[1, 3, :3] + np.array([0.0, -1.2, 0.0])
    for pz in (-1.0, 1.0):
        _, m2, _ = two_bone_ik(sk, local, model, (1, 2, 3), target, model[2, 3, :3] + [0, 0, pz])
        assert np.sign(m2[2, 3, 2]) == pz


def test_two_bone_clamps_unreachable_along_the_line():
    sk = chain_skeleton()
    local = sk.rest_pose(3)
    model = sk.model(local)
    hip = model[:, 1, 3, :3]
    target = hip + np.array([[3.0, 0, 0], [0, -2.5, 1.0], [0.05, 0.05, 0.0]])
    _, m2, reached = two_bone_ik(sk, local, model, (1, 2, 3), target, hip + [0, 0, -1])
    assert not reached.any()
    end = m2[:, 3, 3, :3]
    u = (target - hip) / np.linalg.norm(target - hip, axis=1, keepdims=True)
    # on the hip->target line, at full extension (1.7) or fully folded (0.3)
    np.testing.assert_allclose(np.cross(end - hip, u), 0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(end - hip, axis=1), [1.7, 1.7, 0.3], atol=1e-9)
    assert np.all(np.sum((end - hip) * u, axis=1) > 0)


def test_soft_limit_eases_without_overshoot():
    sk = chain_skeleton()
    local = sk.rest_pose(50)
    model = sk.model(local)
    hip = model[:, 1, 3, :3]
    d = np.linspace(1.0, 2.5, 50)
    target = hip + np.array([1.0, 0, 0]) * d[:, None]
    _, m2, _ = two_bone_ik(sk, local, model, (1, 2, 3), target, hip + [0, 0, -1], soft=0.1)
    reach = np.linalg.norm(m2[:, 3, 3, :3] - hip, axis=1)
    assert np.all(np.diff(reach) >= -1e-12) and reach.max() < 1.7
    np.testing.assert_allclose(reach[d <= 1.7 * 0.9], d[d <= 1.7 * 0.9], atol=1e-9)


def test_aim_hits_its_limit_exactly():
    sk = chain_skeleton()
    local = sk.rest_pose(4)
    model = sk.model(local)
    head = 1
    axis = np.array([0.0, 0.0, -1.0])  # looks along -Z
    pos = model[:, head, 3, :3]
    ang = np.array([0.2, 0.5, 1.2, 2.5])
    target = pos + np.stack([np.zeros(4), np.sin(ang) * 0 + 0, -np.cos(ang)], 1) * 0 + np.stack([np.sin(ang), np.zeros(4), -np.cos(ang)], 1) * 3
    limit = 0.6
    _, m2, turned = aim_ik(sk, local, model, head, axis, target, limit=limit)
    d = axis @ m2[:, head, :3, :3]
    got = np.arccos(np.clip(d @ np.array([0, 0, -1.0]), -1, 1))
    np.testing.assert_allclose(got, np.minimum(ang, limit), atol=1e-9)
    np.testing.assert_allclose(turned, np.minimum(ang, limit), atol=1e-12)
    # within the limit it looks straight at the target
    w = (target - pos)[:2]
    np.testing.assert_allclose(d[:2], w / np.linalg.norm(w, axis=1, keepdims=True), atol=1e-9)


def test_fabrik_reaches_and_keeps_lengths():
    rng = np.random.default_rng(3)
    p = np.cumsum(np.concatenate([np.zeros((20, 1, 3)), rng.normal(size=(20, 5, 3)) * 0.3], 1), axis=1)
    lengths = np.linalg.norm(np.diff(p, axis=1), axis=2)
    target = p[:, 0] + rng.normal(size=(20, 3)) * 0.2
    out, err = fabrik(p, target, iterations=200, tolerance=1e-10)
    reachable = np.linalg.norm(target - p[:, 0], axis=1) < lengths.sum(1)
    assert np.all(err[reachable] < 1e-6)
    np.testing.assert_allclose(np.linalg.norm(np.diff(out, axis=1), axis=2), lengths, atol=1e-9)
    np.testing.assert_allclose(out[:, 0], p[:, 0])


def test_chain_ik_on_a_pose():
    sk = chain_skeleton()
    local = sk.rest_pose()
    model = sk.model(local)
    target = model[1, 3, :3] + [0.8, -0.9, 0.3]
    l2, m2, err = chain_ik(sk, local, model, [1, 2, 3], target, iterations=100)
    assert err < 1e-6
    np.testing.assert_allclose(m2[3, 3, :3], target, atol=1e-6)
    np.testing.assert_allclose(sk.model(l2), m2, atol=1e-9)


def test_feet_follow_uneven_ground():
    scene = character()
    sk = Skeleton(scene.frames)
    local = sk.rest_pose(2)
    model = sk.model(local)
    legs = [Leg(sk.index(f"{s}_Thigh"), sk.index(f"{s}_Shin"), sk.index(f"{s}_Foot")) for s in "LR"]

    def ground(x, z):
        return 0.08 * np.sin(3 * x) + 0.05 * np.cos(2 * z)

    world = np.stack([mat4.translation([0.3, 0, 0.2]), mat4.rotation_y(0.7) @ mat4.translation([-1.0, 0, 2.0])])
    ankles0 = model[:, [legs[0].ankle, legs[1].ankle], 3, :3]
    l2, m2, targets = place_feet(sk, local, model, legs, ground, world=world, pelvis=sk.index("Hips"))
    for c in range(2):
        for i, leg in enumerate(legs):
            a_w = mat4.transform_points(m2[c, leg.ankle, 3, :3], world[c]).reshape(-1)
            a0_w = mat4.transform_points(ankles0[c, i], world[c]).reshape(-1)
            # the ankle is exactly as high above the ground under it as it was above flat ground
            assert a_w[1] == pytest.approx(a0_w[1] + ground(a0_w[0], a0_w[2]), abs=1e-6)
