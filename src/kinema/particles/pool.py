"""The particle pool: structure-of-arrays storage with a fixed capacity.

Live particles are the first ``count`` rows of every column (dense); new ones are appended, the
expired removed inside the update kernel (swap-remove or a stable compaction), so nothing is ever
a Python object per particle and iteration is a plain loop over contiguous memory. The book's
doubly linked list of ``cParticle`` objects becomes index arithmetic. Vectors are stored as
structure-of-arrays (``(3, C)`` / ``(4, C)``, one contiguous row per component, which the update
kernel vectorises over); ``pos``, ``vel`` and ``color`` are their ``(C, 3)`` / ``(C, 4)`` views.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._kernels import proximity_kernel, stable_remove_kernel, steps_kernel
from .kinds import Kind, KindTable

__all__ = ["ParticlePool"]

F32 = NDArray[np.float32]


class ParticlePool:
    """At most ``capacity`` particles: ``pos, vel (C, 3)``, ``color (C, 4)`` RGBA 0..1 (views of the
    SoA storage ``_pos, _vel (3, C)``, ``_color (4, C)``: write into them, don't rebind them),
    ``size, life (C,)`` float32 (``life`` 0 = immortal), ``age (C,)`` float64 (a float32 sum of
    steps would drift: 100 steps of 10 ms add up to 0.9999993 s), ``kind (C,)`` int32.

    ``add`` never grows the pool: particles beyond the capacity are refused (and counted in
    ``dropped``), so the count can never exceed it. ``stable`` keeps the survivors in creation
    order when particles expire (the book's linked list; a pass that moves every survivor after
    the first hole); by default the last particle fills each hole instead, which touches
    only the holes (the order is then not kept, the result is still deterministic).
    """

    def __init__(self, capacity: int, kinds: KindTable | list[Kind] | None = None, *, stable: bool = False) -> None:
        if capacity < 1:
            raise ValueError(f"pool capacity must be >= 1, got {capacity}")
        self.stable = bool(stable)
        self.capacity = int(capacity)
        self.kinds = kinds if isinstance(kinds, KindTable) else KindTable(list(kinds or []))
        c = self.capacity
        # SoA storage; the public (C, 3) / (C, 4) arrays are transposed views of it
        self._pos = np.zeros((3, c), np.float32)
        self._vel = np.zeros((3, c), np.float32)
        self._color = np.ones((4, c), np.float32)
        self.pos = self._pos.T
        self.vel = self._vel.T
        self.color = self._color.T
        self.size = np.ones(c, np.float32)
        self.age = np.zeros(c, np.float64)
        self.life = np.zeros(c, np.float32)
        self.kind = np.zeros(c, np.int32)
        self._dead = np.empty(c, np.int32)     # the update kernel lists the expired here
        self.count = 0
        self.dropped = 0

    def __len__(self) -> int:
        return self.count

    @property
    def free(self) -> int:
        return self.capacity - self.count

    def add(
        self, kind: int | ArrayLike, pos: ArrayLike, *, vel: ArrayLike = (0.0, 0.0, 0.0), size: float | ArrayLike = 1.0,
        color: ArrayLike = (1.0, 1.0, 1.0, 1.0), life: float | ArrayLike = 0.0,
    ) -> slice:
        """Append particles (``pos`` ``(3,)`` or ``(N, 3)``; the other values broadcast), life in
        seconds (0 = immortal). Returns the slice of rows they went to (shorter when the pool is full)."""
        p = np.asarray(pos, np.float32).reshape(-1, 3)
        n = min(len(p), self.free)
        self.dropped += len(p) - n
        s = slice(self.count, self.count + n)
        if n == 0:
            return s
        k = np.asarray(kind)
        if k.size and (k.min() < 0 or k.max() >= max(len(self.kinds), 1)):
            raise ValueError(f"particle type {k.max() if k.max() >= len(self.kinds) else k.min()} is not defined (pool has {len(self.kinds)})")
        self.pos[s] = p[:n]
        self.vel[s] = _rows(vel, len(p), 3)[:n]
        self.color[s] = _rows(color, len(p), 4)[:n]
        self.size[s] = np.broadcast_to(np.asarray(size, np.float32), (len(p),))[:n]
        self.life[s] = np.broadcast_to(np.asarray(life, np.float32), (len(p),))[:n]
        self.kind[s] = np.broadcast_to(k.astype(np.int32), (len(p),))[:n]
        self.age[s] = 0.0
        self.count += n
        return s

    def clear(self) -> None:
        """Remove every particle (the book's ``ClearAll``)."""
        self.count = 0

    def step(self, dt: float, steps: int = 1) -> int:
        """Advance every particle by ``dt`` seconds, ``steps`` times (forces, drag, ground, life,
        ramps, removal); returns how many were removed."""
        before = self.count
        self.count = int(steps_kernel(
            int(steps), self.stable, self._pos, self._vel, self._color, self.size, self.age, self.life, self.kind,
            self.count, float(dt), self.kinds.step_params(float(dt)), self._dead,
        ))
        return before - self.count

    def remove(self, mask: ArrayLike) -> int:
        """Remove the live particles where ``mask`` (``(count,)`` bool) is True; returns how many."""
        m = np.asarray(mask, np.bool_)
        if m.shape != (self.count,):
            raise ValueError(f"mask must have shape ({self.count},), got {m.shape}")
        before = self.count
        gone = np.flatnonzero(m).astype(np.int32)
        self.count = int(stable_remove_kernel(gone, len(gone), self._pos, self._vel, self._color, self.size, self.age, self.life, self.kind, self.count))
        return before - self.count

    def switch_near(self, point: ArrayLike, radius: float, away: int, near: int) -> int:
        """Particles of type ``away``/``near`` become ``near`` within xz ``radius`` of ``point``,
        ``away`` outside (the book's ``HandleDucking``); returns how many are near."""
        pt = np.asarray(point, np.float64).reshape(3)
        return int(proximity_kernel(self._pos, self.kind, self.count, pt, float(radius) ** 2, int(away), int(near)))

    # -- views of the live particles ----------------------------------------------------
    def live(self, name: str) -> NDArray:
        """The first ``count`` rows of column ``name`` (a view)."""
        return getattr(self, name)[: self.count]

    def select(self, kind: int) -> NDArray[np.intp]:
        """Indices of the live particles of type ``kind``."""
        return np.flatnonzero(self.kind[: self.count] == kind)


def _rows(v: ArrayLike, n: int, width: int) -> F32:
    a = np.asarray(v, np.float32)
    if a.ndim == 1:
        a = a.reshape(1, width)
    return np.broadcast_to(a, (n, width))
