"""A procedural skinned character: 21 bones, two animation sets (``walk``, ``wave``).

Built entirely in code so ``kinema demo`` works on a fresh machine with no data files. The
character stands 1.8 units tall (metres) at the origin, facing -Z (toward a default camera),
its left side on +X; left-handed, +Y up, like every .X file. Each bone is a capped tube of quads
and octagons (so polygon triangulation is exercised) skinned with up to three influences that
blend across joints. Animation keys are rotation quaternions plus a position track on the hips,
at 4800 ticks per second (the DX9 exporters' rate).
"""

from __future__ import annotations

import math

import numpy as np

from ..math import mat4, quat
from ..scene import Animation, AnimationSet, FrameHierarchy, KeyTrack, Material, Mesh, Scene, Skin

__all__ = ["character", "BONES", "TICKS_PER_SECOND"]

TICKS_PER_SECOND = 4800.0

# name, parent, joint position in model space (rest pose: T-pose), end point, radius, material
BONES: list[tuple[str, str | None, tuple[float, float, float], tuple[float, float, float], float, int]] = [
    ("Hips", None, (0.0, 1.00, 0.0), (0.0, 1.10, 0.0), 0.15, 1),
    ("Spine", "Hips", (0.0, 1.10, 0.0), (0.0, 1.30, 0.0), 0.14, 0),
    ("Chest", "Spine", (0.0, 1.30, 0.0), (0.0, 1.50, 0.0), 0.17, 0),
    ("Neck", "Chest", (0.0, 1.50, 0.0), (0.0, 1.60, 0.0), 0.05, 2),
    ("Head", "Neck", (0.0, 1.60, 0.0), (0.0, 1.82, 0.0), 0.11, 2),
    ("L_Clavicle", "Chest", (0.04, 1.46, 0.0), (0.18, 1.46, 0.0), 0.06, 0),
    ("L_UpperArm", "L_Clavicle", (0.18, 1.46, 0.0), (0.45, 1.46, 0.0), 0.055, 0),
    ("L_Forearm", "L_UpperArm", (0.45, 1.46, 0.0), (0.70, 1.46, 0.0), 0.045, 2),
    ("L_Hand", "L_Forearm", (0.70, 1.46, 0.0), (0.80, 1.46, 0.0), 0.04, 2),
    ("R_Clavicle", "Chest", (-0.04, 1.46, 0.0), (-0.18, 1.46, 0.0), 0.06, 0),
    ("R_UpperArm", "R_Clavicle", (-0.18, 1.46, 0.0), (-0.45, 1.46, 0.0), 0.055, 0),
    ("R_Forearm", "R_UpperArm", (-0.45, 1.46, 0.0), (-0.70, 1.46, 0.0), 0.045, 2),
    ("R_Hand", "R_Forearm", (-0.70, 1.46, 0.0), (-0.80, 1.46, 0.0), 0.04, 2),
    ("L_Thigh", "Hips", (0.10, 0.95, 0.0), (0.10, 0.52, 0.0), 0.075, 1),
    ("L_Shin", "L_Thigh", (0.10, 0.52, 0.0), (0.10, 0.09, 0.0), 0.06, 1),
    ("L_Foot", "L_Shin", (0.10, 0.09, 0.0), (0.10, 0.04, -0.12), 0.05, 3),
    ("L_Toe", "L_Foot", (0.10, 0.04, -0.12), (0.10, 0.03, -0.20), 0.04, 3),
    ("R_Thigh", "Hips", (-0.10, 0.95, 0.0), (-0.10, 0.52, 0.0), 0.075, 1),
    ("R_Shin", "R_Thigh", (-0.10, 0.52, 0.0), (-0.10, 0.09, 0.0), 0.06, 1),
    ("R_Foot", "R_Shin", (-0.10, 0.09, 0.0), (-0.10, 0.04, -0.12), 0.05, 3),
    ("R_Toe", "R_Foot", (-0.10, 0.04, -0.12), (-0.10, 0.03, -0.20), 0.04, 3),
]

_MATERIALS = [
    ("Shirt", (0.20, 0.45, 0.80, 1.0), 20.0, (0.3, 0.3, 0.3)),
    ("Trousers", (0.25, 0.25, 0.30, 1.0), 5.0, (0.1, 0.1, 0.1)),
    ("Skin", (0.93, 0.75, 0.62, 1.0), 10.0, (0.2, 0.2, 0.2)),
    ("Shoes", (0.35, 0.20, 0.10, 1.0), 40.0, (0.5, 0.5, 0.5)),
]

SEGMENTS = 8
RINGS = 5
BLEND = 0.3  # fraction of a bone's length over which it blends with its neighbour


def _tube(p0: np.ndarray, p1: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
    """Rings of a capped tube from p0 to p1: positions, ring parameter u per vertex, faces (CW outward)."""
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    a = axis / length
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    b1 = np.cross(a, helper)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(a, b1)
    ang = np.arange(SEGMENTS) * (2 * math.pi / SEGMENTS)
    us = np.linspace(0.0, 1.0, RINGS)
    # Slight bulge in the middle so limbs read as limbs.
    prof = radius * (0.9 + 0.2 * np.sin(us * math.pi))
    pos = []
    u_of = []
    for u, r in zip(us, prof):
        c = p0 + axis * u
        ring = c + r * (np.cos(ang)[:, None] * b1 + np.sin(ang)[:, None] * b2)
        pos.append(ring)
        u_of.append(np.full(SEGMENTS, u))
    positions = np.concatenate(pos)
    u_all = np.concatenate(u_of)
    faces: list[list[int]] = []
    for r in range(RINGS - 1):
        for s in range(SEGMENTS):
            s2 = (s + 1) % SEGMENTS
            faces.append([r * SEGMENTS + s, r * SEGMENTS + s2, (r + 1) * SEGMENTS + s2, (r + 1) * SEGMENTS + s])
    faces.append(list(range(SEGMENTS)))  # cap at p0 (octagon)
    last = (RINGS - 1) * SEGMENTS
    faces.append([last + s for s in range(SEGMENTS)])  # cap at p1
    center = (p0 + p1) / 2
    fixed = []
    for f in faces:
        v = positions[f]
        n = np.cross(v[1] - v[0], v[2] - v[0])
        out = v.mean(0) - center
        if len(f) == SEGMENTS:  # caps point along the axis
            out = -a if f[0] == 0 else a
        fixed.append(f if np.dot(n, out) > 0 else f[::-1])
    return positions, u_all, fixed


def _rest_local(names: list[str], parents: list[int]) -> np.ndarray:
    joints = {n: np.array(j) for n, _, j, _, _, _ in BONES}
    local = np.zeros((len(names), 4, 4))
    for i, n in enumerate(names):
        if n == "Character":
            local[i] = mat4.identity()
        else:
            p = names[parents[i]]
            parent_joint = joints.get(p, np.zeros(3))
            local[i] = mat4.translation(joints[n] - parent_joint)
    return local


def _build_mesh(names: list[str], frame_index: dict[str, int]) -> Mesh:
    bone_index = {b[0]: i for i, b in enumerate(BONES)}
    children: dict[str, list[str]] = {}
    for n, p, *_ in BONES:
        if p:
            children.setdefault(p, []).append(n)
    all_pos, faces, face_mat = [], [], []
    vi, bi, wi = [], [], []
    base = 0
    for name, parent, j0, j1, radius, mat in BONES:
        p0, p1 = np.array(j0), np.array(j1)
        pos, u, fs = _tube(p0, p1, radius)
        n = len(pos)
        b = bone_index[name]
        # Blend with the parent near the joint (u=0) and with a single continuing child near u=1.
        w_parent = np.where((parent is not None) & (u < BLEND), 0.5 * (1.0 - u / BLEND), 0.0)
        kids = children.get(name, [])
        w_child = np.where((len(kids) == 1) & (u > 1 - BLEND), 0.5 * (u - (1 - BLEND)) / BLEND, 0.0)
        w_self = 1.0 - w_parent - w_child
        for k in range(n):
            for bone, w in ((b, w_self[k]), (bone_index.get(parent or "", -1), w_parent[k]), (bone_index[kids[0]] if len(kids) == 1 else -1, w_child[k])):
                if bone >= 0 and w > 0:
                    vi.append(base + k)
                    bi.append(bone)
                    wi.append(w)
        all_pos.append(pos)
        faces.extend([[base + i for i in f] for f in fs])
        face_mat.extend([mat] * len(fs))
        base += n
    positions = np.concatenate(all_pos)
    vi_a, bi_a, wi_a = np.array(vi), np.array(bi), np.array(wi)
    order = np.lexsort((vi_a, bi_a))  # group by bone as SkinWeights does
    bind_model = {}
    for name, _, j0, *_ in BONES:
        bind_model[name] = mat4.translation(np.array(j0))
    offsets = np.stack([mat4.inverse(bind_model[b[0]]) for b in BONES])
    skin = Skin([b[0] for b in BONES], offsets, vi_a[order], bi_a[order], wi_a[order], max_weights_per_vertex=3)
    mats = [Material(n, d, p, s, (0, 0, 0)) for n, d, p, s in _MATERIALS]
    # Texture coordinates: cylindrical, for completeness (the character is untextured).
    c = positions - positions.mean(0)
    uvs = np.stack([0.5 + np.arctan2(c[:, 0], c[:, 2]) / (2 * math.pi), 1.0 - positions[:, 1] / 1.9], axis=1)
    sizes = np.array([len(f) for f in faces])
    return Mesh(
        "CharacterMesh", positions, sizes, np.concatenate(faces), np.array(face_mat), mats,
        frame=frame_index["Character"], uvs=uvs, skin=skin,
    )


def _rot_track(times: np.ndarray, matrices: list[np.ndarray]) -> KeyTrack:
    return KeyTrack(times, quat.from_matrix(np.stack(matrices)))


def _deg(a: float) -> float:
    return a * math.pi / 180.0


def _walk(names: list[str], rest: np.ndarray, frame_index: dict[str, int]) -> AnimationSet:
    """A 1 s walk cycle in place, 17 keys: rotation + rest-offset position keys on limbs, a bobbing position on Hips."""
    n = 17
    phase = np.linspace(0.0, 2 * math.pi, n)
    times = np.linspace(0.0, TICKS_PER_SECOND, n)
    anims: list[Animation] = []

    def rot(name: str, mats: list[np.ndarray]) -> None:
        # Keys replace a bone's whole local matrix (S·R·T, book semantics): keep its rest offset as T.
        offset = np.tile(rest[frame_index[name], 3, :3], (len(times), 1))
        anims.append(Animation(name, rotation=_rot_track(times, mats), position=KeyTrack(times, offset)))

    hips_rest = rest[frame_index["Hips"], 3, :3]
    bob = np.stack([hips_rest + np.array([0.0, 0.025 * math.cos(2 * p) - 0.02, 0.0]) for p in phase])
    anims.append(Animation("Hips", rotation=_rot_track(times, [mat4.rotation_y(_deg(6) * math.sin(p)) for p in phase]),
                           position=KeyTrack(times, bob)))
    rot("Spine", [mat4.rotation_y(_deg(-8) * math.sin(p)) for p in phase])
    rot("Chest", [mat4.rotation_x(_deg(4)) for _ in phase])
    rot("Neck", [mat4.identity() for _ in phase])
    rot("Head", [mat4.rotation_y(_deg(4) * math.sin(p)) for p in phase])
    for side, sgn in (("L", 1.0), ("R", -1.0)):
        s = sgn
        rot(f"{side}_Thigh", [mat4.rotation_x(_deg(28) * s * math.sin(p)) for p in phase])
        # The knee flexes while its leg swings forward (cos(p) > 0 for the left leg).
        rot(f"{side}_Shin", [mat4.rotation_x(-_deg(45) * max(0.0, s * math.cos(p))) for p in phase])
        rot(f"{side}_Foot", [mat4.rotation_x(_deg(10) * s * math.sin(p)) for p in phase])
        rot(f"{side}_Toe", [mat4.identity() for _ in phase])
        # Arms hang (rotate about Z toward the body) and swing opposite to the legs.
        down = mat4.rotation_z(_deg(-75) * s)
        rot(f"{side}_Clavicle", [mat4.identity() for _ in phase])
        rot(f"{side}_UpperArm", [down @ mat4.rotation_x(-_deg(22) * s * math.sin(p)) for p in phase])
        rot(f"{side}_Forearm", [mat4.rotation_y(_deg(20) * s) @ mat4.rotation_x(-_deg(8) * (1 + s * math.sin(p))) for p in phase])
        rot(f"{side}_Hand", [mat4.identity() for _ in phase])
    return AnimationSet("walk", anims, ticks_per_second=TICKS_PER_SECOND)


def _wave(names: list[str], rest: np.ndarray, frame_index: dict[str, int]) -> AnimationSet:
    """A 2 s wave of the right hand; the rest of the body idles."""
    n = 21
    phase = np.linspace(0.0, 2 * math.pi, n)
    times = np.linspace(0.0, 2 * TICKS_PER_SECOND, n)
    anims: list[Animation] = []

    def rot(name: str, mats: list[np.ndarray]) -> None:
        # Keys replace a bone's whole local matrix (S·R·T, book semantics): keep its rest offset as T.
        offset = np.tile(rest[frame_index[name], 3, :3], (len(times), 1))
        anims.append(Animation(name, rotation=_rot_track(times, mats), position=KeyTrack(times, offset)))

    hips_rest = rest[frame_index["Hips"], 3, :3]
    anims.append(Animation("Hips", rotation=_rot_track(times, [mat4.identity() for _ in phase]),
                           position=KeyTrack(times, np.stack([hips_rest + [0.0, 0.008 * math.sin(p), 0.0] for p in phase]))))
    rot("Spine", [mat4.rotation_z(_deg(3) * math.sin(p)) for p in phase])
    rot("Chest", [mat4.rotation_x(_deg(2) * math.sin(2 * p)) for p in phase])
    rot("Neck", [mat4.identity() for _ in phase])
    rot("Head", [mat4.rotation_z(_deg(-8)) @ mat4.rotation_y(_deg(10) * math.sin(p)) for p in phase])
    rot("L_Clavicle", [mat4.identity() for _ in phase])
    rot("L_UpperArm", [mat4.rotation_z(_deg(-78)) for _ in phase])
    rot("L_Forearm", [mat4.rotation_y(_deg(15)) for _ in phase])
    rot("L_Hand", [mat4.identity() for _ in phase])
    rot("R_Clavicle", [mat4.rotation_z(_deg(-10)) for _ in phase])
    rot("R_UpperArm", [mat4.rotation_z(_deg(-70)) @ mat4.rotation_y(_deg(20)) for _ in phase])
    rot("R_Forearm", [mat4.rotation_z(_deg(-60) + _deg(28) * math.sin(3 * p)) for p in phase])
    rot("R_Hand", [mat4.rotation_z(_deg(10) * math.sin(3 * p)) for p in phase])
    for side in ("L", "R"):
        for part in ("Thigh", "Shin", "Foot", "Toe"):
            rot(f"{side}_{part}", [mat4.identity() for _ in phase])
    return AnimationSet("wave", anims, ticks_per_second=TICKS_PER_SECOND)


def character() -> Scene:
    """The built-in skinned character: 22 frames (a ``Character`` root + 21 bones), one mesh, two sets."""
    order: list[str] = ["Character"]
    parent_of = {n: (p or "Character") for n, p, *_ in BONES}
    kids: dict[str, list[str]] = {}
    for n, p, *_ in BONES:
        kids.setdefault(p or "Character", []).append(n)

    def visit(n: str) -> None:
        for c in kids.get(n, []):
            order.append(c)
            visit(c)

    visit("Character")
    index = {n: i for i, n in enumerate(order)}
    parents = [-1] + [index[parent_of[n]] for n in order[1:]]
    local = _rest_local(order, parents)
    frames = FrameHierarchy(order, np.array(parents), local)
    mesh = _build_mesh(order, index)
    sets = [_walk(order, local, index), _wave(order, local, index)]
    return Scene(frames, [mesh], sets, ticks_per_second=TICKS_PER_SECOND, name="builtin-character")
