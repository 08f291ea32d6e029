"""The book's ``MorphAnimationSet`` objects of an .X file as scene data (chapter 9).

Each set lists keys ``(Time, MeshName)``; both template layouts are read -- the book's
``NumKeys; Keys[]`` and MeshConv's ``Loop; NumKeys; Keys[]`` under the same GUID (the reader
parses each by the template the file declares). Mesh names resolve case-sensitively to the first
mesh of that name (D3DX ``Find``). The meshes one set (or several sets sharing a mesh) use form
a group; the group's *base* is its first mesh in file order, and every other mesh of the group
becomes a morph target of it (a delta, in the base's vertex order; differing vertex
counts are an error naming both meshes). Target meshes that sit on no frame are then no longer
drawn on their own. Keys are sorted by time if the file has them out of order, and a key whose
mesh does not exist shows the base (both with a warning). Frameless meshes with identical faces
used by different sets join one group (the frames of one model, as MD2 conversions write them).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..io.x import XFile, XObject
from .mesh import Mesh
from .morph import BASE, MISSING, MorphAnimationSet, with_targets

if TYPE_CHECKING:
    from ..io.x import TemplateRegistry
    from .scene import Scene

__all__ = ["morph_sets_from_x", "morph_objects"]


def _keys(obj: XObject) -> tuple[np.ndarray, list[str]]:
    keys = obj.values.get("Keys")
    if keys is None or len(keys) == 0:
        return np.zeros(0), []
    try:
        times = np.asarray(keys["Time"], dtype=np.float64).reshape(-1)
        names = [str(n) for n in keys["MeshName"]]
    except (KeyError, TypeError, IndexError):  # a list of dicts
        times = np.array([float(k["Time"]) for k in keys])
        names = [str(k["MeshName"]) for k in keys]
    return times, names


def morph_sets_from_x(
    meshes: list[Mesh], objects: list[XObject], xf: XFile, warn: Callable[[str, XObject | None], None]
) -> tuple[list[Mesh], list[MorphAnimationSet]]:
    """``(meshes, morph sets)``: ``meshes`` with targets folded into their bases, and the sets."""
    first: dict[str, int] = {}
    for i, m in enumerate(meshes):
        first.setdefault(m.name, i)
    parsed: list[tuple[XObject, np.ndarray, list[str], list[int]]] = []
    parent = list(range(len(meshes)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for obj in objects:
        label = f"MorphAnimationSet {obj.name!r}" if obj.name else "MorphAnimationSet"
        times, names = _keys(obj)
        n = int(obj.values.get("NumKeys", len(times)))
        if n != len(times):
            raise xf.error(f"{label}: NumKeys is {n} but {len(times)} keys are given", obj, expected=f"{n} keys")
        if len(times) > 1 and np.any(np.diff(times) < 0):
            warn(f"{label}: key times are not ascending; sorted", obj)
            order = np.argsort(times, kind="stable")
            times, names = times[order], [names[i] for i in order]
        idx = []
        for nm in names:
            j = first.get(nm)
            if j is None:
                warn(f"{label}: no mesh {nm!r} for a key; that key shows the base mesh", obj)
            idx.append(-1 if j is None else j)
        used = [j for j in idx if j >= 0]
        for j in used[1:]:
            parent[find(j)] = find(used[0])
        parsed.append((obj, times, names, idx))
    # groups of frameless meshes with the same faces are frames of one model (MD2/MeshConv output,
    # where a set such as 'jump' never names the first frame): one group
    shape_root: dict[tuple[int, bytes], int] = {}
    for _, _, _, idx in parsed:
        for j in idx:
            m = meshes[j] if j >= 0 else None
            if m is None or m.frame is not None:
                continue
            key = (m.n_vertices, m.face_sizes.tobytes() + m.face_indices.tobytes())
            r = shape_root.setdefault(key, j)
            if find(r) != find(j):
                parent[find(j)] = find(r)
    # one base per group: its first mesh in file order (the drawn one; what kinema's writer puts first)
    members: dict[int, list[int]] = {}
    for _, _, _, idx in parsed:
        for j in idx:
            if j >= 0 and j not in members.setdefault(find(j), []):
                members[find(j)].append(j)
    base_of = {root: min(ms) for root, ms in members.items()}
    target_of: dict[int, tuple[int, int]] = {}  # mesh -> (base mesh, target index)
    new_base: dict[int, Mesh] = {}
    dropped: set[int] = set()
    for root, base in base_of.items():
        targets = sorted(j for j in members[root] if j != base)
        context = f"morph set group of base mesh {meshes[base].name!r}"
        try:
            new_base[base] = with_targets(meshes[base], [meshes[j] for j in targets], context=context)
        except InputError as e:
            obj = next(o for o, _, _, idx in parsed if any(find(j) == root for j in idx if j >= 0))
            raise xf.error(e.message, obj, expected="every key mesh of a morph set with the same vertex count") from None
        offset = meshes[base].n_morph_targets
        for k, j in enumerate(targets):
            target_of[j] = (base, offset + k)
            if meshes[j].frame is None:
                dropped.add(j)
            if not np.array_equal(meshes[j].face_indices, meshes[base].face_indices):
                warn(f"{context}: mesh {meshes[j].name!r} has other faces than the base; the base's are drawn", None)
    out_meshes: list[Mesh] = []
    new_index: dict[int, int] = {}
    for i, m in enumerate(meshes):
        if i in dropped:
            continue
        new_index[i] = len(out_meshes)
        out_meshes.append(new_base.get(i, m))
    sets: list[MorphAnimationSet] = []
    for obj, times, names, idx in parsed:
        used = [j for j in idx if j >= 0]
        if not used:
            warn(f"MorphAnimationSet {obj.name!r}: names no mesh of the file; ignored", obj)
            continue
        base = base_of[find(used[0])]
        targets = [MISSING if j < 0 else BASE if j == base else target_of[j][1] for j in idx]
        loop = obj.values.get("Loop")
        sets.append(MorphAnimationSet(obj.name or "", new_index[base], times, np.array(targets, np.int32), names,
                                      None if loop is None else bool(loop)))
    return out_meshes, sets


def morph_objects(scene: "Scene", mesh_object: Callable[[Mesh], XObject], registry: "TemplateRegistry") -> tuple[list[XObject], list[XObject]]:
    """What :func:`kinema.scene.to_x.save_x` writes for morphing: ``(target meshes, sets)``.

    Each morph target becomes a top-level ``Mesh`` (base + delta, named after the target, or
    ``<base>_morph<k>`` when unnamed and made unique) and each morph set a ``MorphAnimationSet``
    in the book's layout (``NumKeys; Keys[]``) naming those meshes. Loading the file again folds
    them back into the same targets.
    """
    import dataclasses

    from ..io.x.values import StructArray

    taken = {m.name for m in scene.meshes}
    names: dict[int, list[str]] = {}
    meshes: list[XObject] = []
    for i, m in enumerate(scene.meshes):
        if not m.n_morph_targets:
            continue
        assert m.morph_deltas is not None
        own: list[str] = []
        for k in range(m.n_morph_targets):
            nm = m.morph_names[k] if k < len(m.morph_names) and m.morph_names[k] else f"{m.name or 'mesh'}_morph{k}"
            while nm in taken:
                nm += "_"
            taken.add(nm)
            own.append(nm)
            normals = m.normals
            fni = m.face_normal_indices
            if m.morph_normal_deltas is not None and normals is not None:
                from .mesh import mesh_vertex_normals

                normals = mesh_vertex_normals(m) + m.morph_normal_deltas[k]
                fni = m.face_indices.copy()
            target = dataclasses.replace(
                m, name=nm, positions=m.positions + m.morph_deltas[k], normals=normals, face_normal_indices=fni, frame=None, skin=None,
                morph_deltas=None, morph_normal_deltas=None, morph_names=[],
            )
            meshes.append(mesh_object(target))
        names[i] = own
    sets: list[XObject] = []
    for ms in scene.morph_sets:
        base = scene.meshes[ms.mesh]
        key_names = [
            (ms.key_names[k] if k < len(ms.key_names) and ms.key_names[k] else base.name) if t < 0 else names[ms.mesh][t]
            for k, t in enumerate(ms.targets.tolist())
        ]
        if any(t == BASE for t in ms.targets.tolist()) and not base.name:
            raise InputError(f"morph set {ms.name!r} shows its base mesh, which has no name to refer to it by")
        times = np.asarray(ms.times) * (1000.0 / ms.ticks_per_second)
        if np.any(times < 0) or np.any(np.abs(times - np.round(times)) > 1e-6):
            raise InputError(f"morph set {ms.name!r}: key times must be whole milliseconds to be written to .X (DWORD Time)")
        keys = StructArray(registry["MorphAnimationKey"], {"Time": np.round(times).astype(np.int64), "MeshName": key_names}, ms.n_keys)
        sets.append(XObject(registry["MorphAnimationSet"], ms.name or None, {"NumKeys": ms.n_keys, "Keys": keys}))
    return meshes, sets
