"""Pose comparison of a source scene and its glTF round trip at every key time of every set."""

from __future__ import annotations

import numpy as np

from kinema.anim import SceneAnimator
from kinema.math import mat4
from kinema.morph.animator import MorphAnimator
from kinema.scene import Scene


def key_ticks(aset) -> np.ndarray:
    """Every key time of every track of the set (ticks), sorted, unique."""
    ts = [t.times for a in aset.animations for t in a.tracks().values()] + [m.weights.times for m in aset.morph]
    return np.unique(np.concatenate(ts)) if ts else np.zeros(0)


def _sample(ticks: np.ndarray, max_times: int | None) -> np.ndarray:
    if max_times and len(ticks) > max_times:
        return ticks[np.linspace(0, len(ticks) - 1, max_times).round().astype(int)]
    return ticks


def compare(src: Scene, back: Scene, node_names: list[str], max_times: int | None = None, sheared: list[int] = (),
            mesh_nodes: dict[int, int] | None = None) -> dict:
    """Largest differences (model matrices, posed vertices) between ``src`` and ``back``.

    Frames are matched through the names the exporter gave their nodes, meshes through the node
    holding each (``mesh_nodes``), vertices through the split-vertex map of
    :meth:`Mesh.render_arrays` (what the exporter writes). Times: every key time of every
    animation set and of every morph set (or ``max_times`` of them per set, evenly sampled).
    Frames in ``sheared`` (whose matrix glTF cannot hold) are left out of the matrix comparison:
    the exporter moves their shear into their children and meshes, which are compared. Returns
    the maxima and the model scale (largest absolute coordinate) for a relative tolerance.
    """
    a = SceneAnimator(src, dtype=np.float64, warn=False)
    b = SceneAnimator(back, dtype=np.float64, warn=False)
    fmap = np.array([back.frames.find(n) for n in node_names[: len(src.frames)]], dtype=np.intp)
    if mesh_nodes is None:  # in order
        src_index = [i for i, m in enumerate(src.meshes) if m.n_triangles]
        back_index = list(range(len(back.meshes)))
    else:
        src_index = sorted(mesh_nodes)
        by_frame = {back.frames.names[m.frame]: k for k, m in enumerate(back.meshes) if m.frame is not None}
        back_index = [by_frame[node_names[mesh_nodes[i]]] for i in src_index]
    assert len(src_index) == len(back_index) == len(back.meshes), (src_index, back_index, len(back.meshes))
    split = [src.meshes[i].render_arrays().source for i in src_index]
    out = {"matrix": 0.0, "vertex": 0.0, "morph": 0.0, "times": 0, "sets": 0}
    cases = [(None, None, None)] if not src.animation_sets else []
    for s_src, s_back in zip(src.animation_sets, back.animation_sets):
        if not any(an.has_keys for an in s_src.animations):
            continue
        cases.append((s_src, s_back, _sample(key_ticks(s_src), max_times)))
    keep = np.setdiff1d(np.arange(len(fmap)), np.asarray(sheared, dtype=np.intp))
    scale = 1.0
    for s_src, s_back, ticks in cases:
        if s_src is None:
            pairs = [(a.rest_pose(), b.rest_pose())]
        else:
            out["sets"] += 1
            tps_a = a.clip(s_src.name).ticks_per_second
            tps_b = b.clip(s_back.name).ticks_per_second
            pairs = [(a.evaluate_ticks(t, s_src.name, loop="clamp"), b.evaluate_ticks(t / tps_a * tps_b, s_back.name, loop="clamp")) for t in ticks]
        for pa, pb in pairs:
            out["times"] += 1
            ma, mb = pa.model[keep], pb.model[fmap[keep]]
            scale = max(scale, float(np.abs(ma[:, 3, :3]).max(initial=0.0)))
            out["matrix"] = max(out["matrix"], float(np.abs(ma - mb).max(initial=0.0)))
            va = _per_mesh(a, pa, src.meshes)
            vb = _per_mesh(b, pb, back.meshes)
            for k, (i, j) in enumerate(zip(src_index, back_index)):
                x, y = va[i][split[k]], vb[j]
                scale = max(scale, float(np.abs(x).max(initial=0.0)))
                out["vertex"] = max(out["vertex"], float(np.abs(x - y).max(initial=0.0)))
    # morph sets: morphed positions (base + weighted deltas, on the mesh's rest frame)
    ma_, mb_ = MorphAnimator(src), MorphAnimator(back)
    assert [s.name for s in back.morph_sets] == [s.name for s in src.morph_sets]
    for ms in src.morph_sets:
        if ms.mesh not in src_index:
            continue
        out["sets"] += 1
        k = src_index.index(ms.mesh)
        j = back_index[k]
        wa_world = src.mesh_world(src.meshes[ms.mesh])
        wb_world = back.mesh_world(back.meshes[j])
        for t in _sample(np.unique(ms.times), max_times):
            out["times"] += 1
            sec = t / ms.ticks_per_second
            wa = ma_.weights(sec, ms.name, loop="clamp").get(ms.mesh)
            wb = mb_.weights(sec, ms.name, loop="clamp").get(j)
            pa = _morphed(src.meshes[ms.mesh], wa)[split[k]]
            pb = _morphed(back.meshes[j], wb)
            x, y = mat4.transform_points(pa, wa_world), mat4.transform_points(pb, wb_world)
            scale = max(scale, float(np.abs(x).max(initial=0.0)))
            out["morph"] = max(out["morph"], float(np.abs(x - y).max(initial=0.0)))
    out["scale"] = scale
    return out


def _morphed(mesh, w) -> np.ndarray:
    p = mesh.positions.astype(np.float64)
    if w is None or mesh.morph_deltas is None:
        return p
    return p + np.tensordot(np.asarray(w, np.float64), mesh.morph_deltas.astype(np.float64), axes=1)


def _per_mesh(anim: SceneAnimator, pose, meshes) -> list[np.ndarray]:
    v = anim.posed_vertices(pose)
    sizes = np.cumsum([m.n_vertices for m in meshes])[:-1]
    return np.split(v, sizes)
