"""Synthetic characters for the rag doll tests."""

from __future__ import annotations

import numpy as np

from kinema.math import mat4
from kinema.scene import FrameHierarchy, Material, Mesh, Scene, Skin


def box_points(lo, hi, n=3):
    g = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)


def two_bone_scene() -> Scene:
    """Frames Root -> Upper (model origin (0, 1, 0)) -> Lower ((0, 1.5, 0)); a skinned point cloud.

    Upper carries the points in x, z in [-0.1, 0.1], y in [1.0, 1.5] (weight 1), Lower those in
    x, z in [-0.05, 0.05], y in [1.5, 2.0]; a ring of wide points at y = 1.5 is shared 0.3 / 0.7.
    """
    names = ["Root", "Upper", "Lower"]
    parents = np.array([-1, 0, 1])
    local = np.stack([mat4.identity(), mat4.translation([0, 1.0, 0]), mat4.translation([0, 0.5, 0])])
    up = box_points((-0.1, 1.0, -0.1), (0.1, 1.5, 0.1))
    lo = box_points((-0.05, 1.5, -0.05), (0.05, 2.0, 0.05))
    ring = box_points((-0.3, 1.5, -0.3), (0.3, 1.5, 0.3))
    pos = np.concatenate([up, lo, ring])
    nu, nl, nr = len(up), len(lo), len(ring)
    vi = np.r_[np.arange(nu), nu + nl + np.arange(nr), nu + np.arange(nl), nu + nl + np.arange(nr)]
    bone = np.r_[np.zeros(nu + nr, int), np.ones(nl + nr, int)]
    wt = np.r_[np.ones(nu), np.full(nr, 0.3), np.ones(nl), np.full(nr, 0.7)]
    model = FrameHierarchy(names, parents, local).model()
    skin = Skin(["Upper", "Lower"], np.stack([mat4.inverse(model[1]), mat4.inverse(model[2])]), vi, bone, wt)
    mesh = Mesh("cloud", pos, [3], [0, 1, 2], None, [Material("m")], frame=0, skin=skin)
    return Scene(FrameHierarchy(names, parents, local), [mesh], name="two-bone")
