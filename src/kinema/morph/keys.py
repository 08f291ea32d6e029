"""Key-framed morphing (book chapter 9): key search, the segment scalar, looping, weights.

For a time ``t`` (ticks) with ``times[i] <= t < times[i+1]`` the source is key ``i``, the target
key ``i+1`` and ``s = (t - times[i]) / (times[i+1] - times[i])``. Fixed where the book's
``cMorphAnimationCollection::Update`` is not:

* ``t >= length`` (the last key's time) gives ``(last, last, 0)`` -- the book computes
  ``1/0 · 0`` = NaN there, which is every non-looping clamp;
* ``t`` before the first key gives ``(0, 1, 0)`` instead of an unsigned underflow;
* keys at equal times are never a segment of their own (no 0/0);
* times are float ticks (the book truncates to integer ms).

Looping is :func:`kinema.timing.bound_ticks`: ``"book"`` (``True``) wraps with period
``length + 1`` once ``t > length`` as the CD code does; ``"repeat"``, ``"pingpong"``,
``"clamp"``/``False`` too. A segment becomes morph weights ``(1-s)`` on the source key's target
and ``s`` on the target key's (keys showing the base add nothing): blending those with
:func:`kinema.morph.blend_positions` is the book's ``lerp(source, target, s)`` exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene.morph import MorphAnimationSet
from ..timing import bound_ticks

__all__ = ["segment", "set_weights", "find_set", "update"]

F64 = NDArray[np.float64]


def segment(ms: MorphAnimationSet, ticks: ArrayLike, loop: bool | str = True) -> tuple[NDArray[np.intp], NDArray[np.intp], F64]:
    """``(k1, k2, s)`` -- source key, target key and scalar -- for times in ticks (any shape)."""
    t = bound_ticks(ticks, ms.length, loop) if ms.length > 0 else np.maximum(np.asarray(ticks, dtype=np.float64), 0.0)
    times = ms.times
    n = len(times)
    if n == 0:
        z = np.zeros(np.shape(t), np.intp)
        return z, z.copy(), np.zeros(np.shape(t))
    k1 = np.searchsorted(times, t, side="right") - 1
    before = k1 < 0
    k1 = np.clip(k1, 0, n - 1)
    last = k1 >= n - 1
    k2 = np.where(last, n - 1, k1 + 1)
    dt = times[k2] - times[k1]
    s = np.where(last | before | (dt <= 0), 0.0, (t - times[k1]) / np.where(dt > 0, dt, 1.0))
    return k1.astype(np.intp), k2.astype(np.intp), s


def set_weights(ms: MorphAnimationSet, n_targets: int, ticks: ArrayLike, loop: bool | str = True, scale: float = 1.0,
                out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
    """Morph weights ``(..., n_targets)`` of set ``ms`` at ``ticks``, times ``scale``, added to ``out``."""
    k1, k2, s = segment(ms, ticks, loop)
    shape = np.shape(s)
    w = np.zeros(shape + (n_targets,), np.float32) if out is None else out
    flat = w.reshape(-1, n_targets)
    rows = np.arange(flat.shape[0])
    for k, f in ((k1.reshape(-1), (1.0 - s).reshape(-1)), (k2.reshape(-1), s.reshape(-1))):
        tgt = ms.targets[k] if len(ms.targets) else np.zeros(0, np.int32)
        ok = tgt >= 0
        np.add.at(flat, (rows[ok], tgt[ok]), (scale * f[ok]).astype(np.float32))
    return w


def find_set(sets: Sequence[MorphAnimationSet], name: str | None) -> MorphAnimationSet | None:
    """The set named ``name`` (case-insensitive, the book's ``stricmp``), the first for ``None``, else ``None``.

    The book's ``Update(NULL, ...)`` takes the head of its list, which is the set parsed *last*;
    kinema takes the first in file order.
    """
    if not sets:
        return None
    if name is None:
        return sets[0]
    key = name.lower()
    return next((s for s in sets if s.name.lower() == key), None)


def update(sets: Sequence[MorphAnimationSet], name: str | None, ticks: float, loop: bool | str = True) -> tuple[str | None, str | None, float]:
    """The book's ``Update(name, Time, Loop)``: ``(source mesh name, target mesh name, scalar)``.

    An unknown name, or a set without keys, gives ``(None, None, 0.0)`` as in the book.
    """
    ms = find_set(sets, name)
    if ms is None or ms.n_keys == 0:
        return None, None, 0.0
    k1, k2, s = segment(ms, float(ticks), loop)
    return ms.key_names[int(k1)], ms.key_names[int(k2)], float(s)
