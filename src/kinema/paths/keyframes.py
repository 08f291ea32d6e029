"""Time-based key-framed motion with whole-matrix keys (the book's TimedAnim, ch01-03 §2 items 18-22).

Keys are ``(time_ms, 4x4 matrix)`` sorted by time. The lookup is the book's: ``k`` = the last key
with ``t >= time_k`` (from ``k = 0``), ``k2 = k + 1`` unless ``k`` is the last key, and
``s = (t - time_k) / (time_k2 - time_k)`` -- in *float* division (the book divides two DWORDs,
which makes ``s = 0`` between keys) with a zero gap treated as 1. After the last key the result is
the last key (no loop unless asked). Before the first key the first key is held.

Interpolation is the book's element-wise matrix lerp by default; it is not rigid (mid-way between
a half-turn and the identity the matrix nearly collapses, T2.3). ``rigid=True`` interpolates
scale / rotation (slerp) / translation instead and stays a rotation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import mat4

__all__ = ["MatrixKeys", "timedanim_keys", "TIMEDANIM_KEYS"]

F64 = NDArray[np.float64]


class MatrixKeys:
    """A sorted list of matrix keys at millisecond times."""

    def __init__(self, times_ms: ArrayLike, matrices: ArrayLike) -> None:
        times = np.asarray(times_ms, dtype=np.float64).reshape(-1)
        mats = np.asarray(matrices, dtype=np.float64)
        if mats.shape != (len(times), 4, 4):
            raise InputError(f"matrix keys: {len(times)} times but matrices of shape {mats.shape}", expected=f"({len(times)}, 4, 4)")
        if len(times) == 0:
            raise InputError("matrix keys: no keys")
        if np.any(np.diff(times) < 0):
            raise InputError("matrix keys: times are not in ascending order", found=str(times.tolist()))
        self.times = times
        self.matrices = mats
        self.times.flags.writeable = False
        self.matrices.flags.writeable = False

    def __len__(self) -> int:
        return len(self.times)

    @property
    def duration_ms(self) -> float:
        """Time of the last key."""
        return float(self.times[-1])

    def lookup(self, t_ms: ArrayLike, *, loop: bool = False) -> tuple[NDArray[np.int64], NDArray[np.int64], F64]:
        """The book's ``(k, k2, s)`` for each time (``loop``: ``t mod duration`` first)."""
        t = self._time(t_ms, loop)
        n = len(self.times)
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, n - 1)
        k2 = np.where(k == n - 1, k, k + 1)
        gap = self.times[k2] - self.times[k]
        gap = np.where(gap == 0, 1.0, gap)
        s = (t - self.times[k]) / gap
        # Before the first key: hold it. After the last key k == k2 (the book's s grows past 1
        # there but multiplies a zero difference); clipping keeps 0 <= s <= 1 for every mode.
        return k, k2, np.clip(s, 0.0, 1.0)

    def _time(self, t_ms: ArrayLike, loop: bool) -> F64:
        t = np.asarray(t_ms, dtype=np.float64)
        if loop and self.duration_ms > 0:
            t = np.mod(t, self.duration_ms)
        return t

    def at(self, t_ms: ArrayLike, *, rigid: bool = False, loop: bool = False) -> F64:
        """The interpolated matrix at ``t_ms`` (``(...)`` → ``(..., 4, 4)``).

        ``rigid=False``: the book's ``(M_k2 - M_k)·s + M_k``. ``rigid=True``: decompose both keys,
        lerp scale and translation, slerp rotation (see :func:`kinema.math.mat4.rigid_lerp`).
        ``loop``: wrap the time by the last key's time (the demo's "runs continuously").
        """
        k, k2, s = self.lookup(t_ms, loop=loop)
        a, b = self.matrices[k], self.matrices[k2]
        return mat4.rigid_lerp(a, b, s) if rigid else mat4.lerp(a, b, s)


def timedanim_keys() -> MatrixKeys:
    """The book's four keys (Fig 2.1), 400 ms apart, with the printed values: identity;
    RotZ(1.57) then move (50,0,0); RotZ(3.14) then move (25,25,0); identity."""
    k1 = [[0.000796, 1.0, 0.0, 0.0], [-1.0, 0.000796, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [50.0, 0.0, 0.0, 1.0]]
    k2 = [[-0.99999, 0.001593, 0.0, 0.0], [-0.001593, -0.99999, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [25.0, 25.0, 0.0, 1.0]]
    eye = np.eye(4).tolist()
    return MatrixKeys([0, 400, 800, 1200], [eye, k1, k2, eye])


TIMEDANIM_KEYS = timedanim_keys()
