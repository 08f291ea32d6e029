"""Morph targets and key-framed morph sets as scene data (book chapters 8-10).

A mesh's targets are deltas from its base (:attr:`Mesh.morph_deltas`, glTF's model). Files that
store absolute targets -- the book's .X ``MorphAnimationSet`` meshes, MD2 frames, separate
``Mesh1.x``... files -- go through :func:`with_targets`, which checks that every target has the
base's vertex count (naming both meshes and their counts when not) and subtracts the base.

A :class:`MorphAnimationSet` is the book's key list ``(Time, Mesh)`` bound to one base mesh: key
``k`` shows target ``targets[k]`` of ``scene.meshes[mesh]`` (``-1``: the base itself, ``-2``: a
mesh the file names but does not have). Sampling it is :mod:`kinema.morph.keys`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .mesh import Mesh, mesh_vertex_normals

__all__ = ["MorphAnimationSet", "BASE", "MISSING", "with_targets", "target_positions", "check_compatible"]

F64 = NDArray[np.float64]
#: target index of a key that shows the base mesh itself
BASE = -1
#: target index of a key whose mesh the file does not have (it shows the base; a warning says so)
MISSING = -2


@dataclass(eq=False)
class MorphAnimationSet:
    """Keys ``(times[k], targets[k])`` over the morph targets of ``scene.meshes[mesh]``.

    ``times`` are ticks (ascending; the .X files count milliseconds, ``ticks_per_second`` 1000);
    ``key_names`` the mesh name each key gives in the file (what a writer writes back); ``loop``
    the ``Loop`` field of MeshConv's template variant (``None`` when the file has none).
    """

    name: str
    mesh: int
    times: F64
    targets: NDArray[np.int32]
    key_names: list[str] = field(default_factory=list)
    loop: bool | None = None
    ticks_per_second: float = 1000.0

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.targets = np.asarray(self.targets, dtype=np.int32).reshape(-1)
        if len(self.times) != len(self.targets):
            raise InputError(f"morph set {self.name!r}: {len(self.times)} key times for {len(self.targets)} key targets")
        if len(self.times) > 1 and np.any(np.diff(self.times) < 0):
            raise InputError(f"morph set {self.name!r}: key times are not ascending")
        if not self.key_names:
            self.key_names = [""] * len(self.times)

    @property
    def n_keys(self) -> int:
        return len(self.times)

    @property
    def length(self) -> float:
        """The last key's time in ticks (the book's ``m_Length``); 0 without keys."""
        return float(self.times[-1]) if len(self.times) else 0.0

    @property
    def length_seconds(self) -> float:
        return self.length / self.ticks_per_second

    def key_weights(self, n_targets: int) -> NDArray[np.float32]:
        """``(K, n_targets)`` weights at each key: one-hot on the key's target (zeros for the base).

        Linear interpolation of these rows between key times is exactly the book's
        ``lerp(source, target, s)`` -- a glTF ``weights`` channel with LINEAR sampling.
        """
        w = np.zeros((self.n_keys, n_targets), np.float32)
        ok = (self.targets >= 0) & (self.targets < n_targets)
        w[np.flatnonzero(ok), self.targets[ok]] = 1.0
        return w


def check_compatible(base: Mesh, target: Mesh, context: str = "") -> None:
    """Raise :class:`InputError` unless ``target`` has ``base``'s vertex count (book rule 2a)."""
    if target.n_vertices != base.n_vertices:
        where = f"{context}: " if context else ""
        raise InputError(
            f"{where}morph target mesh {target.name!r} has {target.n_vertices} vertices but base mesh {base.name!r} has {base.n_vertices}",
            expected="targets with the base's vertex count and order",
        )


def _per_vertex(mesh: Mesh) -> bool:
    return mesh.normals is not None and len(mesh.normals) == mesh.n_vertices and mesh.face_normal_indices is not None and bool(
        np.array_equal(mesh.face_normal_indices, mesh.face_indices)
    )


def with_targets(base: Mesh, targets: Sequence[Mesh], names: Sequence[str] | None = None, *, context: str = "") -> Mesh:
    """A copy of ``base`` carrying ``targets`` (absolute meshes, base vertex order) as deltas.

    Normal deltas come from per-vertex normals (a target without normals keeps the base's: delta
    0, the book's mixed-layout rule); a base with per-corner normals is given per-vertex ones
    (corner normals averaged) so that base and deltas agree. A base without normals gets no
    normal deltas. Targets already on ``base`` are kept, the new ones appended.
    """
    if names is None:
        names = [t.name for t in targets]
    if len(names) != len(targets):
        raise InputError(f"{len(names)} names for {len(targets)} morph targets")
    for t in targets:
        check_compatible(base, t, context)
    nv = base.n_vertices
    deltas = np.stack([t.positions - base.positions for t in targets]).astype(np.float32) if targets else np.zeros((0, nv, 3), np.float32)
    changes: dict = {}
    ndeltas = None
    if base.normals is not None:
        bn = mesh_vertex_normals(base)
        ndeltas = np.stack([(mesh_vertex_normals(t) - bn) if t.normals is not None else np.zeros((nv, 3)) for t in targets]).astype(np.float32) if targets else np.zeros((0, nv, 3), np.float32)
        if not _per_vertex(base):
            changes.update(normals=bn, face_normal_indices=base.face_indices.copy())
    if base.morph_deltas is not None:
        deltas = np.concatenate([base.morph_deltas, deltas])
        if ndeltas is not None:
            old = base.morph_normal_deltas if base.morph_normal_deltas is not None else np.zeros_like(base.morph_deltas)
            ndeltas = np.concatenate([old, ndeltas])
        names = list(base.morph_names) + list(names)
    return dataclasses.replace(base, morph_deltas=deltas, morph_normal_deltas=ndeltas, morph_names=list(names), **changes)


def target_positions(mesh: Mesh, index: int) -> F64:
    """Absolute positions of target ``index`` (``-1``/``-2``: the base itself)."""
    if index < 0:
        return mesh.positions.copy()
    if mesh.morph_deltas is None or index >= mesh.n_morph_targets:
        raise InputError(f"mesh {mesh.name!r} has {mesh.n_morph_targets} morph targets, no target {index}")
    return mesh.positions + mesh.morph_deltas[index].astype(np.float64)

