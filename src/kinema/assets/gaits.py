"""Procedural gaits for the built-in character: walks and runs that travel (root motion in the clip).

Each gait is made the way a motion editor would key it: the feet follow planted stance phases and
lifted swing arcs, the hips travel at the gait's speed, and the legs are solved with
:func:`kinema.anim.ik.two_bone_ik` at every key -- so the feet do not slide, and the clip carries
its own root motion on the ``Hips`` joint (extract it with :mod:`kinema.anim.rootmotion`).

:func:`locomotion_character` is the built-in character with a set of such gaits (idle, walks,
runs, strafes, a backward walk); :data:`GAITS` describes them, including each clip's foot-contact
phases (the sync markers of a blend space).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..anim.ik import two_bone_ik
from ..anim.skeleton import Skeleton
from ..math import mat4, quat
from ..scene import Animation, AnimationSet, KeyTrack, Scene
from .character import TICKS_PER_SECOND, character

__all__ = ["Gait", "GAITS", "gait_set", "locomotion_character"]


@dataclass(frozen=True)
class Gait:
    """One locomotion cycle. ``velocity`` is (x, z) in m/s in the character's frame (it faces -Z);
    ``period`` the cycle length in s; ``duty`` the stance fraction of a foot; ``left_contact`` the
    cycle phase (0..1) at which the left heel strikes (the right one strikes half a cycle later)."""

    name: str
    velocity: tuple[float, float]
    period: float
    duty: float = 0.6
    left_contact: float = 0.0
    hip_drop: float = 0.04
    bob: float = 0.02
    lift: float = 0.07
    arm_swing: float = 22.0
    lean: float = 4.0

    @property
    def speed(self) -> float:
        return math.hypot(*self.velocity)

    @property
    def contacts(self) -> tuple[float, float]:
        """Left and right heel-strike phases (the blend-space sync markers)."""
        return (self.left_contact % 1.0, (self.left_contact + 0.5) % 1.0)


GAITS: tuple[Gait, ...] = (
    Gait("idle", (0.0, 0.0), 2.0, duty=1.0, hip_drop=0.02, bob=0.006, lift=0.0, arm_swing=3.0, lean=1.0),
    Gait("walk_forward", (0.0, -1.2), 0.9, duty=0.6, hip_drop=0.06),
    Gait("run", (0.0, -3.6), 0.72, duty=0.25, left_contact=0.15, hip_drop=0.1, bob=0.03, lift=0.16, arm_swing=40.0, lean=10.0),
    Gait("strafe_left", (0.8, 0.0), 1.0, duty=0.6, hip_drop=0.09, lift=0.06, arm_swing=6.0, lean=0.0),
    Gait("strafe_right", (-0.8, 0.0), 1.0, duty=0.6, hip_drop=0.09, lift=0.06, arm_swing=6.0, lean=0.0),
    Gait("walk_back", (0.0, 0.9), 1.0, duty=0.6, hip_drop=0.09, lift=0.06, arm_swing=12.0, lean=-2.0),
)


def _deg(a: float) -> float:
    return a * math.pi / 180.0


def gait_set(scene: Scene, gait: Gait, keys_per_cycle: int = 32) -> AnimationSet:
    """The animation set of ``gait`` for the built-in character's skeleton in ``scene``."""
    sk = Skeleton(scene.frames)
    idx = {n: i for i, n in enumerate(sk.names)}
    rest = sk.rest
    # a uniform grid plus every heel strike and toe-off, so each event falls on a key
    events = [(c + e) % 1.0 for c in gait.contacts for e in (0.0, gait.duty % 1.0)]
    phase = np.unique(np.round(np.concatenate([np.linspace(0.0, 1.0, keys_per_cycle + 1), events]), 9))
    n = len(phase)
    t = phase * gait.period
    ticks = phase * gait.period * TICKS_PER_SECOND
    vel = np.array([gait.velocity[0], 0.0, gait.velocity[1]])
    speed = gait.speed
    d = vel / speed if speed > 0 else np.array([0.0, 0.0, -1.0])
    stride = speed * gait.duty * gait.period  # distance the body travels during one stance

    local = sk.rest_pose(n)
    hips = idx["Hips"]
    hip_rest = rest[hips, 3, :3]
    bob = -gait.bob * np.cos(4 * math.pi * (phase - gait.left_contact))  # lowest at each heel strike, two a cycle
    local[:, hips, 3, :3] = hip_rest + np.outer(t, vel) + np.stack([np.zeros(n), bob - gait.hip_drop, np.zeros(n)], 1)
    sway = np.sin(2 * math.pi * (phase - gait.left_contact))
    local[:, hips, :3, :3] = mat4.rotation_y(_deg(5 if speed else 1) * sway)[..., :3, :3] @ mat4.rotation_x(_deg(gait.lean))[:3, :3]
    local[:, idx["Spine"], :3, :3] = mat4.rotation_y(_deg(-8 if speed else -1) * sway)[..., :3, :3]
    for side, sgn in (("L", 1.0), ("R", -1.0)):
        s = sgn * (gait.arm_swing / 22.0)
        down = mat4.rotation_z(_deg(-75) * sgn)
        arm = np.stack([down @ mat4.rotation_x(-_deg(22) * s * math.sin(2 * math.pi * (p - gait.left_contact) + math.pi / 2)) for p in phase])
        local[:, idx[f"{side}_UpperArm"], :3, :3] = arm[:, :3, :3]
        local[:, idx[f"{side}_Forearm"], :3, :3] = (mat4.rotation_y(_deg(20) * sgn) @ mat4.rotation_x(-_deg(10 + gait.arm_swing / 2)))[:3, :3]
    model = sk.model(local)

    for side, offset in (("L", gait.contacts[0]), ("R", gait.contacts[1])):
        thigh, shin, foot = idx[f"{side}_Thigh"], idx[f"{side}_Shin"], idx[f"{side}_Foot"]
        ankle_rest = sk.model()[foot, 3, :3]
        psi = (phase - offset) % 1.0
        stance = psi < gait.duty
        sw = np.clip((psi - gait.duty) / max(1.0 - gait.duty, 1e-9), 0.0, 1.0)
        r = np.where(stance, stride / 2 - stride * psi / max(gait.duty, 1e-9), -stride / 2 + stride * (0.5 - 0.5 * np.cos(math.pi * sw)))
        lift = np.where(stance, 0.0, gait.lift * np.sin(math.pi * sw))
        body = np.outer(t, vel)
        target = np.column_stack([ankle_rest[0] + body[:, 0], ankle_rest[1] + lift, ankle_rest[2] + body[:, 2]]) + r[:, None] * d
        knee = model[:, shin, 3, :3]
        local, model, _ = two_bone_ik(sk, local, model, (thigh, shin, foot), target, knee + np.array([0.0, 0.0, -1.0]))
        # keep the foot level with the ground (its rest orientation in model space)
        want = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        want[:, 3, :3] = model[:, foot, 3, :3]
        local[:, foot] = want @ np.linalg.inv(model[:, shin])
        model = sk.model(local)

    animated = ["Hips", "Spine", "Chest", "Neck", "Head"] + [f"{s}_{p}" for s in "LR" for p in ("Clavicle", "UpperArm", "Forearm", "Hand", "Thigh", "Shin", "Foot", "Toe")]
    anims = []
    for name in animated:
        j = idx[name]
        m = local[:, j]
        anims.append(Animation(name, rotation=KeyTrack(ticks, quat.from_matrix(m[:, :3, :3])), position=KeyTrack(ticks, m[:, 3, :3].copy())))
    return AnimationSet(gait.name, anims, ticks_per_second=TICKS_PER_SECOND)


def locomotion_character(gaits: tuple[Gait, ...] = GAITS) -> Scene:
    """The built-in character with the locomotion gaits added to its ``walk`` and ``wave`` sets."""
    scene = character()
    scene.animation_sets = scene.animation_sets + [gait_set(scene, g) for g in gaits]
    scene.name = "builtin-locomotion"
    return scene
