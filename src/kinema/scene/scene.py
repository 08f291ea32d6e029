"""The :class:`Scene`: what a file (or a generator) gives kinema -- frames, meshes, animation sets."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..math import mat4
from .animation import AnimationSet
from .frames import FrameHierarchy
from .mesh import Mesh
from .morph import MorphAnimationSet

__all__ = ["Scene"]


@dataclass(eq=False)
class Scene:
    """Frames (depth-first), meshes attached to frames, animation sets, and where they came from.

    ``format``/``float_size``/``templates`` describe the source file (``None`` for generated
    scenes); ``extras`` holds data objects no loader turned into scene data (custom templates such
    as the book's Path/Route), keyed by template name.
    """

    frames: FrameHierarchy = field(default_factory=FrameHierarchy.empty)
    meshes: list[Mesh] = field(default_factory=list)
    animation_sets: list[AnimationSet] = field(default_factory=list)
    ticks_per_second: float | None = None
    source: Path | None = None
    format: str | None = None
    float_size: int | None = None
    templates: list[str] = field(default_factory=list)
    extras: dict[str, list[Any]] = field(default_factory=dict)
    name: str = ""
    #: key-framed morph sets over the meshes' morph targets (book ch. 9; kinema.scene.morph)
    morph_sets: list[MorphAnimationSet] = field(default_factory=list)

    @classmethod
    def merged(cls, scenes: "list[Scene]") -> "Scene":
        """One scene holding all of ``scenes``: hierarchies side by side, sets merged by name."""
        names: list[str] = []
        parents: list[np.ndarray] = []
        locals_: list[np.ndarray] = []
        meshes: list[Mesh] = []
        sets: dict[str, AnimationSet] = {}
        morph_sets: list[MorphAnimationSet] = []
        offset = 0
        for s in scenes:
            morph_sets += [copy.copy(ms) for ms in s.morph_sets]  # morph: mesh indices shift by the meshes before
            for ms in morph_sets[len(morph_sets) - len(s.morph_sets):]:
                ms.mesh += len(meshes)
            n = len(s.frames)
            names += s.frames.names
            parents.append(np.where(s.frames.parents >= 0, s.frames.parents + offset, -1))
            locals_.append(s.frames.local)
            for m in s.meshes:
                m2 = copy.copy(m)
                m2.frame = None if m.frame is None else m.frame + offset
                meshes.append(m2)
            for a in s.animation_sets:
                key = a.name or ""
                if key in sets:
                    sets[key].animations.extend(a.animations)
                else:
                    sets[key] = AnimationSet(a.name, list(a.animations), a.ticks_per_second)
            offset += n
        frames = FrameHierarchy(names, np.concatenate(parents) if parents else np.zeros(0, np.int32), np.concatenate(locals_) if locals_ else np.zeros((0, 4, 4)))
        tps = next((s.ticks_per_second for s in scenes if s.ticks_per_second), None)
        return cls(frames, meshes, list(sets.values()), ticks_per_second=tps, morph_sets=morph_sets)

    def find_frame(self, name: str) -> int | None:
        return self.frames.find(name)

    def animation_set(self, name: str | None = None) -> AnimationSet:
        """The set called ``name`` (case-insensitive, as the book's lookup), or the first set."""
        if not self.animation_sets:
            raise KeyError("scene has no animation sets")
        if name is None:
            return self.animation_sets[0]
        for s in self.animation_sets:
            if (s.name or "").lower() == name.lower():
                return s
        names = ", ".join(repr(s.name) for s in self.animation_sets)
        raise KeyError(f"no animation set {name!r} (the scene has {names})")

    def rest_model(self) -> NDArray[np.float64]:
        """Combined matrices of every frame in the rest (as loaded) pose."""
        return self.frames.model()

    def mesh_world(self, mesh: Mesh, model: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """World matrix of a static mesh: its frame's combined matrix (identity if unattached)."""
        if mesh.frame is None:
            return mat4.identity()
        model = self.rest_model() if model is None else model
        return model[mesh.frame]

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounds of all meshes in the rest pose (skinned meshes as stored)."""
        model = self.rest_model() if len(self.frames) else None
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for m in self.meshes:
            if m.n_vertices == 0:
                continue
            p = m.positions if m.is_skinned or m.frame is None else mat4.transform_points(m.positions, self.mesh_world(m, model))
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
        if not np.all(np.isfinite(lo)):
            return np.zeros(3), np.zeros(3)
        return lo, hi

    def summary(self) -> str:
        """A few lines describing the scene (what ``kinema demo`` prints without a renderer)."""
        lines = [f"scene {self.name or (self.source.name if self.source else '(generated)')}"]
        lines.append(f"  frames: {len(self.frames)} (roots: {len(self.frames.roots())}, depth {int(self.frames.depth.max(initial=0)) + 1 if len(self.frames) else 0})")
        for m in self.meshes:
            kind = f"skinned, {m.skin.n_bones} bones" if m.is_skinned and m.skin else "static"
            frame = self.frames.names[m.frame] if m.frame is not None else "-"
            lines.append(f"  mesh {m.name!r} on {frame!r}: {m.n_vertices} vertices, {m.n_faces} faces, {m.n_triangles} triangles, {len(m.materials)} materials, {kind}")
        for s in self.animation_sets:
            lines.append(f"  animation set {s.name!r}: {len(s.animations)} animations, length {s.length:g} ticks" + (f" at {s.ticks_per_second:g}/s" if s.ticks_per_second else ""))
        for ms in self.morph_sets:
            lines.append(f"  morph set {ms.name!r} on mesh {self.meshes[ms.mesh].name!r}: {ms.n_keys} keys, length {ms.length:g} ticks at {ms.ticks_per_second:g}/s")
        lo, hi = self.bounds()
        lines.append(f"  bounds: min {np.round(lo, 4).tolist()} max {np.round(hi, 4).tolist()}")
        return "\n".join(lines)
