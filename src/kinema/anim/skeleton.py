"""Skeletons as arrays: names, parent indices (depth-first), rest local matrices.

A :class:`Skeleton` is the runtime view of a :class:`~kinema.scene.FrameHierarchy`: every frame
is a joint (the book's bones are just frames a skin refers to). ``rest`` is the local matrix as
loaded (the book's ``matOriginal``); resetting a pose means copying it. Local-to-model
(``combined[i] = local[i] @ combined[parent[i]]``, spec ch04-06 §4.5) runs one batched matrix
product per depth level, so ``local`` may carry leading axes for many characters at once.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import FrameHierarchy, local_to_model

__all__ = ["Skeleton"]

F64 = NDArray[np.float64]


class Skeleton:
    """Joints in depth-first order (parent index < child index, ``-1`` for roots)."""

    def __init__(self, frames: FrameHierarchy) -> None:
        self.frames = frames
        self.names: list[str] = list(frames.names)
        self.parents: NDArray[np.int32] = frames.parents
        self.rest: F64 = frames.local
        self.rest.setflags(write=False)
        self.levels = frames.levels

    @classmethod
    def from_arrays(cls, names: list[str], parents: ArrayLike, rest: ArrayLike) -> "Skeleton":
        return cls(FrameHierarchy(list(names), np.asarray(parents), np.asarray(rest, dtype=np.float64)))

    def __len__(self) -> int:
        return len(self.names)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def find(self, name: str | None) -> int | None:
        """First joint called ``name`` (case-sensitive, as D3DX ``Find``); unnamed joints never match."""
        return self.frames.find(name)

    def index(self, name: str) -> int:
        i = self.find(name)
        if i is None:
            raise KeyError(f"no joint called {name!r}")
        return i

    def rest_pose(self, shape: int | tuple[int, ...] = ()) -> F64:
        """A fresh copy of the rest locals (the book's ``Reset``), optionally tiled to ``shape + (F, 4, 4)``."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        return np.broadcast_to(self.rest, shape + self.rest.shape).copy()

    def model(self, local: ArrayLike | None = None, root: ArrayLike | None = None) -> F64:
        """Combined (model-space) matrices of ``local`` ``(..., F, 4, 4)`` (default: rest pose).

        ``root`` (``(..., 4, 4)``) multiplies the roots, like the book's ``UpdateHierarchy(matrix)``.
        """
        return local_to_model(self.parents, self.rest if local is None else local, root, levels=self.levels)

    def descendants(self, joint: int | str, *, include_self: bool = True) -> NDArray[np.intp]:
        """Indices of a joint's subtree (contiguous in depth-first order)."""
        i = self.index(joint) if isinstance(joint, str) else int(joint)
        r = self.frames.subtree(i)
        return np.arange(r.start if include_self else r.start + 1, r.stop)

    def mask(self, joints: Iterable[int | str], *, subtree: bool = True, value: float = 1.0) -> F64:
        """Per-joint weights ``(F,)``: ``value`` on ``joints`` (and their subtrees), 0 elsewhere.

        A partial-body mask: ``skeleton.mask(["Spine"])`` selects the upper body.
        """
        m = np.zeros(len(self))
        for j in joints:
            sel = self.descendants(j) if subtree else [self.index(j) if isinstance(j, str) else int(j)]
            m[sel] = value
        return m

    def lines(self, model: ArrayLike) -> F64:
        """``(L, 2, 3)`` segments from each parent's origin to its child's (debug skeleton overlay)."""
        model = np.asarray(model, dtype=np.float64)
        child = np.flatnonzero(self.parents >= 0)
        org = model[..., :, 3, :3]
        return np.stack([org[..., self.parents[child], :], org[..., child, :]], axis=-2)
