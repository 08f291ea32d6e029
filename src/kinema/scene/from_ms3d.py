"""MilkShape 3D files as kinema scenes: the book's MeshConv (spec ch04-06 §3.2), with its bugs fixed.

Mapping (right-handed MilkShape to left-handed .X, by negating Z):

* positions ``(x, y, -z)``, normals ``(nx, ny, -nz)``, uvs as stored; faces ``(i0, i2, i1)``;
* triangle corners become vertices, identical (position, normal, uv, bones, weights) corners
  collapse into one, in first-seen order (T16);
* joints become frames, depth-first with file order among siblings, parents found by name
  (exact, else case-insensitive); **any** joint with no parent is a root (MeshConv kept only
  joint 0); bind local ``L = RotX(-rx)·RotY(-ry)·RotZ(rz)·Translation(px, py, -pz)``;
* one skinned mesh (materials per group), offsets ``inverse(bind combined)``; MilkShape 1.8 extra
  bone weights are read; vertices without a bone are unskinned (they follow the model);
* one animation set ``<file>_ms3d_Anim`` with, per animated joint, a rotation track
  (``RotX(-kx)·RotY(-ky)·RotZ(kz)·R_bind``) and a position track (``t_key·R_bind + t_bind``, the
  MilkShape viewer's ``local = bind · key``), at ``ticks = fps · t - 1`` (MilkShape frames counted
  from 0, as MeshConv does, but rounded instead of truncated) and ``ticks_per_second = fps``.
  Rotation and position keys keep their own times (MeshConv paired them by index).

Materials: colours as stored (3-component specular/emissive), texture names without their
folder; groups with no material get a default white one.

Names: as MeshConv, characters an .X name cannot hold (spaces, ``{}[]();,"<>#``, control
characters) become ``_`` (``Bip01 Footsteps`` → ``Bip01_Footsteps``), made unique if that
collides; ``names="file"`` keeps the names exactly as stored.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Any, Literal

import re

import numpy as np

from ..errors import FormatError
from ..io.ms3d import MS3DFile, read_ms3d
from ..math import mat4, quat
from .animation import Animation, AnimationSet, KeyTrack
from .frames import FrameHierarchy
from .mesh import Material, Mesh, Skin
from .scene import Scene

__all__ = ["load_ms3d", "scene_from_ms3d", "euler_matrix", "x_name"]

_BAD = re.compile(r'[\s{}\[\]();,"<>#\x00-\x1f\x7f]')


def x_name(name: str) -> str:
    """``name`` with every character an .X object name cannot contain replaced by ``_``."""
    return _BAD.sub("_", name)


def _unique(names: list[str]) -> list[str]:
    seen: set[str] = set()
    out = []
    for n in names:
        m, k = n, 1
        while m and m in seen:
            k += 1
            m = f"{n}_{k}"
        seen.add(m)
        out.append(m)
    return out


def euler_matrix(angles: np.ndarray) -> np.ndarray:
    """MilkShape Euler angles (RH, x then y then z) as LH row-vector matrices ``(..., 4, 4)``."""
    a = np.asarray(angles, dtype=np.float64)
    return mat4.rotation_x(-a[..., 0]) @ mat4.rotation_y(-a[..., 1]) @ mat4.rotation_z(a[..., 2])


def _flip(v: np.ndarray) -> np.ndarray:
    out = np.asarray(v, dtype=np.float64).copy()
    out[..., 2] = -out[..., 2]
    return out


def _ticks(seconds: np.ndarray, fps: float) -> np.ndarray:
    frames = np.asarray(seconds, dtype=np.float64) * fps
    near = np.abs(frames - np.round(frames)) < 1e-3
    return np.where(near, np.round(frames), frames) - 1.0


def _joint_order(f: MS3DFile, path: Path | None) -> tuple[list[int], list[int]]:
    """Depth-first order of the joints and each ordered joint's parent (index into the order)."""
    names = [j.name for j in f.joints]
    exact = {}
    lower = {}
    for i, n in enumerate(names):
        exact.setdefault(n, i)
        lower.setdefault(n.lower(), i)
    parent = []
    for i, j in enumerate(f.joints):
        p = -1
        if j.parent:
            p = exact.get(j.parent, lower.get(j.parent.lower(), -1))
            if p == i:
                p = -1
        parent.append(p)
    children: dict[int, list[int]] = {}
    for i, p in enumerate(parent):
        children.setdefault(p, []).append(i)
    order: list[int] = []
    seen = np.zeros(len(names), dtype=bool)
    stack = list(reversed(children.get(-1, [])))
    while stack:
        i = stack.pop()
        if seen[i]:
            continue
        seen[i] = True
        order.append(i)
        stack.extend(reversed(children.get(i, [])))
    if not seen.all():
        bad = names[int(np.flatnonzero(~seen)[0])]
        raise FormatError(f"MS3D joint {bad!r} is in a parent cycle", path=path)
    pos = {j: k for k, j in enumerate(order)}
    return order, [pos[parent[j]] if parent[j] >= 0 else -1 for j in order]


def _influences(f: MS3DFile) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex: 4 joint ids (-1 none) and weights, MilkShape-viewer rules."""
    nv = len(f.vertices)
    bones = np.full((nv, 4), -1, dtype=np.int32)
    weights = np.zeros((nv, 4))
    bones[:, 0] = f.vertices["bone"]
    weights[:, 0] = 1.0
    if f.extra_bones is not None and f.extra_weights is not None:
        bones[:, 1:] = f.extra_bones
        w = f.extra_weights.astype(np.float64)
        multi = np.any(w != 0, axis=1)
        weights[multi, :3] = w[multi] / 100.0
        weights[multi, 3] = np.maximum(100.0 - w[multi].sum(axis=1), 0.0) / 100.0
        weights[~multi, 1:] = 0.0
    weights[bones < 0] = 0.0
    return bones, weights


def scene_from_ms3d(
    f: MS3DFile,
    path: str | PathLike[str] | None = None,
    *,
    ticks_per_second: float | None = None,
    position_keys: Literal["milkshape", "assimp"] = "milkshape",
    names: Literal["x", "file"] = "x",
) -> Scene:
    """Build a :class:`Scene` from a parsed file (see the module docstring for the mapping).

    ``position_keys="assimp"`` adds position keys to the bind translation unrotated, as Assimp's
    importer does, instead of the MilkShape viewer's ``t_key · R_bind + t_bind``. ``names="file"``
    keeps joint and material names exactly as stored (default: valid .X names, as MeshConv).
    """
    if names not in ("x", "file"):
        raise ValueError(f"names must be 'x' or 'file', not {names!r}")
    fix = x_name if names == "x" else (lambda n: n)
    path = Path(path) if path is not None else None
    stem = path.name if path is not None else "ms3d"
    mesh_name = stem.replace(" ", "_").replace(".", "_")
    # ---------------------------------------------------------------- joints -> frames
    order, parents = _joint_order(f, path)
    joints = [f.joints[i] for i in order]
    new_index = {old: k for k, old in enumerate(order)}
    rot_bind = np.array([euler_matrix(j.rotation) for j in joints]).reshape(-1, 4, 4)
    t_bind = np.array([_flip(j.position) for j in joints]).reshape(-1, 3)
    local = rot_bind.copy()
    local[:, 3, :3] = t_bind
    joint_name = dict(zip(order, _unique([fix(j.name) for j in joints])))  # file joint index -> scene name
    frames = FrameHierarchy([joint_name[i] for i in order], np.array(parents, dtype=np.int32), local)
    comb = frames.model()
    # ---------------------------------------------------------------- corners -> vertices
    tris = f.triangles
    nt = len(tris)
    vidx = tris["vertices"].astype(np.intp).reshape(-1)  # (3T,)
    bones, weights = _influences(f)
    pos = _flip(f.vertices["position"][vidx]).astype(np.float32)
    nrm = _flip(tris["normals"].reshape(-1, 3)).astype(np.float32)
    uv = np.stack([tris["u"].reshape(-1), tris["v"].reshape(-1)], axis=1).astype(np.float32)
    cb = bones[vidx]
    cw = weights[vidx].astype(np.float32)
    rec = np.concatenate([pos.view(np.uint32), nrm.view(np.uint32), uv.view(np.uint32), cb.astype(np.int32).view(np.uint32), cw.view(np.uint32)], axis=1)
    if len(rec):
        _, first, inv = np.unique(np.ascontiguousarray(rec).view(np.dtype((np.void, rec.shape[1] * 4))).reshape(-1), return_index=True, return_inverse=True)
        rank = np.empty(len(first), dtype=np.intp)
        rank[np.argsort(first)] = np.arange(len(first))
        corner_vertex = rank[inv.reshape(-1)]
        keep = np.sort(first)
    else:
        corner_vertex = np.zeros(0, dtype=np.intp)
        keep = np.zeros(0, dtype=np.intp)
    faces = corner_vertex.reshape(nt, 3)[:, [0, 2, 1]].reshape(-1)
    # ---------------------------------------------------------------- materials
    materials: list[Material] = []
    for i in range(len(f.materials)):
        m = f.materials[i]
        diffuse = m["diffuse"].astype(np.float64)
        if 0.0 <= m["transparency"] < 1.0:
            diffuse[3] = m["transparency"]
        tex = f.material_texture(i).replace("\\", "/").rsplit("/", 1)[-1] or None
        tex_path = None
        if tex and path is not None and (path.parent / tex).is_file():
            tex_path = path.parent / tex
        materials.append(Material(fix(f.material_name(i)), diffuse, float(m["shininess"]), m["specular"][:3], m["emissive"][:3], tex, tex_path))
    group_mat = np.array([g.material for g in f.groups] or [0], dtype=np.int64)
    if np.any(group_mat < 0):
        if materials:
            materials.append(Material.default())
            group_mat = np.where(group_mat < 0, len(materials) - 1, group_mat)
        else:
            group_mat[:] = 0
    face_mat = group_mat[tris["group"].astype(np.intp)] if nt and f.groups else np.zeros(nt, dtype=np.int64)
    # ---------------------------------------------------------------- skin
    skin = None
    vb = cb[keep]
    vw = cw[keep].astype(np.float64)
    used = sorted({int(b) for b in vb[vw > 0].reshape(-1) if b >= 0})
    if used:
        bone_slot = {old: k for k, old in enumerate(used)}
        v_i, k_i = np.nonzero((vb >= 0) & (vw > 0))
        b_old = vb[v_i, k_i]
        b_new = np.array([bone_slot[int(b)] for b in b_old], dtype=np.int32)
        order_b = np.lexsort((v_i, b_new))
        bone_names = [joint_name[b] for b in used]
        offsets = np.linalg.inv(comb[[new_index[b] for b in used]])
        skin = Skin(bone_names, offsets, v_i[order_b], b_new[order_b], vw[v_i, k_i][order_b], max_weights_per_vertex=int(((vb >= 0) & (vw > 0)).sum(axis=1).max()))
    mesh = Mesh(
        mesh_name,
        pos[keep].astype(np.float64),
        np.full(nt, 3, dtype=np.int32),
        faces.astype(np.int32),
        face_mat.astype(np.int32),
        materials,
        frame=None,
        normals=nrm[keep].astype(np.float64),
        uvs=uv[keep].astype(np.float64),
        skin=skin,
    )
    # ---------------------------------------------------------------- animation
    fps = float(f.fps) if f.fps > 0 else 24.0
    tps = float(ticks_per_second) if ticks_per_second else fps
    anims: list[Animation] = []
    for k, j in enumerate(joints):
        nr, npk = len(j.rotation_keys), len(j.position_keys)
        if nr == 0 and npk == 0:
            continue
        rb = rot_bind[k]
        if nr:
            rt = _ticks(j.rotation_keys["time"], fps)
            rm = euler_matrix(j.rotation_keys["value"]) @ rb
            rq = quat.from_matrix(rm)
        else:
            rt, rq = _ticks(j.position_keys["time"][:1], fps), quat.from_matrix(rb)[None]
        if npk:
            pt = _ticks(j.position_keys["time"], fps)
            tk = _flip(j.position_keys["value"])
            pv = (tk @ rb[:3, :3] if position_keys == "milkshape" else tk) + t_bind[k]
        else:
            pt, pv = rt[:1], t_bind[k][None]
        target = frames.names[k]
        anims.append(Animation(target, rotation=KeyTrack(rt, rq), position=KeyTrack(pt, pv), name=f"{target}_Anim"))
    sets = [AnimationSet(f"{mesh_name}_Anim", anims, ticks_per_second=tps)] if anims and f.total_frames != 0 else []
    return Scene(frames, [mesh], sets, ticks_per_second=tps if sets else None, source=path, format="ms3d", name=path.stem if path else "")


def load_ms3d(path: str | PathLike[str], **options: Any) -> Scene:
    """``kinema.load`` for ``MS3D000000`` files. Options: ``ticks_per_second``, ``position_keys``, ``names``.

    Options meant for other formats (e.g. ``rotation_keys`` for .X) are ignored.
    """
    known = {k: options[k] for k in ("ticks_per_second", "position_keys", "names") if k in options}
    return scene_from_ms3d(read_ms3d(path), path, **known)
