"""Cloth meets the scene: cloth from .X meshes, two-sided drawables, capes pinned to bones, bone capsules.

- :func:`cloth_from_scene_mesh` builds a :class:`~kinema.physics.cloth.Cloth` (or a soft body) from a
  mesh of a loaded .X scene with the file's ``ClothMasses``/``ClothSprings`` applied as the book does.
- :func:`two_sided` / :func:`cloth_drawable` write the simulated points back to the mesh the renderer
  draws (``Drawable.positions/normals``, normals rebuilt every step), with a back-facing copy so the
  cloth shows both sides (the book turns culling off).
- :class:`BonePins` pins cloth points to frames of an animated character: each pinned point keeps its
  offset in its frame's space, so it follows the bone.
- :func:`bone_capsules` turns a capsule :class:`~kinema.physics.ragdoll.RagdollTemplate` in a pose
  into ``(C, 7)`` capsule colliders (segment ends and radius) for the cloth.
"""

from __future__ import annotations

import copy

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import mat4
from ..scene import Drawable, Mesh
from .cloth import Cloth
from .xcloth import cloth_from_scene

__all__ = ["cloth_from_scene_mesh", "two_sided", "cloth_drawable", "BonePins", "bone_capsules"]

F64 = NDArray[np.float64]


def cloth_from_scene_mesh(scene, mesh_index: int = 0, *, cls: type[Cloth] = Cloth, **kw) -> Cloth:
    """The book's ``cClothMesh::Create(mesh, file)``: one point per vertex of ``scene.meshes[mesh_index]``
    (its vertex positions with its frame's matrix applied, as ``D3DXLoadMeshFromX`` gives them), edge springs, then the file's
    ClothMasses/ClothSprings. Extra keywords go to :meth:`Cloth.from_mesh`."""
    if not scene.meshes:
        raise InputError("the scene has no mesh to make cloth from")
    if not (0 <= mesh_index < len(scene.meshes)):
        raise InputError(f"mesh index {mesh_index} out of range 0..{len(scene.meshes) - 1}")
    kw.setdefault("springs", "edges")
    mesh = scene.meshes[mesh_index]
    if mesh.frame is not None and not mesh.is_skinned:  # D3DXLoadMeshFromX applies the frame matrices
        mesh = copy.copy(mesh)
        mesh.positions = mat4.transform_points(mesh.positions, scene.mesh_world(scene.meshes[mesh_index]))
    return cls.from_mesh(mesh, xcloth=tuple(cloth_from_scene(scene)), **kw)


def two_sided(mesh: Mesh) -> Mesh:
    """A copy of ``mesh`` (triangulated) with every triangle twice: as given and reversed, on a second
    copy of the vertices (whose normals :func:`cloth_drawable` flips). Vertex ``i`` and ``i + V`` are
    the two sides of vertex ``i``."""
    tri = np.asarray(mesh.triangles, np.int32)
    nv = mesh.n_vertices
    faces = np.concatenate([tri, tri[:, ::-1] + nv])
    mats = np.asarray(mesh.triangle_materials, np.int32)
    uv = mesh.uvs
    if uv is None and any(m.texture for m in mesh.materials):  # textured without uvs (cape.X): planar uvs
        lo, hi = mesh.bounds()
        axes = np.argsort(hi - lo)[::-1][:2]
        uv = (mesh.positions[:, axes] - lo[axes]) / np.where(hi[axes] > lo[axes], hi[axes] - lo[axes], 1.0)
    uvs = None if uv is None else np.concatenate([uv, uv])
    return Mesh(f"{mesh.name}|two-sided", np.concatenate([mesh.positions, mesh.positions]), np.full(len(faces), 3),
                faces.reshape(-1), np.concatenate([mats, mats]), list(mesh.materials), uvs=uvs)


def cloth_drawable(cloth: Cloth, mesh: Mesh, world: ArrayLike | None = None) -> Drawable:
    """The cloth's current points (and normals) on ``mesh`` -- the cloth's own mesh, or its
    :func:`two_sided` copy -- in file vertex order."""
    p = cloth.vertex_positions()
    n = cloth.vertex_normals()
    if mesh.n_vertices == 2 * len(p):
        p, n = np.concatenate([p, p]), np.concatenate([n, -n])
    elif mesh.n_vertices != len(p):
        raise InputError(f"cloth has {len(p)} vertices but mesh {mesh.name!r} has {mesh.n_vertices}")
    return Drawable(mesh, world=mat4.identity() if world is None else np.asarray(world, np.float64), positions=p, normals=n)


class BonePins:
    """Pinned cloth points attached to frames: ``pins(frame_world)`` gives every point's pin position.

    ``frames[i]`` is the frame point ``i`` follows (-1: none; its pin is its current position) and
    ``local[i]`` its position in that frame's space at attachment time."""

    def __init__(self, cloth: Cloth, frame_world: ArrayLike, frames: ArrayLike) -> None:
        fw = np.asarray(frame_world, np.float64)
        self.frames = np.asarray(frames, np.intp).reshape(-1)
        if len(self.frames) != cloth.n_points:
            raise InputError(f"{len(self.frames)} frame ids for {cloth.n_points} cloth points")
        self.local = cloth.x.copy()
        sel = self.frames >= 0
        inv = np.linalg.inv(fw[self.frames[sel]])
        h = np.concatenate([cloth.x[sel], np.ones((int(sel.sum()), 1))], axis=1)
        self.local[sel] = np.einsum("ni,nij->nj", h, inv)[:, :3]
        self.cloth = cloth

    @classmethod
    def nearest(cls, cloth: Cloth, frame_world: ArrayLike, candidates: ArrayLike) -> "BonePins":
        """Attach every pinned point to the nearest of the ``candidates`` frames (by frame origin)."""
        fw = np.asarray(frame_world, np.float64)
        cand = np.asarray(candidates, np.intp)
        frames = np.full(cloth.n_points, -1, np.intp)
        pinned = np.flatnonzero(cloth.pinned)
        d = np.linalg.norm(cloth.x[pinned, None, :] - fw[cand, 3, :3][None], axis=2)
        frames[pinned] = cand[np.argmin(d, axis=1)]
        return cls(cloth, fw, frames)

    def pins(self, frame_world: ArrayLike) -> F64:
        fw = np.asarray(frame_world, np.float64)
        out = self.cloth.x.copy()
        sel = self.frames >= 0
        m = fw[self.frames[sel]]
        out[sel] = np.einsum("ni,nij->nj", np.concatenate([self.local[sel], np.ones((int(sel.sum()), 1))], axis=1), m)[:, :3]
        return out


def bone_capsules(template, body_world: ArrayLike, inflate: float = 0.0) -> F64:
    """``(C, 7)`` capsules ``(a, b, r)`` of a rag-doll template's capsule bodies at ``body_world (C, 4, 4)``
    (each capsule's segment runs along its body's Y axis, row-vector matrices)."""
    from .shapes import CAPSULE

    bw = np.asarray(body_world, np.float64)
    out = []
    for k, shp in enumerate(template.shapes):
        if shp.kind != CAPSULE:
            continue
        r, hl = shp.dims[0], shp.dims[1]
        c, ax = bw[k, 3, :3], bw[k, 1, :3]
        out.append(np.r_[c - hl * ax, c + hl * ax, r + inflate])
    return np.array(out).reshape(-1, 7)
