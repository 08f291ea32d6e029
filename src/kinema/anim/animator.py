"""The scene-level animator: a scene's skeleton, clips and skins, evaluated into poses and drawables.

>>> anim = SceneAnimator(scene)                                   # doctest: +SKIP
>>> pose = anim.evaluate(1.25)                                    # first set, book looping
>>> pose = anim.evaluate_blend(1.25, {"walk": 0.7, "wave": 0.3})  # normalised blend
>>> positions, normals = anim.skin(pose, 0)

Time is in seconds and becomes ticks with the set's ``ticks_per_second``, else the scene's, else
:data:`kinema.timing.DEFAULT_TICKS_PER_SECOND` (1000, the book's milliseconds). The ``*_ticks``
methods take ticks directly (the book's ``Update(set, T, loop)``). Evaluation is stateless: every
call starts from the rest pose, as the book's ``Reset()`` protocol does.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4
from ..scene import Drawable, Scene
from .blending import Layer, apply_update, blend_additive, blend_book, blend_normalized
from .sampling import Clip, bound_ticks
from .skeleton import Skeleton
from .skinning import SkinBinding, mesh_vertex_normals

__all__ = ["Pose", "SceneAnimator"]

F64 = NDArray[np.float64]
BlendMode = Literal["normalized", "book"]


@dataclass(eq=False)
class Pose:
    """A skeleton pose: ``local`` and ``model`` (combined) matrices, ``(..., F, 4, 4)``.

    ``ticks`` records the clip times used (set name → ticks); ``weight_sum`` the per-joint total
    blend weight of a normalised blend (``> 1`` where weights were normalised).
    """

    local: F64
    model: F64
    ticks: dict[str | None, F64] = field(default_factory=dict)
    weight_sum: F64 | None = None


class SceneAnimator:
    """Builds the skeleton, binds every animation set to frames by name, packs skins once.

    Options: ``clamp`` (keep key interpolation in [0, 1]; ``False`` extrapolates before a track's
    first key, like the CD code), ``matrix_interpolation`` (``"lerp"``: D3DX element-wise;
    ``"rigid"``: decomposed), ``normalize_rotations`` (default: unit keys and slerp results;
    ``False`` is the book's D3DX use of keys as stored), ``unknown_set`` (``"raise"`` a KeyError or
    ``"ignore"`` -- the book's silent no-op, giving the rest pose), ``dtype`` of skinned output,
    ``max_influences`` cap (heaviest kept, renormalised), ``backend`` for LBS.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        clamp: bool = True,
        matrix_interpolation: Literal["lerp", "rigid"] = "lerp",
        normalize_rotations: bool = True,
        unknown_set: Literal["raise", "ignore"] = "raise",
        dtype: type | np.dtype = np.float32,
        max_influences: int | None = None,
        backend: Literal["auto", "numba", "numpy"] = "auto",
        warn: bool = True,
    ) -> None:
        self.scene = scene
        self.skeleton = Skeleton(scene.frames)
        self.rest_model = self.skeleton.model()
        self.clamp = clamp
        self.matrix_interpolation = matrix_interpolation
        self.normalize_rotations = normalize_rotations
        self.unknown_set = unknown_set
        self.backend = backend
        self.clips = [Clip.from_set(s, self.skeleton, default_ticks_per_second=scene.ticks_per_second) for s in scene.animation_sets]
        self.set_names: list[str | None] = [s.name for s in scene.animation_sets]
        self.skins: list[SkinBinding | None] = [
            SkinBinding.from_mesh(m, self.skeleton, self.rest_model, mesh_index=i, dtype=dtype, max_influences=max_influences)
            if m.is_skinned
            else None
            for i, m in enumerate(scene.meshes)
        ]
        self._static_normals: dict[int, F64] = {}
        self._render_skins: dict[int, SkinBinding] = {}
        self._split_cache: dict[int, bool] = {}
        if warn:
            for c in self.clips:
                if c.unmatched:
                    warnings.warn(f"animation set {c.name!r}: {len(c.unmatched)} animation(s) name no frame and are skipped: {c.unmatched[:5]}", stacklevel=2)
            for b in self.skins:
                if b is not None and b.report.unnormalized:
                    warnings.warn(
                        f"mesh {scene.meshes[b.mesh_index].name!r}: {b.report.unnormalized} vertices' weights do not sum to 1 "
                        f"(max error {b.report.max_weight_error:.3g}); normalised",
                        stacklevel=2,
                    )

    # ----------------------------------------------------------------------------- clips, time

    @property
    def unmatched(self) -> dict[str | None, list[str | None]]:
        """Per set, the animation targets that name no frame (skipped, not bound to the root)."""
        return {c.name: list(c.unmatched) for c in self.clips if c.unmatched}

    def clip(self, set_name: str | None = None) -> Clip | None:
        """The clip of set ``set_name`` (case-insensitive, as the book), or the first set for ``None``."""
        if not self.clips:
            if self.unknown_set == "ignore":
                return None
            raise KeyError("scene has no animation sets")
        if set_name is None:
            return self.clips[0]
        key = set_name.lower()
        for c in self.clips:
            if (c.name or "").lower() == key:
                return c
        if self.unknown_set == "ignore":
            return None
        raise KeyError(f"no animation set {set_name!r} (the scene has {', '.join(repr(n) for n in self.set_names)})")

    def ticks(self, time_seconds: ArrayLike, set_name: str | None = None) -> F64:
        """Seconds → the set's ticks (unbounded)."""
        c = self.clip(set_name)
        tps = c.ticks_per_second if c is not None else 1.0
        return np.asarray(time_seconds, dtype=np.float64) * tps

    def _sample(self, clip: Clip, ticks: ArrayLike) -> F64:
        return clip.sample(ticks, clamp=self.clamp, matrix_interpolation=self.matrix_interpolation, normalize_rotations=self.normalize_rotations)

    # ------------------------------------------------------------------------------------ poses

    def pose(self, local: ArrayLike, root: ArrayLike | None = None) -> Pose:
        """A pose from local matrices ``(..., F, 4, 4)`` (``root`` multiplies the roots)."""
        local = np.asarray(local, dtype=np.float64)
        return Pose(local, self.skeleton.model(local, root))

    def rest_pose(self) -> Pose:
        return Pose(self.skeleton.rest_pose(), self.rest_model.copy())

    def evaluate_ticks(self, ticks: ArrayLike, set_name: str | None = None, loop: bool | str = True) -> Pose:
        """The book's ``Reset(); Update(set, T, loop)``: the set's tracks replace their joints' locals."""
        clip = self.clip(set_name)
        t = np.asarray(ticks, dtype=np.float64)
        local = self.skeleton.rest_pose(t.shape)
        if clip is None:
            return self.pose(local)
        tb = bound_ticks(t, clip.length, loop)
        apply_update(local, Layer(clip.joints, self._sample(clip, tb)))
        pose = self.pose(local)
        pose.ticks = {clip.name: tb}
        return pose

    def evaluate(self, time_seconds: ArrayLike, set_name: str | None = None, loop: bool | str = True) -> Pose:
        """One set at ``time_seconds`` (array for many characters); ``set_name=None`` is the first set."""
        clip = self.clip(set_name)
        tps = clip.ticks_per_second if clip is not None else 1.0
        return self.evaluate_ticks(np.asarray(time_seconds, dtype=np.float64) * tps, set_name, loop)

    def _layers(
        self,
        weights: Mapping[str | None, float | ArrayLike],
        ticks_of: Mapping[str | None, F64],
        loop: bool | str,
        masks: Mapping[str | None, ArrayLike] | None,
    ) -> tuple[list[Layer], dict[str | None, F64]]:
        layers: list[Layer] = []
        used: dict[str | None, F64] = {}
        for name, w in weights.items():
            clip = self.clip(name)
            if clip is None:
                continue
            tb = bound_ticks(ticks_of[name], clip.length, loop)
            used[clip.name] = tb
            m = None if masks is None or name not in masks else np.asarray(masks[name], dtype=np.float64)
            layers.append(Layer(clip.joints, self._sample(clip, tb), np.asarray(w, dtype=np.float64), m))
        return layers, used

    def evaluate_blend(
        self,
        time_seconds: ArrayLike | Mapping[str | None, ArrayLike],
        weights: Mapping[str | None, float | ArrayLike],
        mode: BlendMode = "normalized",
        loop: bool | str = True,
        *,
        masks: Mapping[str | None, ArrayLike] | None = None,
        additive: Mapping[str | None, float | ArrayLike] | None = None,
        reference: ArrayLike | None = None,
    ) -> Pose:
        """Blend several sets at ``time_seconds`` (one time, or a per-set mapping: per-set clocks).

        ``mode="normalized"``: per-joint normalised blend (:func:`~.blending.blend_normalized`).
        ``mode="book"``: the book's ``Reset`` + ``Blend`` difference blending
        (``L = O + Σ w·(A - O)``). ``masks`` gives per-set per-joint weights (partial body);
        ``additive`` sets (with weights) are then added on top relative to ``reference`` locals
        (default the rest pose).
        """
        def ticks_for(name: str | None) -> F64:
            t = time_seconds[name] if isinstance(time_seconds, Mapping) else time_seconds
            return self.ticks(t, name)

        return self._blend(ticks_for, weights, mode, loop, masks, additive, reference)

    def blend_ticks(
        self,
        ticks: ArrayLike | Mapping[str | None, ArrayLike],
        weights: Mapping[str | None, float | ArrayLike],
        mode: BlendMode = "book",
        loop: bool | str = True,
        *,
        masks: Mapping[str | None, ArrayLike] | None = None,
        additive: Mapping[str | None, float | ArrayLike] | None = None,
        reference: ArrayLike | None = None,
    ) -> Pose:
        """:meth:`evaluate_blend` with times in ticks (default ``mode="book"``: the CD's ``Blend``)."""
        def ticks_for(name: str | None) -> F64:
            return np.asarray(ticks[name] if isinstance(ticks, Mapping) else ticks, dtype=np.float64)

        return self._blend(ticks_for, weights, mode, loop, masks, additive, reference)

    def _blend(self, ticks_for, weights, mode, loop, masks, additive, reference) -> Pose:  # type: ignore[no-untyped-def]
        names = list(weights) + [n for n in (additive or {}) if n not in weights]
        ticks_of = {n: ticks_for(n) for n in names}
        layers, used = self._layers(weights, ticks_of, loop, masks)
        rest = self.skeleton.rest
        wsum = None
        if mode == "book":
            local = blend_book(rest, layers)
        elif mode == "normalized":
            local, wsum = blend_normalized(rest, layers)
        else:
            raise ValueError(f"unknown blend mode {mode!r} (expected 'normalized' or 'book')")
        if additive:
            add_layers, add_used = self._layers(additive, ticks_of, loop, masks)
            used.update(add_used)
            ref = rest if reference is None else np.asarray(reference, dtype=np.float64)
            local = blend_additive(local, add_layers, ref)
        lead = np.broadcast_shapes(*[np.shape(t) for t in ticks_of.values()]) if ticks_of else ()
        local = np.broadcast_to(local, lead + rest.shape).copy()
        pose = self.pose(local)
        pose.ticks = used
        pose.weight_sum = wsum
        return pose

    # -------------------------------------------------------------------------------- skinning

    def palette(self, pose: Pose, mesh_index: int) -> F64 | None:
        """Bone matrices ``(B, 4, 4)`` = ``offset @ combined`` of a skinned mesh; ``None`` if static."""
        b = self.skins[mesh_index]
        return None if b is None else b.palette(pose.model)

    def _static_vertex_normals(self, mesh_index: int) -> F64:
        if mesh_index not in self._static_normals:
            self._static_normals[mesh_index] = mesh_vertex_normals(self.scene.meshes[mesh_index])
        return self._static_normals[mesh_index]

    def skin(
        self, pose: Pose, mesh_index: int, *, method: Literal["lbs", "dq"] = "lbs", normals: bool = True
    ) -> tuple[NDArray, NDArray | None]:
        """Posed ``(positions (V, 3), normals (V, 3) or None)`` in file vertex order, model space.

        Skinned meshes are skinned (their container frame is ignored, as the book draws them with
        world = I); static meshes are moved by their frame's combined matrix.
        """
        b = self.skins[mesh_index]
        if b is not None:
            return b.skin(pose.model, method=method, normals=normals, backend=self.backend)
        mesh = self.scene.meshes[mesh_index]
        m = pose.model[..., mesh.frame, :, :] if mesh.frame is not None else np.eye(4)
        pos = mat4.transform_points(mesh.positions, m)
        nrm = mat4.transform_normals(self._static_vertex_normals(mesh_index), m) if normals else None
        return pos, nrm

    def _splits(self, mesh_index: int) -> bool:
        """Whether the mesh's render vertices differ in number from its file vertices."""
        if mesh_index not in self._split_cache:
            mesh = self.scene.meshes[mesh_index]
            self._split_cache[mesh_index] = len(mesh.render_arrays().source) != mesh.n_vertices
        return self._split_cache[mesh_index]

    def skin_render(self, pose: Pose, mesh_index: int) -> tuple[NDArray, NDArray]:
        """Posed positions and normals per ``mesh.render_arrays()`` vertex (split where normals differ).

        Use this instead of :meth:`skin` when a mesh's normals are per face corner (hard edges).
        """
        mesh = self.scene.meshes[mesh_index]
        b = self.skins[mesh_index]
        if b is not None:
            if mesh_index not in self._render_skins:
                self._render_skins[mesh_index] = b.for_render(mesh)
            p, n = self._render_skins[mesh_index].skin(pose.model, backend=self.backend)
            assert n is not None
            return p, n
        ra = mesh.render_arrays()
        m = pose.model[..., mesh.frame, :, :] if mesh.frame is not None else np.eye(4)
        return mat4.transform_points(ra.positions, m), mat4.transform_normals(ra.normals, m)

    def posed_vertices(self, pose: Pose) -> F64:
        """All meshes' posed positions concatenated in file order, ``(N, 3)`` (``kinema pose --vertices``)."""
        parts = [np.asarray(self.skin(pose, i, normals=False)[0], dtype=np.float64) for i in range(len(self.scene.meshes))]
        return np.concatenate(parts, axis=-2) if parts else np.zeros((0, 3))

    def drawables(self, pose: Pose, world: ArrayLike | None = None, skinning: Literal["cpu", "gpu"] = "cpu") -> list[Drawable]:
        """One :class:`~kinema.scene.Drawable` per mesh for a single pose.

        Static meshes get ``world = combined[frame] @ world``. Skinned meshes get ``world`` and
        either CPU-skinned ``positions``/``normals`` or, for ``"gpu"``, ``bones``. CPU data is in
        file vertex order, except for meshes whose normals split vertices (per-corner normals, hard
        edges): those get one entry per ``mesh.render_arrays()`` vertex (:meth:`skin_render`), so the
        CPU and GPU paths shade alike. The GPU palette is
        the palette ``offset @ combined`` with one extra last entry, the mesh frame's combined
        matrix (what vertices without influences follow).
        """
        w = np.eye(4) if world is None else np.asarray(world, dtype=np.float64)
        out: list[Drawable] = []
        for i, mesh in enumerate(self.scene.meshes):
            b = self.skins[i]
            if b is None:
                m = pose.model[mesh.frame] if mesh.frame is not None else np.eye(4)
                out.append(Drawable(mesh, world=m @ w))
            elif skinning == "gpu":
                out.append(Drawable(mesh, world=w.copy(), bones=b.full_palette(pose.model)))
            elif skinning == "cpu":
                if self._splits(i):
                    p, n = self.skin_render(pose, i)
                else:
                    p, n = b.skin(pose.model, backend=self.backend)
                out.append(Drawable(mesh, world=w.copy(), positions=p, normals=n))
            else:
                raise ValueError(f"unknown skinning {skinning!r} (expected 'cpu' or 'gpu')")
        return out

    def skeleton_lines(self, pose: Pose, world: ArrayLike | None = None) -> F64:
        """``(L, 2, 3)`` parent→child joint segments (``world`` applied if given)."""
        lines = self.skeleton.lines(pose.model)
        if world is not None:
            lines = mat4.transform_points(lines.reshape(-1, 3), np.asarray(world, dtype=np.float64)).reshape(lines.shape)
        return lines

    def bounds(self, pose: Pose | None = None) -> tuple[F64, F64]:
        """Axis-aligned bounds of every mesh in ``pose`` (default the rest pose), model space."""
        pose = self.rest_pose() if pose is None else pose
        v = self.posed_vertices(pose)
        if len(v) == 0:
            return np.zeros(3), np.zeros(3)
        return v.min(axis=0), v.max(axis=0)
