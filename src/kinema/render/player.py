"""A scene played over time: posing through :mod:`kinema.anim`, turned into Snapshots (GL-free).

``ScenePlayer`` is what ``kinema render`` and ``kinema view`` draw. Posing comes from
``kinema.anim.SceneAnimator`` (one set, or several blended with weights); when that package is
not installed yet the scene is shown in its rest pose (``FrameHierarchy.model()``).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..math import mat4
from ..scene import Camera, Drawable, Scene, Snapshot

__all__ = ["ScenePlayer", "SKINNING_MODES"]

SKINNING_MODES = ("cpu", "gpu")
F64 = NDArray[np.float64]


def _animator(scene: Scene) -> Any | None:
    try:
        from ..anim import SceneAnimator  # type: ignore[attr-defined]
    except ImportError:
        return None
    return SceneAnimator(scene)


class ScenePlayer:
    """Poses ``scene`` at a time in seconds and lists what to draw."""

    def __init__(self, scene: Scene, *, skinning: str = "cpu") -> None:
        if skinning not in SKINNING_MODES:
            raise InputError(f"bad skinning mode {skinning!r}", expected="cpu or gpu")
        self.scene = scene
        self.skinning = skinning
        self.animator = _animator(scene)
        self._bone_frames: dict[int, NDArray[np.intp]] = {}

    # -- sets -------------------------------------------------------------------------------
    @property
    def animated(self) -> bool:
        return self.animator is not None and bool(self.scene.animation_sets)

    @property
    def set_names(self) -> list[str]:
        if self.animator is not None:
            return list(self.animator.set_names)
        return [s.name for s in self.scene.animation_sets]

    def check_set(self, name: str | None) -> str | None:
        """``name`` as the scene spells it (case-insensitive match), or an InputError listing the sets."""
        if name is None:
            return None
        for s in self.set_names:
            if (s or "").lower() == name.lower():
                return s
        names = ", ".join(repr(s) for s in self.set_names) or "none"
        raise InputError(f"no animation set {name!r}", expected=f"one of {names}")

    def length_seconds(self, set_name: str | None = None) -> float:
        """Length of a set (default: the first) in seconds; 0 for a scene without animation."""
        if not self.scene.animation_sets:
            return 0.0
        s = self.scene.animation_set(set_name)
        tps = s.ticks_per_second or self.scene.ticks_per_second or 1000.0
        return float(s.length) / float(tps)

    # -- posing -----------------------------------------------------------------------------
    def pose(self, t: float, set_name: str | None = None, weights: dict[str, float] | None = None) -> Any | None:
        if not self.animated:
            return None
        assert self.animator is not None
        if weights:
            return self.animator.evaluate_blend(t, weights, mode="normalized")
        return self.animator.evaluate(t, set_name=set_name, loop=True)

    def model(self, pose: Any | None) -> F64:
        return self.scene.rest_model() if pose is None else np.asarray(pose.model)

    def drawables(self, pose: Any | None, *, skinning: str | None = None) -> list[Drawable]:
        mode = skinning or self.skinning
        if pose is not None and self.animator is not None:
            return list(self.animator.drawables(pose, skinning=mode))
        return self._rest_drawables(mode)

    def skeleton_lines(self, pose: Any | None) -> F64:
        if pose is not None and self.animator is not None:
            return np.asarray(self.animator.skeleton_lines(pose), dtype=np.float64).reshape(-1, 2, 3)
        model = self.scene.rest_model()
        parents = self.scene.frames.parents
        child = np.flatnonzero(parents >= 0)
        if not len(child):
            return np.zeros((0, 2, 3))
        return np.stack([model[parents[child], 3, :3], model[child, 3, :3]], axis=1)

    def snapshot(self, t: float, camera: Camera, *, set_name: str | None = None, weights: dict[str, float] | None = None,
                 skinning: str | None = None, lines: bool = False, **kwargs: Any) -> Snapshot:
        pose = self.pose(t, set_name, weights)
        snap = Snapshot(self.drawables(pose, skinning=skinning), camera, **kwargs)
        if lines:
            snap.lines = self.skeleton_lines(pose)
        return snap

    def posed_bounds(self, times: Sequence[float], set_name: str | None = None,
                     weights: dict[str, float] | None = None) -> tuple[F64, F64]:
        """World bounds of every mesh over the given moments (CPU posing)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for t in times:
            for d in self.drawables(self.pose(t, set_name, weights), skinning="cpu"):
                p = d.positions if d.positions is not None else d.mesh.positions
                if p is None or not len(p):
                    continue
                pw = mat4.transform_points(np.asarray(p, dtype=np.float64), d.world)
                lo, hi = np.minimum(lo, pw.min(0)), np.maximum(hi, pw.max(0))
        if not np.all(np.isfinite(lo)):
            return self.scene.bounds()
        return lo, hi

    # -- rest pose without kinema.anim ----------------------------------------------------
    def _rest_drawables(self, mode: str) -> list[Drawable]:
        model = self.scene.rest_model() if len(self.scene.frames) else np.zeros((0, 4, 4))
        out = []
        for i, m in enumerate(self.scene.meshes):
            if m.is_skinned and m.skin is not None:
                if i not in self._bone_frames:
                    idx = [self.scene.frames.find(n) for n in m.skin.bone_names]
                    self._bone_frames[i] = np.array([-1 if j is None else j for j in idx], dtype=np.intp)
                bf = self._bone_frames[i]
                combined = np.where((bf >= 0)[:, None, None], model[np.maximum(bf, 0)] if len(model) else np.eye(4), np.eye(4))
                palette = m.skin.offsets @ combined
                if mode == "gpu":
                    out.append(Drawable(m, bones=palette))
                else:
                    out.append(Drawable(m, positions=_lbs(m, palette)))
            else:
                out.append(Drawable(m, world=self.scene.mesh_world(m, model) if len(model) else mat4.identity()))
        return out


def _lbs(mesh, palette: F64) -> F64:
    """Plain linear blend skinning of positions (rest-pose fallback only)."""
    idx, wts, _ = mesh.skin.packed(mesh.n_vertices)
    p = np.concatenate([mesh.positions, np.ones((mesh.n_vertices, 1))], axis=1)
    out = np.zeros((mesh.n_vertices, 3))
    for k in range(idx.shape[1]):
        out += wts[:, k, None] * np.einsum("ni,nij->nj", p, palette[idx[:, k]])[:, :3]
    none = wts.sum(axis=1) == 0
    out[none] = mesh.positions[none]
    return out
