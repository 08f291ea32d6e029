"""An independent glTF evaluator for the tests: the specification's rules, written from the spec
(column vectors, right-handed, ``T·R·S`` nodes, ``Σ w · joint_world · IBM`` skinning, morph
``base + Σ w · delta``), reading files through pygltflib only. Shares no code with kinema."""

from __future__ import annotations

import numpy as np
import pygltflib

_DT = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_N = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def accessor(g: pygltflib.GLTF2, i: int) -> np.ndarray:
    a = g.accessors[i]
    bv = g.bufferViews[a.bufferView]
    blob = g.binary_blob()
    n = _N[a.type]
    data = np.frombuffer(blob, _DT[a.componentType], count=a.count * n, offset=(bv.byteOffset or 0) + (a.byteOffset or 0))
    return data.reshape(a.count, n).astype(np.float64)


def quat_matrix(x, y, z, w) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def trs(t, r, s) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat_matrix(*r) @ np.diag(s)
    m[:3, 3] = t
    return m


def sample(g, anim, ch, t: float) -> np.ndarray:
    smp = anim.samplers[ch.sampler]
    times = accessor(g, smp.input)[:, 0]
    vals = accessor(g, smp.output)
    if ch.target.path == "weights":
        vals = vals.reshape(len(times), -1)
    k = int(np.searchsorted(times, t, side="right") - 1)
    k = min(max(k, 0), len(times) - 1)
    if k + 1 >= len(times) or t <= times[0]:
        return vals[k if t > times[0] else 0]
    s = (t - times[k]) / (times[k + 1] - times[k])
    a, b = vals[k], vals[k + 1]
    if ch.target.path == "rotation":
        if np.dot(a, b) < 0:
            b = -b
        th = np.arccos(min(1.0, float(np.dot(a, b))))
        if th < 1e-9:
            return a
        return (np.sin((1 - s) * th) * a + np.sin(s * th) * b) / np.sin(th)
    return a + s * (b - a)


def world_matrices(g: pygltflib.GLTF2, anim_index: int | None = None, t: float = 0.0) -> tuple[list[np.ndarray], dict]:
    """Every node's world matrix at time ``t`` of animation ``anim_index`` (and the weights per node)."""
    local = {}
    weights = {}
    over: dict[int, dict[str, np.ndarray]] = {}
    if anim_index is not None:
        an = g.animations[anim_index]
        for ch in an.channels:
            over.setdefault(ch.target.node, {})[ch.target.path] = sample(g, an, ch, t)
    for i, n in enumerate(g.nodes):
        o = over.get(i, {})
        if n.matrix is not None:
            local[i] = np.asarray(n.matrix, float).reshape(4, 4).T
        else:
            local[i] = trs(o.get("translation", n.translation or [0, 0, 0]), o.get("rotation", n.rotation or [0, 0, 0, 1]), o.get("scale", n.scale or [1, 1, 1]))
        if "weights" in o:
            weights[i] = o["weights"]
    world = [None] * len(g.nodes)

    def visit(i, parent):
        world[i] = parent @ local[i]
        for c in g.nodes[i].children or []:
            visit(c, world[i])

    for r in g.scenes[g.scene or 0].nodes or []:
        visit(r, np.eye(4))
    return world, weights


def mesh_vertices(g: pygltflib.GLTF2, node_index: int, anim_index: int | None = None, t: float = 0.0) -> np.ndarray:
    """World positions of the (shared) vertices of the mesh on ``node_index``."""
    world, weights = world_matrices(g, anim_index, t)
    node = g.nodes[node_index]
    prim = g.meshes[node.mesh].primitives[0]
    p = accessor(g, prim.attributes.POSITION)
    w = weights.get(node_index, g.meshes[node.mesh].weights or [])
    for k, tgt in enumerate(prim.targets or []):
        d = accessor(g, tgt.POSITION if not isinstance(tgt, dict) else tgt["POSITION"])
        p = p + w[k] * d
    ph = np.concatenate([p, np.ones((len(p), 1))], axis=1)
    if node.skin is None:
        return (ph @ world[node_index].T)[:, :3]
    sk = g.skins[node.skin]
    ibm = accessor(g, sk.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    out = np.zeros((len(p), 4))
    s = 0
    while getattr(prim.attributes, f"JOINTS_{s}", None) is not None:
        jj = accessor(g, getattr(prim.attributes, f"JOINTS_{s}")).astype(int)
        ww = accessor(g, getattr(prim.attributes, f"WEIGHTS_{s}"))
        for c in range(4):
            mats = np.stack([world[sk.joints[j]] @ ibm[j] for j in jj[:, c]])
            out += ww[:, c, None] * np.einsum("vij,vj->vi", mats, ph)
        s += 1
    return out[:, :3]
