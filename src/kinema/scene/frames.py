"""Frame hierarchies as arrays: names, parent indices in depth-first order, local matrices.

A frame (the .X ``Frame``, a D3DXFRAME, a bone) is one row: ``names[i]``, ``parents[i]`` (``-1``
for a root, otherwise an index ``< i``) and ``local[i]``, its row-vector 4x4 transform relative to
its parent as loaded (the book's ``matOriginal``). Depth-first order means every subtree is a
contiguous range and one forward pass computes model-space ("combined") matrices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["FrameHierarchy", "local_to_model", "depth_levels"]


def depth_levels(parents: NDArray[np.int32]) -> list[NDArray[np.intp]]:
    """Frame indices grouped by depth (level 0 = roots), for level-batched hierarchy passes."""
    parents = np.asarray(parents)
    depth = np.zeros(len(parents), dtype=np.int32)
    for i, p in enumerate(parents):
        if p >= 0:
            depth[i] = depth[p] + 1
    return [np.flatnonzero(depth == d) for d in range(int(depth.max(initial=-1)) + 1)]


def local_to_model(
    parents: ArrayLike,
    local: ArrayLike,
    root: ArrayLike | None = None,
    *,
    levels: list[NDArray[np.intp]] | None = None,
) -> NDArray[np.float64]:
    """Model-space matrices ``combined[i] = local[i] @ combined[parent[i]]`` (book UpdateHierarchy).

    ``local`` is ``(..., F, 4, 4)``: leading axes are characters, all done at once, one matrix
    product per depth level (one character: a compiled pass over the frames). ``root``
    (``(..., 4, 4)``) is the matrix roots are multiplied by (the book's optional argument, a world
    transform).
    """
    parents = np.asarray(parents)
    local = np.asarray(local, dtype=np.float64)
    if local.ndim == 3 and (root is None or np.ndim(root) == 2):  # one character: frame by frame, compiled
        if len(parents) != len(local) or (len(parents) and (parents >= np.arange(len(parents))).any()):
            raise InputError(f"local_to_model: {len(parents)} parents for {len(local)} frames, each parent before its frame",
                             expected="parent indices in depth-first order (-1 for a root)")
        out = np.empty_like(local)
        r = np.eye(4) if root is None else np.ascontiguousarray(root, dtype=np.float64)
        _chain(parents.astype(np.int64, copy=False), np.ascontiguousarray(local), r, root is not None, out)
        return out
    if levels is None:
        levels = depth_levels(parents)
    out = np.empty_like(local)
    for d, idx in enumerate(levels):
        if d == 0:
            out[..., idx, :, :] = local[..., idx, :, :] if root is None else local[..., idx, :, :] @ np.asarray(root)[..., None, :, :]
        else:
            out[..., idx, :, :] = local[..., idx, :, :] @ out[..., parents[idx], :, :]
    return out


@nb.njit(cache=True, nogil=True)
def _chain(parents, local, root, use_root, out):  # pragma: no cover - compiled
    """``out[i] = local[i] @ out[parent[i]]`` in frame order (parents come first), roots ``@ root``;
    each product summed in the order of ``k`` (NumPy's may differ in the last bits)."""
    for i in range(parents.shape[0]):
        p = parents[i]
        if p < 0 and not use_root:
            out[i] = local[i]
            continue
        b = root if p < 0 else out[p]
        for r in range(4):
            for c in range(4):
                s = 0.0
                for k in range(4):
                    s += local[i, r, k] * b[k, c]
                out[i, r, c] = s


@dataclass(eq=False)
class FrameHierarchy:
    """Frames in depth-first order. Unnamed frames have the name ``""`` and are never found."""

    names: list[str]
    parents: NDArray[np.int32]
    local: NDArray[np.float64]
    _levels: list[NDArray[np.intp]] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.parents = np.asarray(self.parents, dtype=np.int32).reshape(-1)
        n = len(self.names)
        if self.parents.shape != (n,):
            raise InputError(f"FrameHierarchy: {n} names but {self.parents.shape[0]} parents")
        self.local = np.asarray(self.local, dtype=np.float64).reshape(n, 4, 4) if n else np.zeros((0, 4, 4))
        idx = np.arange(n)
        bad = (self.parents >= idx) | (self.parents < -1)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"FrameHierarchy: frame {i} ({self.names[i]!r}) has parent {int(self.parents[i])}",
                expected="a parent index before the frame (depth-first order) or -1",
            )

    @classmethod
    def empty(cls) -> "FrameHierarchy":
        return cls([], np.zeros(0, np.int32), np.zeros((0, 4, 4)))

    def __len__(self) -> int:
        return len(self.names)

    @cached_property
    def _index(self) -> dict[str, int]:
        index: dict[str, int] = {}
        for i, name in enumerate(self.names):
            if name and name not in index:
                index[name] = i
        return index

    def find(self, name: str | None) -> int | None:
        """Index of the first frame called ``name`` (case-sensitive, like D3DX); ``None`` if absent."""
        if not name:
            return None
        return self._index.get(name)

    @property
    def levels(self) -> list[NDArray[np.intp]]:
        if self._levels is None:
            self._levels = depth_levels(self.parents)
        return self._levels

    @cached_property
    def depth(self) -> NDArray[np.int32]:
        d = np.zeros(len(self), dtype=np.int32)
        for i, p in enumerate(self.parents):
            if p >= 0:
                d[i] = d[p] + 1
        return d

    def roots(self) -> NDArray[np.intp]:
        return np.flatnonzero(self.parents == -1)

    def children(self, i: int) -> NDArray[np.intp]:
        return np.flatnonzero(self.parents == i)

    def subtree(self, i: int) -> range:
        """Indices of frame ``i`` and all its descendants (contiguous in depth-first order)."""
        d = self.depth
        end = i + 1
        while end < len(self) and d[end] > d[i]:
            end += 1
        return range(i, end)

    def model(self, local: ArrayLike | None = None, root: ArrayLike | None = None) -> NDArray[np.float64]:
        """Combined (model-space) matrices for ``local`` (default: the rest pose), ``(..., F, 4, 4)``."""
        return local_to_model(self.parents, self.local if local is None else local, root, levels=self.levels)

    def tree_text(self, indent: str = "  ", unnamed: str = "No Name") -> str:
        """The ParseFrame demo's listing: one name per line, indented by depth."""
        return "\n".join(f"{indent * int(d)}{n or unnamed}" for n, d in zip(self.names, self.depth))
