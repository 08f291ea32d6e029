"""Particle types: how each kind of particle moves and changes, as small per-type arrays.

The book gives each particle a ``m_Type`` (smoke, tree, person...) that picks its texture and,
in the demo, its behaviour. Here a type also carries its motion parameters -- acceleration
(gravity, buoyancy, wind), drag, a ground to land on -- and an optional colour/size ramp over
the particle's life. The kernels read them by index, so a pool of a million particles of a few
types needs no per-particle parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Kind", "KindTable"]

NO_GROUND = -np.inf


@dataclass
class Kind:
    """One particle type. Units are seconds throughout (the book's force variant works per
    millisecond: :func:`kinema.particles.book.accel_from_book` converts).

    ``accel`` world-space acceleration (units/s²); ``drag`` 1/s (``v *= 1 − drag·dt``);
    ``ground`` the height particles land on (``None``: fall forever), ``restitution`` the bounce
    factor, ``friction`` the tangential speed lost on each bounce; ``color_ramp`` / ``size_ramp``
    (start, end) over the life, linear in ``age / life`` (immortal particles keep theirs).
    """

    name: str
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag: float = 0.0
    ground: float | None = None
    restitution: float = 0.0
    friction: float = 0.0
    color_ramp: tuple[tuple[float, float, float, float], tuple[float, float, float, float]] | None = None
    size_ramp: tuple[float, float] | None = None


@dataclass
class KindTable:
    """The types of a pool, with the per-type arrays the kernels read (rebuilt on change)."""

    kinds: list[Kind] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._arrays: tuple[NDArray, ...] | None = None
        self._params: tuple[float, tuple] | None = None
        names = [k.name for k in self.kinds]
        if len(set(names)) != len(names):
            raise ValueError(f"particle type names must be unique, got {names}")

    def add(self, kind: Kind) -> int:
        """Register ``kind``; returns its index (the particle's ``kind`` value)."""
        if any(k.name == kind.name for k in self.kinds):
            raise ValueError(f"particle type {kind.name!r} is defined twice")
        self.kinds.append(kind)
        self._arrays = None
        self._params = None
        return len(self.kinds) - 1

    def index(self, name: str) -> int:
        for i, k in enumerate(self.kinds):
            if k.name == name:
                return i
        raise KeyError(f"no particle type {name!r} (have {[k.name for k in self.kinds]})")

    def __len__(self) -> int:
        return len(self.kinds)

    def arrays(self) -> tuple[NDArray, ...]:
        """``accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1``."""
        if self._arrays is None:
            t = max(1, len(self.kinds))
            accel = np.zeros((t, 3), np.float32)
            drag = np.zeros(t, np.float32)
            ground = np.full(t, NO_GROUND, np.float32)
            rest = np.zeros(t, np.float32)
            fric = np.zeros(t, np.float32)
            curve = np.zeros(t, np.bool_)
            c0 = np.ones((t, 4), np.float32)
            c1 = np.ones((t, 4), np.float32)
            s0 = np.ones(t, np.float32)
            s1 = np.ones(t, np.float32)
            for i, k in enumerate(self.kinds):
                accel[i] = k.accel
                drag[i] = k.drag
                ground[i] = NO_GROUND if k.ground is None else k.ground
                rest[i] = k.restitution
                fric[i] = k.friction
                if k.color_ramp is not None or k.size_ramp is not None:
                    if k.color_ramp is None or k.size_ramp is None:
                        raise ValueError(f"particle type {k.name!r}: give both color_ramp and size_ramp (or neither)")
                    curve[i] = True
                    c0[i], c1[i] = _rgba(k.color_ramp[0]), _rgba(k.color_ramp[1])
                    s0[i], s1[i] = k.size_ramp
            self._arrays = (accel, drag, ground, rest, fric, curve, c0, c1, s0, s1)
        return self._arrays


    def step_params(self, dt: float) -> tuple[tuple[np.float32, ...], ...]:
        """The update kernel's per-type parameters for a step of ``dt`` seconds: 18 tuples of
        float32 scalars (one per type, padded to 1, 2, 4 or 8 types by repeating the last) --
        ``accel·dt`` x, y, z, ``max(0, 1 − drag·dt)``, ground, restitution, ``1 − friction``,
        ramp flag, colour start (4), colour end − start (4), size start, size end − start.
        Computed in float32 as the kernel would (cached per ``dt``)."""
        if self._params is not None and self._params[0] == dt:
            return self._params[1]
        accel, drag, ground, rest, fric, curve, c0, c1, s0, s1 = self.arrays()
        t = len(drag)
        width = next((w for w in (1, 2, 4, 8) if t <= w), t)
        h = np.float32(dt)
        cols = [accel[:, 0] * h, accel[:, 1] * h, accel[:, 2] * h, np.maximum(np.float32(0), np.float32(1) - drag * h),
                ground, rest, np.float32(1) - fric, curve.astype(np.float32), *c0.T, *(c1 - c0).T, s0, s1 - s0]
        params = tuple(tuple(np.float32(x) for x in np.concatenate([c, np.repeat(c[-1:], width - t)]).astype(np.float32)) for c in cols)
        self._params = (dt, params)
        return params


def _rgba(c: ArrayLike) -> NDArray[np.float32]:
    a = np.asarray(c, np.float32).ravel()
    if a.shape != (4,):
        raise ValueError(f"a colour is 4 floats RGBA, got {a.shape}")
    return a
