"""A particle system: one pool, its emitters and behaviours, stepped at a fixed rate, drawn as
:class:`~kinema.scene.ParticleBatch` es (one per type, each with its own image and blend mode).

Behaviours are the book's "intelligent" particles: rules run after the physics each step that
change a particle's type or velocity directly -- :class:`Proximity` is ``HandleDucking``
(bystanders duck while the helicopter is near); smoke that rises and fades is a type with an
upward acceleration and a colour ramp to transparent (see :class:`~kinema.particles.kinds.Kind`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import ParticleBatch
from ..timing import FixedStep
from .emitter import Emitter
from .kinds import Kind, KindTable
from .pool import ParticlePool

__all__ = ["Proximity", "Look", "ParticleSystem"]


@dataclass
class Proximity:
    """Type ``away`` ↔ ``near`` by xz distance to ``point`` (a callable of the time, or fixed)."""

    away: int
    near: int
    radius: float
    point: Callable[[float], ArrayLike] | ArrayLike = (0.0, 0.0, 0.0)

    def apply(self, pool: ParticlePool, t: float) -> None:
        p = self.point(t) if callable(self.point) else self.point
        pool.switch_near(p, self.radius, self.away, self.near)


@dataclass
class Look:
    """How one type is drawn: its RGBA ``image`` (``None``: a plain square), blend mode, the
    book's black colour key, soft-depth distance, billboard ``axis`` (``None``: facing the camera)."""

    image: NDArray[np.uint8] | None = None
    blend: str = "alpha"
    color_key: bool = False
    soft_depth: float = 0.0
    axis: tuple[float, float, float] | None = None


@dataclass
class ParticleSystem:
    """``capacity`` particles of ``kinds``, emitted by ``emitters``, stepped every ``dt`` seconds."""

    capacity: int
    kinds: Sequence[Kind] = ()
    dt: float = 1 / 60
    emitters: list[Emitter] = field(default_factory=list)
    behaviours: list[Proximity] = field(default_factory=list)
    looks: dict[int, Look] = field(default_factory=dict)
    stable: bool = False

    def __post_init__(self) -> None:
        self.table = KindTable(list(self.kinds))
        self.pool = ParticlePool(self.capacity, self.table, stable=self.stable)
        self.clock = FixedStep(self.dt, max_steps=1 << 30)
        self.time = 0.0

    def kind(self, name: str) -> int:
        return self.table.index(name)

    def step(self) -> None:
        """One fixed step: emit, move, age and remove, then the behaviours."""
        for e in self.emitters:
            e.update(self.pool, self.dt)
        self.pool.step(self.dt)
        self.time += self.dt
        self.apply_behaviours()

    def apply_behaviours(self) -> None:
        """Run the behaviours at the current time (each step does; call it once after setting up)."""
        for b in self.behaviours:
            b.apply(self.pool, self.time)

    def advance(self, elapsed: float) -> int:
        """Run the fixed steps ``elapsed`` seconds bring; returns how many ran."""
        n = self.clock.advance(elapsed)
        for _ in range(n):
            self.step()
        return n

    def advance_to(self, t: float) -> int:
        """Step until the simulation time reaches ``t`` (seconds); never steps backwards."""
        return self.advance(max(0.0, t - self.time - self.clock.accumulator))

    def batches(self, method: str = "instanced", order: Sequence[int] | None = None) -> list[ParticleBatch]:
        """One :class:`ParticleBatch` per type with live particles (in ``order``, default type order)."""
        pool = self.pool
        n = pool.count
        kinds = pool.kind[:n]
        out = []
        for k in (range(len(self.table)) if order is None else order):
            idx = np.flatnonzero(kinds == k)
            if not len(idx):
                continue
            look = self.looks.get(k, Look())
            out.append(ParticleBatch(
                positions=np.ascontiguousarray(pool.pos[idx]), sizes=pool.size[idx], colors=np.ascontiguousarray(pool.color[idx]), image=look.image,
                blend=look.blend, color_key=look.color_key, method=method, soft_depth=look.soft_depth, axis=look.axis,
            ))
        return out
