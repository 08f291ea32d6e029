"""Pose comparison of a source scene and its glTF round trip at every key time of every set."""

from __future__ import annotations

import numpy as np

from kinema.anim import SceneAnimator
from kinema.scene import Scene


def key_ticks(aset) -> np.ndarray:
    """Every key time of every track of the set (ticks), sorted, unique."""
    ts = [t.times for a in aset.animations for t in a.tracks().values()] + [m.weights.times for m in aset.morph]
    return np.unique(np.concatenate(ts)) if ts else np.zeros(0)


def compare(src: Scene, back: Scene, node_names: list[str], max_times: int | None = None, sheared: list[int] = ()) -> dict:
    """Largest differences (model matrices, posed vertices) between ``src`` and ``back``.

    Frames are matched through the names the exporter gave their nodes; vertices through the
    split-vertex map of :meth:`Mesh.render_arrays` (what the exporter writes). Times: every key
    time of every set (or ``max_times`` of them, evenly sampled). Returns a dict of maxima and the
    model scale (largest absolute coordinate) so callers can use a relative tolerance.
    Frames in ``sheared`` (whose matrix glTF cannot hold) are left out of the matrix comparison:
    the exporter moves their shear into their children and meshes, which are compared.
    """
    a = SceneAnimator(src, dtype=np.float64, warn=False)
    b = SceneAnimator(back, dtype=np.float64, warn=False)
    fmap = np.array([back.frames.find(n) for n in node_names[: len(src.frames)]], dtype=np.intp)
    src_meshes = [m for m in src.meshes if m.n_triangles]
    assert len(src_meshes) == len(back.meshes), (len(src_meshes), len(back.meshes))
    out = {"matrix": 0.0, "vertex": 0.0, "times": 0, "sets": 0}
    cases = [(None, None, None)] if not src.animation_sets else []
    for s_src, s_back in zip(src.animation_sets, back.animation_sets):
        if not any(an.has_keys for an in s_src.animations):
            continue
        ticks = key_ticks(s_src)
        if max_times and len(ticks) > max_times:
            ticks = ticks[np.linspace(0, len(ticks) - 1, max_times).round().astype(int)]
        cases.append((s_src, s_back, ticks))
    split = [m.render_arrays().source for m in src_meshes]
    src_index = [i for i, m in enumerate(src.meshes) if m.n_triangles]
    scale = 1.0
    for s_src, s_back, ticks in cases:
        if s_src is None:
            pa, pb = a.rest_pose(), b.rest_pose()
            pairs = [(pa, pb)]
        else:
            out["sets"] += 1
            tps_a = a.clip(s_src.name).ticks_per_second
            tps_b = b.clip(s_back.name).ticks_per_second
            pairs = [(a.evaluate_ticks(t, s_src.name, loop="clamp"), b.evaluate_ticks(t / tps_a * tps_b, s_back.name, loop="clamp")) for t in ticks]
        for pa, pb in pairs:
            out["times"] += 1
            keep = np.setdiff1d(np.arange(len(fmap)), np.asarray(sheared, dtype=np.intp))
            ma, mb = pa.model[keep], pb.model[fmap[keep]]
            scale = max(scale, float(np.abs(ma[:, 3, :3]).max(initial=0.0)))
            out["matrix"] = max(out["matrix"], float(np.abs(ma - mb).max(initial=0.0)))
            va = _per_mesh(a, pa, src.meshes)
            vb = _per_mesh(b, pb, back.meshes)
            for k, i in enumerate(src_index):
                x, y = va[i][split[k]], vb[k]
                scale = max(scale, float(np.abs(x).max(initial=0.0)))
                out["vertex"] = max(out["vertex"], float(np.abs(x - y).max(initial=0.0)))
    out["scale"] = scale
    return out


def _per_mesh(anim: SceneAnimator, pose, meshes) -> list[np.ndarray]:
    v = anim.posed_vertices(pose)
    sizes = np.cumsum([m.n_vertices for m in meshes])[:-1]
    return np.split(v, sizes)
