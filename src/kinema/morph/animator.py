"""The scene-level morph runtime: a scene's morph sets evaluated into weights and morphed vertices.

>>> m = MorphAnimator(scene)                          # doctest: +SKIP
>>> w = m.weights(1.25)                               # {mesh index: (T,) weights}, first set
>>> positions, normals = m.morph(0, w[0])             # file vertex order, the mesh's model space

Time is in seconds; a set's ticks are its ``ticks_per_second`` (1000 for .X morph sets: the book's
milliseconds). Morphing comes before skinning: pass the morphed vertices to
``kinema.anim.SkinBinding.skin(..., positions=, normals=)``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import Scene
from ..scene.mesh import mesh_vertex_normals
from ..scene.morph import MorphAnimationSet
from .blend import blend_normals, blend_positions
from .keys import find_set, set_weights

__all__ = ["MorphAnimator"]

F32 = NDArray[np.float32]


class MorphAnimator:
    """Morph sets of ``scene`` → per-mesh weights; weights → morphed positions and normals (float32)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.sets: list[MorphAnimationSet] = list(scene.morph_sets)
        self._base: dict[int, tuple[F32, F32 | None]] = {}

    @property
    def set_names(self) -> list[str]:
        return [s.name for s in self.sets]

    @property
    def morphed_meshes(self) -> list[int]:
        """Indices of the scene meshes that have morph targets."""
        return [i for i, m in enumerate(self.scene.meshes) if m.n_morph_targets]

    def find(self, name: str | None) -> MorphAnimationSet | None:
        """A set by name (case-insensitive; ``None``: the first), or ``None`` when absent."""
        return find_set(self.sets, name)

    def length_seconds(self, name: str | None = None) -> float:
        s = self.find(name)
        return 0.0 if s is None else s.length_seconds

    def weights(self, seconds: float, name: str | None = None, loop: bool | str = True) -> dict[int, F32]:
        """``{mesh index: (T,) weights}`` of set ``name`` at ``seconds`` (empty without such a set)."""
        return self.blend_weights(seconds, {name: 1.0}, loop, normalize=False)

    def blend_weights(self, seconds: float, sets: Mapping[str | None, float], loop: bool | str = True, *,
                      normalize: bool = True) -> dict[int, F32]:
        """Several sets at once, each scaled by its weight (normalised to sum 1 per mesh when ``normalize``)."""
        out: dict[int, F32] = {}
        total: dict[int, float] = {}
        for name, w in sets.items():
            ms = self.find(name)
            if ms is None:
                continue
            n = self.scene.meshes[ms.mesh].n_morph_targets
            acc = out.setdefault(ms.mesh, np.zeros(n, np.float32))
            set_weights(ms, n, seconds * ms.ticks_per_second, loop, scale=float(w), out=acc)
            total[ms.mesh] = total.get(ms.mesh, 0.0) + float(w)
        if normalize:
            for i, s in total.items():
                if s > 0:
                    out[i] /= np.float32(s)
        return out

    def base(self, mesh_index: int) -> tuple[F32, F32 | None]:
        """The mesh's base positions and per-vertex normals as float32 (cached)."""
        if mesh_index not in self._base:
            m = self.scene.meshes[mesh_index]
            n = mesh_vertex_normals(m).astype(np.float32) if m.normals is not None else None
            self._base[mesh_index] = (np.ascontiguousarray(m.positions, dtype=np.float32), n)
        return self._base[mesh_index]

    def morph(self, mesh_index: int, weights: ArrayLike, *, normals: bool = True) -> tuple[F32, F32 | None]:
        """Morphed ``(positions (V, 3), normals (V, 3) or None)`` of a mesh, file vertex order.

        Normals are blended and renormalised when the mesh has normal deltas, the base's
        otherwise (the book's rule for a target without normals); ``None`` when it has no normals.
        """
        mesh = self.scene.meshes[mesh_index]
        bp, bn = self.base(mesh_index)
        if mesh.morph_deltas is None:
            return bp.copy(), None if bn is None else bn.copy()
        p = blend_positions(bp, mesh.morph_deltas, weights)
        if not normals or bn is None:
            return p, None
        if mesh.morph_normal_deltas is None:
            return p, bn.copy()
        return p, blend_normals(bn, mesh.morph_normal_deltas, weights)
