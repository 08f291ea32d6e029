"""Rag dolls from skinned characters: fitting, joints, round trip, animation handoff, write-back."""

import numpy as np
import pytest

from kinema.anim import SceneAnimator
from kinema.assets import character
from kinema.math import mat4, quat
from kinema.physics import World
from kinema.physics.ragdoll import JointLimits, Ragdoll, RagdollTemplate, body_velocities, rigid

from .physics_scenes import two_bone_scene


def test_fit_uses_only_vertices_the_bone_carries():
    t = RagdollTemplate.from_scene(two_bone_scene(), min_vertices=3, min_mass_fraction=0.0)
    assert t.names == ["Upper", "Lower"]
    assert list(t.parent_body) == [-1, 0]
    # Upper: the weight-1 points only (the 0.3 ring is left out); bone axis along +Y
    up = np.sort(np.array(t.shapes[0].dims) * 2)
    np.testing.assert_allclose(up, [0.2, 0.2, 0.5], atol=1e-12)
    body0 = t.offsets[0]
    np.testing.assert_allclose(np.abs(body0[1, :3]), [0, 1, 0], atol=1e-12)  # body Y = bone direction
    np.testing.assert_allclose(body0[3, :3], [0, 0.25, 0], atol=1e-12)  # centre in the frame
    # Lower takes its points and the 0.7-weighted ring
    lower = np.sort(np.array(t.shapes[1].dims) * 2)
    np.testing.assert_allclose(lower, [0.5, 0.6, 0.6], atol=1e-12)
    assert t.masses[0] == pytest.approx(1000 * 0.2 * 0.2 * 0.5)


def test_threshold_and_min_size():
    t = RagdollTemplate.from_scene(two_bone_scene(), weight_threshold=0.8, min_vertices=3, min_size=0.15, min_mass_fraction=0.0)
    np.testing.assert_allclose(np.sort(np.array(t.shapes[1].dims) * 2), [0.15, 0.15, 0.5], atol=1e-12)
    c = RagdollTemplate.from_scene(two_bone_scene(), shape="capsule", min_vertices=3, min_mass_fraction=0.0)
    assert c.shapes[0].name == "capsule"
    assert c.shapes[0].dims[0] == pytest.approx(0.1) and c.shapes[0].dims[1] == pytest.approx(0.15)


def test_round_trip_and_joint_anchors():
    scene = character()
    t = RagdollTemplate.from_scene(scene)
    world = World()
    anim = SceneAnimator(scene, warn=False)
    # D3DX-style slerp leaves |q| slightly off 1: a rag doll keeps only the rigid part
    pose = anim.pose(rigid(anim.evaluate(0.37, "walk").local))
    place = mat4.rotation_y(0.4) @ mat4.translation([1.0, 0.2, -2.0])
    doll = Ragdoll(world, t, pose.model, place)
    np.testing.assert_allclose(doll.local(), pose.local, atol=1e-9)
    np.testing.assert_allclose(doll.model(), pose.model, atol=1e-9)
    assert doll.joint_gaps().max() < 1e-9  # every joint at its bone's joint point
    assert len(doll.joints) == len(t) - 1


def test_switch_from_animation_keeps_pose_and_velocity():
    scene = character()
    t = RagdollTemplate.from_scene(scene)
    anim = SceneAnimator(scene, warn=False)
    dt = 1 / 120
    p0, p1, p2 = (anim.evaluate(0.5 + k * dt, "walk") for k in range(3))
    world = World(dt=dt, substeps=2, gravity=(0, 0, 0))
    doll = Ragdoll(world, t, p1.model, previous=p0.model, dt=dt)
    v, w = body_velocities(t.body_world(p0.model), t.body_world(p1.model), dt)
    np.testing.assert_allclose(world.bodies.v[doll.bodies], v, atol=1e-12)
    np.testing.assert_allclose(world.bodies.w[doll.bodies], w, atol=1e-12)
    assert np.abs(v).max() > 0.05  # the walk moves the limbs
    # one step later, without gravity, the doll carries on close to where the animation goes
    world.step(1)
    err = np.linalg.norm(world.bodies.x[doll.bodies] - t.body_world(p2.model)[:, 3, :3], axis=1)
    moved = np.linalg.norm(t.body_world(p2.model)[:, 3, :3] - t.body_world(p1.model)[:, 3, :3], axis=1)
    assert err.max() < 0.2 * moved.max()  # ballistic limbs vs the keyed motion: close, not equal


def test_skinned_mesh_follows_the_bodies():
    scene = character()
    t = RagdollTemplate.from_scene(scene)
    world = World(dt=1 / 240, substeps=4, iterations=2)
    world.add_plane()
    place = mat4.translation([0, 0.6, 0])
    doll = Ragdoll(world, t, placement=place)
    anim = SceneAnimator(scene, warn=False)
    skin = scene.meshes[0].skin
    k = 3
    bone = skin.bone_names.index(t.names[k])
    vi, wt = skin.bone_vertices(bone)
    rigid_v = vi[wt >= 1.0 - 1e-9][:5]
    rest_body = doll.body_matrices()[k]
    world.step(240)
    pos, _ = anim.skin(anim.pose(doll.local()), 0)
    world_pos = mat4.transform_points(np.asarray(pos, np.float64)[rigid_v], place)
    # a vertex that only this bone moves stays put in the body's frame
    rest_local = mat4.transform_points(scene.meshes[0].positions[rigid_v] @ np.eye(3) + place[3, :3], mat4.inverse(rest_body))
    now_local = mat4.transform_points(world_pos, mat4.inverse(doll.body_matrices()[k]))
    np.testing.assert_allclose(now_local, rest_local, atol=2e-5)  # float32 skinning
    assert np.abs(doll.body_matrices()[k] - rest_body).max() > 0.01  # and it did move


def test_ragdoll_x_template(shared):
    import kinema

    path = shared("book", "cd", "Chap07", "Data", "ragdoll.x")
    scene = kinema.load(path)
    lo, hi = scene.bounds()
    t = RagdollTemplate.from_scene(scene, scale=1.8 / (hi[1] - lo[1]))
    assert 10 <= len(t) <= 24
    assert "Bip01_Pelvis" in t.names and "Bip01_Head" in t.names
    world = World()
    doll = Ragdoll(world, t, placement=mat4.translation([0, 1, 0]))
    assert doll.joint_gaps().max() < 1e-9
    np.testing.assert_allclose(doll.model(), scene.frames.model(), atol=1e-5)  # the file's matrices are 6-digit
    assert 50 < t.mass < 200


def test_drive_to_an_animated_pose():
    # soft springs toward the animated pose: a floating doll kicked about settles into it
    scene = character()
    t = RagdollTemplate.from_scene(scene)
    world = World(dt=1 / 240, substeps=4, gravity=(0, 0, 0), angular_damping=3.0, linear_damping=1.0)
    doll = Ragdoll(world, t, limits=JointLimits(None, None))  # the walk's arms hang beyond the default swing limit
    rng = np.random.default_rng(1)
    world.bodies.w[doll.bodies] = rng.normal(0, 2.0, (len(t), 3))
    anim = SceneAnimator(scene, warn=False)
    target = anim.pose(rigid(anim.evaluate(0.25, "walk").local)).model
    doll.drive_to(target, compliance=1e-4)
    world.step(240 * 3)
    q = world.bodies.q[doll.bodies]
    qt = quat.from_matrix(t.body_world(target))
    ks = np.flatnonzero(t.parent_body >= 0)
    rel = quat.multiply(quat.conjugate(q[t.parent_body[ks]]), q[ks])
    rel_t = quat.multiply(quat.conjugate(qt[t.parent_body[ks]]), qt[ks])
    assert np.abs(np.abs(np.sum(rel * rel_t, axis=1)) - 1).max() < 1e-3  # every joint at its target
    doll.drive_to(target, compliance=None)
    assert (world.joints.params[doll.joints, 26] < 0).all()  # drives off


def test_impulse_on_a_bone_moves_the_doll():
    scene = character()
    t = RagdollTemplate.from_scene(scene)
    world = World(gravity=(0, 0, 0))
    doll = Ragdoll(world, t)
    assert all(t.parent_body[k] < k for k in range(len(t)))  # parents first (spec test 18)
    head = doll.body("Head")
    doll.apply_impulse("Head", (0.0, 0.0, 10.0))
    assert world.bodies.v[head, 2] == pytest.approx(10.0 * world.bodies.inv_mass[head])
    world.step(60)
    # momentum is shared through the joints: the whole doll moves +Z with 10 N·s
    p = (world.bodies.v[doll.bodies] / world.bodies.inv_mass[doll.bodies, None]).sum(axis=0)
    np.testing.assert_allclose(p, [0, 0, 10.0], atol=1e-6)
