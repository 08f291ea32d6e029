"""Small hand-built scenes for the glTF tests (every number here is chosen, not computed by kinema)."""

from __future__ import annotations

import numpy as np

from kinema.math import mat4, quat
from kinema.scene import Animation, AnimationSet, FrameHierarchy, KeyTrack, Material, Mesh, Scene, Skin
from kinema.scene.animation import MorphWeights


def quad_mesh(name: str = "quad", frame: int | None = 0, **kw) -> Mesh:
    """Two triangles making the unit square in z = 0, wound clockwise seen from -z (D3D front)."""
    pos = np.array([[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]], dtype=float)
    return Mesh(name, pos, [3, 3], [0, 1, 2, 0, 2, 3], frame=frame, **kw)


def morph_scene() -> Scene:
    """A quad with two morph targets and a weight animation of three keys."""
    deltas = np.zeros((2, 4, 3), np.float32)
    deltas[0, 2] = (0.0, 0.0, 0.5)   # "bulge": corner 2 moves 0.5 along +z (kinema, left-handed)
    deltas[1, :, 1] = 1.0            # "lift": the whole quad up by 1
    m = quad_mesh(morph_deltas=deltas, morph_names=["bulge", "lift"])
    frames = FrameHierarchy(["body"], np.array([-1]), mat4.translation([1.0, 2.0, 3.0])[None])
    w = MorphWeights("quad", KeyTrack([0.0, 10.0, 20.0], [[0.0, 0.0], [1.0, 0.25], [0.5, 1.0]]))
    s = AnimationSet("talk", [], ticks_per_second=10.0, morph=[w])
    return Scene(frames, [m], [s], ticks_per_second=10.0, name="morph")


def skin_scene(n_bones: int = 6) -> Scene:
    """A chain of ``n_bones`` frames; vertex 0 weighted on every bone (more than 4 influences),
    vertex 1 on bone 0 only, vertex 2 on none (follows the mesh frame), vertex 3 on the last bone.
    One set rotates every bone about z by 10° more per key."""
    names = [f"b{i}" for i in range(n_bones)]
    parents = np.arange(-1, n_bones - 1)
    local = np.stack([mat4.translation([0.0, 1.0, 0.0] if i else [0.5, 0.0, 0.0]) for i in range(n_bones)])
    frames = FrameHierarchy(names, parents, local)
    rest = frames.model()
    offsets = np.linalg.inv(rest)
    w0 = np.arange(1, n_bones + 1, dtype=float)
    w0 /= w0.sum()
    vertex = np.concatenate([np.zeros(n_bones, int), [1, 3]])
    bone = np.concatenate([np.arange(n_bones), [0, n_bones - 1]])
    weight = np.concatenate([w0, [1.0, 1.0]])
    skin = Skin(names, offsets, vertex, bone, weight)
    m = quad_mesh("skinned", frame=0, skin=skin)
    anims = []
    for i, n in enumerate(names):
        q = [quat.from_axis_angle([0, 0, 1], np.radians(10.0 * k * (i + 1))) for k in range(3)]
        anims.append(Animation(n, rotation=KeyTrack([0, 50, 100], q), position=KeyTrack([0, 100], [local[i, 3, :3]] * 2)))
    return Scene(frames, [m], [AnimationSet("bend", anims, 100.0)], ticks_per_second=100.0, name="skin")


def textured_scene(texture: str, path, material_kw=None) -> Scene:
    """A quad whose material names ``texture`` (resolved to ``path`` or None, as a loader would)."""
    mat = Material("tex", texture=texture, texture_path=path, **(material_kw or {}))
    m = quad_mesh(materials=[mat], uvs=np.array([[0, 1], [0, 0], [1, 0], [1, 1]], float))
    frames = FrameHierarchy(["root"], np.array([-1]), np.eye(4)[None])
    return Scene(frames, [m], [], name="tex")
