"""Small hand-made scenes for the animation tests (built from kinema.scene objects)."""

from __future__ import annotations

import numpy as np

from kinema.math import mat4
from kinema.scene import Animation, AnimationSet, FrameHierarchy, KeyTrack, Mesh, Scene, Skin


def chain(locals_: list[np.ndarray], names: list[str] | None = None, parents: list[int] | None = None) -> FrameHierarchy:
    n = len(locals_)
    names = names or [f"J{i}" for i in range(n)]
    parents = parents if parents is not None else [-1] + list(range(n - 1))
    return FrameHierarchy(names, np.array(parents), np.stack(locals_))


def point_mesh(points, bones: list[str], offsets, influences, frame=None, normals=None) -> Mesh:
    """A mesh of isolated points (degenerate triangles) with the given skin influences."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    n = len(pts)
    tri = np.array([[i, (i + 1) % n, (i + 2) % n] for i in range(n)]).reshape(-1) if n >= 3 else np.zeros(0, int)
    v, b, w = (np.array(x) for x in zip(*influences)) if influences else (np.zeros(0, int),) * 2 + (np.zeros(0),)
    skin = Skin(bones, np.asarray(offsets, dtype=float).reshape(len(bones), 4, 4), v, b, w) if bones else None
    return Mesh("points", pts, np.full(len(tri) // 3, 3), tri, frame=frame, skin=skin, normals=normals)


def scene(frames: FrameHierarchy, meshes=(), sets=(), tps=None) -> Scene:
    return Scene(frames, list(meshes), list(sets), ticks_per_second=tps)


def set_of(name, *anims: Animation, tps=None) -> AnimationSet:
    return AnimationSet(name, list(anims), ticks_per_second=tps)


def track(times, values) -> KeyTrack:
    return KeyTrack(np.asarray(times, float), np.asarray(values, float))


def rot_y_quat(deg: float) -> np.ndarray:
    from kinema.math import quat

    return quat.from_axis_angle([0, 1, 0], np.radians(deg))


I4 = np.eye(4)
__all__ = ["chain", "point_mesh", "scene", "set_of", "track", "rot_y_quat", "I4", "mat4"]
