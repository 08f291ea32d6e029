"""Retargeting: names across conventions, matching skeletons keep joint angles, tiny.x <-> built-in."""

import numpy as np
import pytest

from kinema.anim import SceneAnimator, Skeleton
from kinema.anim.retarget import Retargeter, bind_pose, bone_map, canonical_name
from kinema.assets import character

MIXAMO = {
    "Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine", "Chest": "mixamorig:Spine2", "Neck": "mixamorig:Neck",
    "Head": "mixamorig:Head", "L_Clavicle": "mixamorig:LeftShoulder", "L_UpperArm": "mixamorig:LeftArm",
    "L_Forearm": "mixamorig:LeftForeArm", "L_Hand": "mixamorig:LeftHand", "R_Clavicle": "mixamorig:RightShoulder",
    "R_UpperArm": "mixamorig:RightArm", "R_Forearm": "mixamorig:RightForeArm", "R_Hand": "mixamorig:RightHand",
    "L_Thigh": "mixamorig:LeftUpLeg", "L_Shin": "mixamorig:LeftLeg", "L_Foot": "mixamorig:LeftFoot",
    "L_Toe": "mixamorig:LeftToeBase", "R_Thigh": "mixamorig:RightUpLeg", "R_Shin": "mixamorig:RightLeg",
    "R_Foot": "mixamorig:RightFoot", "R_Toe": "mixamorig:RightToeBase", "Character": "Armature",
}


@pytest.mark.parametrize("name,want", [
    ("Bip01_L_Thigh", "l_thigh"), ("Bip01_R_Calf", "r_shin"), ("Bip01_Pelvis", "hips"), ("mixamorig:LeftUpLeg", "l_thigh"),
    ("mixamorig:RightForeArm", "r_forearm"), ("thigh.L", "l_thigh"), ("L_Toe", "l_toe"), ("Bip01_L_Toe0", "l_toe"),
    ("Head", "head"), ("Bip01_L_Finger01", None), ("Dummy21", None), ("Bip01_Footsteps", None), ("LeftHand", "l_hand"),
])
def test_canonical_names(name, want):
    assert canonical_name(name) == want


def scaled_renamed(scene):
    """The built-in skeleton renamed Mixamo-style with longer legs and shorter arms."""
    sk = Skeleton(scene.frames)
    rest = sk.rest.copy()
    for j, n in enumerate(sk.names):
        if any(k in n for k in ("Thigh", "Shin", "Foot", "Toe")):
            rest[j, 3, :3] *= 1.25
        elif any(k in n for k in ("Arm", "Hand")):
            rest[j, 3, :3] *= 0.8
    return Skeleton.from_arrays([MIXAMO[n] for n in sk.names], sk.parents, rest)


def test_matching_skeletons_keep_joint_angles():
    scene = character()
    an = SceneAnimator(scene, warn=False, normalize_rotations=True)  # unit keys: source locals are rotations
    src = an.skeleton
    tgt = scaled_renamed(scene)
    m = bone_map(src, tgt)
    assert len(m) == 21 and all(tgt.names[t] == MIXAMO[src.names[s]] for t, s in m.items())
    rt = Retargeter(src, tgt)
    np.testing.assert_allclose(rt.basis, np.eye(3), atol=1e-12)
    t = np.linspace(0, 1, 13)
    sl = an.evaluate(t, "walk").local
    tl = rt(sl)
    # joint angles in the bind-pose frame: inv(bind local) @ local, rotation parts
    for tj, sj in m.items():
        if tj == 0:
            continue
        ds = np.swapaxes(src.rest[sj, :3, :3], -1, -2) @ sl[:, sj, :3, :3]
        dt = np.swapaxes(tgt.rest[tj, :3, :3], -1, -2) @ tl[:, tj, :3, :3]
        np.testing.assert_allclose(dt, ds, atol=1e-5)
    # bone lengths are the target's; the hips travel is scaled by the hip heights (legs 1.25x)
    np.testing.assert_allclose(np.linalg.norm(tl[:, tgt.index("mixamorig:LeftLeg"), 3, :3], axis=-1), 1.25 * 0.43, atol=1e-9)
    hip_s = an.evaluate(t, "walk").model[:, src.index("Hips"), 3, :3] - src.model()[src.index("Hips"), 3, :3]
    hip_t = tgt.model(tl)[:, tgt.index("mixamorig:Hips"), 3, :3] - tgt.model()[tgt.index("mixamorig:Hips"), 3, :3]
    np.testing.assert_allclose(hip_t, hip_s * rt.root_scale, atol=1e-9)


@pytest.mark.shared
def test_tiny_walk_on_the_builtin_character_and_back(shared):
    import kinema

    tiny = kinema.load(shared("book", "cd", "Chap04", "Data", "tiny.x"))
    ta = SceneAnimator(tiny, warn=False)
    ca = SceneAnimator(character(), warn=False)
    tb = bind_pose(tiny)
    there = Retargeter(ta.skeleton, ca.skeleton, source_bind=tb)
    back = Retargeter(ca.skeleton, ta.skeleton, target_bind=tb)
    assert len(there.map) >= 19
    # tiny faces +Z with its left at -X; the built-in faces -Z with its left at +X
    np.testing.assert_allclose(there.basis @ there.basis.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(there.basis) == pytest.approx(1.0)
    assert there.basis[1, 1] > 0.95  # tiny (after its hierarchy) is Y-up like the built-in character
    times = np.linspace(0, ta.clip().duration, 24, endpoint=False)
    src = ta.evaluate(times)
    on_char = there(src.local)
    cm = ca.skeleton.model(on_char)
    # it walks: the feet pass each other (left ahead, then behind) by more than 10 cm
    lf, rf = ca.skeleton.index("L_Foot"), ca.skeleton.index("R_Foot")
    gap = cm[:, lf, 3, 2] - cm[:, rf, 3, 2]
    assert gap.max() > 0.1 and gap.min() < -0.1
    r = cm[:, :, :3, :3]
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-9)
    # and back: every bone mapped both ways has its world rotation (relative to bind) returned
    again = ta.skeleton.model(back(on_char))
    from kinema.anim.retarget import _rot
    for tj, sj in back.map.items():
        if there.map.get(sj) == tj:
            d0 = np.swapaxes(_rot(tb[tj]), -1, -2) @ _rot(src.model[:, tj])
            d1 = np.swapaxes(_rot(tb[tj]), -1, -2) @ _rot(again[:, tj])
            np.testing.assert_allclose(d1, d0, atol=1e-6, err_msg=ta.skeleton.names[tj])
