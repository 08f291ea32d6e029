"""A scene played over time: posing through :mod:`kinema.anim`, turned into Snapshots (GL-free).

``ScenePlayer`` is what ``kinema render`` and ``kinema view`` draw. Posing comes from
``kinema.anim.SceneAnimator`` (one set, or several blended with weights); when that package is
not installed yet the scene is shown in its rest pose (``FrameHierarchy.model()``).

Morph sets (``scene.morph_sets``, :mod:`kinema.morph`) play beside the skeletal sets: a set name
plays the skeletal set and the morph set of that name, whichever exist (``None``: the first of
each). Morphing comes first: on the GPU the drawables carry ``morph_weights``; on the CPU the
morphed vertices are skinned (or drawn as they are, for static meshes).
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


def _morpher(scene: Scene) -> Any | None:
    if not scene.morph_sets and not any(m.n_morph_targets for m in scene.meshes):
        return None
    from ..morph import MorphAnimator

    return MorphAnimator(scene)


class ScenePlayer:
    """Poses ``scene`` at a time in seconds and lists what to draw."""

    def __init__(self, scene: Scene, *, skinning: str = "cpu") -> None:
        if skinning not in SKINNING_MODES:
            raise InputError(f"bad skinning mode {skinning!r}", expected="cpu or gpu")
        self.scene = scene
        self.skinning = skinning
        self.animator = _animator(scene)
        self.morpher = _morpher(scene)
        self._bone_frames: dict[int, NDArray[np.intp]] = {}

    # -- sets -------------------------------------------------------------------------------
    @property
    def animated(self) -> bool:
        return (self.animator is not None and bool(self.scene.animation_sets)) or bool(self.scene.morph_sets)

    @property
    def skeletal_names(self) -> list[str]:
        if self.animator is not None:
            return list(self.animator.set_names)
        return [s.name for s in self.scene.animation_sets]

    @property
    def set_names(self) -> list[str]:
        """Skeletal set names, then morph set names not among them."""
        names = self.skeletal_names
        low = {(n or "").lower() for n in names}
        return names + [m.name for m in self.scene.morph_sets if m.name.lower() not in low]

    def check_set(self, name: str | None) -> str | None:
        """``name`` as the scene spells it (case-insensitive match), or an InputError listing the sets."""
        if name is None:
            return None
        for s in self.set_names:
            if (s or "").lower() == name.lower():
                return s
        names = ", ".join(repr(s) for s in self.set_names) or "none"
        raise InputError(f"no animation set {name!r}", expected=f"one of {names}")

    def _skeletal(self, set_name: str | None) -> bool:
        return set_name is None or any((n or "").lower() == set_name.lower() for n in self.skeletal_names)

    def length_seconds(self, set_name: str | None = None) -> float:
        """Length of a set (default: the first) in seconds; 0 for a scene without animation."""
        length = 0.0
        if self.scene.animation_sets and self._skeletal(set_name):
            s = self.scene.animation_set(set_name)
            tps = s.ticks_per_second or self.scene.ticks_per_second or 1000.0
            length = float(s.length) / float(tps)
        if self.morpher is not None:
            length = max(length, self.morpher.length_seconds(set_name))
        return length

    # -- posing -----------------------------------------------------------------------------
    def pose(self, t: float, set_name: str | None = None, weights: dict[str, float] | None = None) -> Any | None:
        if self.animator is None or not self.scene.animation_sets:
            return None
        if weights:
            skeletal = {k: w for k, w in weights.items() if self._skeletal(k)}
            return self.animator.evaluate_blend(t, skeletal, mode="normalized") if skeletal else None
        if not self._skeletal(set_name):
            return None  # a morph-only set: the skeleton rests
        return self.animator.evaluate(t, set_name=set_name, loop=True)

    def morph_weights(self, t: float, set_name: str | None = None, weights: dict[str, float] | None = None) -> dict[int, NDArray[np.float32]]:
        """``{mesh index: (T,) weights}`` of the morph set(s) at ``t`` seconds (empty without morph sets)."""
        if self.morpher is None:
            return {}
        if weights:
            return self.morpher.blend_weights(t, weights)
        return self.morpher.weights(t, set_name)

    def model(self, pose: Any | None) -> F64:
        return self.scene.rest_model() if pose is None else np.asarray(pose.model)

    def drawables(self, pose: Any | None, *, skinning: str | None = None, morph: dict[int, NDArray[np.float32]] | None = None) -> list[Drawable]:
        """One drawable per mesh; ``morph`` weights per mesh index are applied first (GPU or CPU)."""
        mode = skinning or self.skinning
        if morph and mode == "cpu":
            return self._cpu_morph_drawables(pose, morph)
        if pose is not None and self.animator is not None:
            out = list(self.animator.drawables(pose, skinning=mode))
        else:
            out = self._rest_drawables(mode)
        for i, w in (morph or {}).items():
            out[i].morph_weights = w
        return out

    def _cpu_morph_drawables(self, pose: Any | None, morph: dict[int, NDArray[np.float32]]) -> list[Drawable]:
        """Morph on the CPU, then skin the morphed vertices (``kinema.anim``) or draw them as they are."""
        assert self.morpher is not None
        animator = self.animator
        if pose is None and animator is not None:
            pose = animator.rest_pose()
        out = list(animator.drawables(pose, skinning="cpu")) if animator is not None else self._rest_drawables("cpu")
        for i, w in morph.items():
            p, n = self.morpher.morph(i, w)
            mesh = self.scene.meshes[i]
            b = animator.skins[i] if animator is not None else None
            if b is not None:
                p, n = b.skin(pose.model, positions=p, base_normals=n, normals=n is not None)
            out[i] = Drawable(mesh, world=out[i].world, positions=p, normals=n)
        return out

    def posed_vertices(self, t: float, set_name: str | None = None, *, ticks: float | None = None, loop: bool | str = True) -> F64:
        """All meshes' posed positions in file vertex order, concatenated ``(N, 3)``: morphed, then
        skinned or moved by their frame (``t`` seconds, or ``ticks`` of the set)."""
        anim = self.animator
        pose = None
        if anim is not None:
            pose = anim.rest_pose()
            if self.scene.animation_sets and self._skeletal(set_name):
                clip = anim.clip(set_name)
                pose = anim.evaluate_ticks(t * clip.ticks_per_second if ticks is None else ticks, set_name, loop=loop)
        morph: dict[int, NDArray[np.float32]] = {}
        ms = self.morpher.find(set_name) if self.morpher is not None else None
        if ms is not None:
            assert self.morpher is not None
            morph = self.morpher.weights(t if ticks is None else ticks / ms.ticks_per_second, ms.name, loop=loop)
        model = pose.model if pose is not None else self.scene.rest_model()
        parts = []
        for i, mesh in enumerate(self.scene.meshes):
            b = anim.skins[i] if anim is not None else None
            if i in morph:
                assert self.morpher is not None
                p: Any = self.morpher.morph(i, morph[i], normals=False)[0]
                p = b.skin(model, positions=p, normals=False)[0] if b is not None else mat4.transform_points(p.astype(np.float64), self.scene.mesh_world(mesh, model))
            elif anim is not None and pose is not None:
                p = anim.skin(pose, i, normals=False)[0]
            else:
                p = mat4.transform_points(mesh.positions, self.scene.mesh_world(mesh, model))
            parts.append(np.asarray(p, dtype=np.float64))
        return np.concatenate(parts, axis=0) if parts else np.zeros((0, 3))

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
        snap = Snapshot(self.drawables(pose, skinning=skinning, morph=self.morph_weights(t, set_name, weights)), camera, **kwargs)
        if lines:
            snap.lines = self.skeleton_lines(pose)
        return snap

    def posed_bounds(self, times: Sequence[float], set_name: str | None = None,
                     weights: dict[str, float] | None = None) -> tuple[F64, F64]:
        """World bounds of every mesh over the given moments (CPU posing)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for t in times:
            for d in self.drawables(self.pose(t, set_name, weights), skinning="cpu", morph=self.morph_weights(t, set_name, weights)):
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
