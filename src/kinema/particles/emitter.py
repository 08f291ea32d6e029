"""Emitters: where, how many and how particles are born.

An :class:`Emitter` has a :class:`Shape` (point, sphere, box or the surface of a mesh) in its own
space, placed in the world by ``world`` (a row-vector 4x4 -- set it every frame from a scene
frame's combined matrix to attach the emitter to it, e.g. the chopper's rotor), a steady
``rate`` per second plus ``bursts`` at given times, initial velocity along ``direction`` with a
cone ``spread`` and a speed range, ranges of life and size, and several particle types chosen by
weight. Fractional particles carry over between steps, so the count over any span is the rate
times the span to within one particle. Every random draw comes from the emitter's own
``numpy.random.Generator``: the same seed gives the same particles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .pool import ParticlePool

__all__ = ["Shape", "PointShape", "SphereShape", "BoxShape", "RingShape", "MeshSurfaceShape", "Emitter", "cone"]

F64 = NDArray[np.float64]


class Shape:
    """Samples ``n`` points (emitter space) and, for surfaces, the outward normals there."""

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        raise NotImplementedError


@dataclass
class PointShape(Shape):
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        return np.tile(np.asarray(self.point, np.float64), (n, 1)), None


@dataclass
class SphereShape(Shape):
    """Uniform in the ball of ``radius`` (``surface``: on the sphere), centred at ``center``."""

    radius: float = 1.0
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    surface: bool = False

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        d = rng.standard_normal((n, 3))
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        r = self.radius if self.surface else self.radius * rng.random(n)[:, None] ** (1 / 3)
        return np.asarray(self.center) + d * r, d


@dataclass
class BoxShape(Shape):
    """Uniform in the box ``center ± half``."""

    half: tuple[float, float, float] = (1.0, 1.0, 1.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        return np.asarray(self.center) + (rng.random((n, 3)) * 2 - 1) * np.asarray(self.half), None


@dataclass
class RingShape(Shape):
    """Uniform on the circle of ``radius`` in the xz plane around ``center``; the normals point
    outward in that plane (with ``direction=None`` particles fly out radially: rotor wash)."""

    radius: float = 1.0
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        a = rng.random(n) * 2 * math.pi
        d = np.stack([np.cos(a), np.zeros(n), np.sin(a)], axis=1)
        return np.asarray(self.center) + d * self.radius, d


@dataclass
class MeshSurfaceShape(Shape):
    """Uniform over the area of triangles ``vertices[triangles]`` (``(V, 3)``, ``(T, 3)`` int)."""

    vertices: F64
    triangles: NDArray[np.integer]

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, np.float64)
        t = np.asarray(self.triangles, np.int64).reshape(-1, 3)
        if len(t) == 0 or t.min() < 0 or t.max() >= len(v):
            raise ValueError(f"mesh surface: triangle indices must lie in 0..{len(v) - 1} (got {len(t)} triangles)")
        self._a, self._b, self._c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
        cr = np.cross(self._b - self._a, self._c - self._a)
        area = np.linalg.norm(cr, axis=1) / 2
        if not area.sum() > 0:
            raise ValueError("mesh surface has no area")
        self._cdf = np.cumsum(area) / area.sum()
        self._normal = cr / np.maximum(2 * area, 1e-300)[:, None]

    def sample(self, rng: np.random.Generator, n: int) -> tuple[F64, F64 | None]:
        tri = np.minimum(np.searchsorted(self._cdf, rng.random(n), side="right"), len(self._cdf) - 1)
        u, v = rng.random(n), rng.random(n)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        p = self._a[tri] + u[:, None] * (self._b[tri] - self._a[tri]) + v[:, None] * (self._c[tri] - self._a[tri])
        return p, self._normal[tri]


@dataclass
class Emitter:
    """Births particles into a pool; call :meth:`update` once per simulation step.

    ``kinds`` are type indices of the pool with their ``weights`` (uniform when omitted);
    ``direction`` is emitter-space (``None``: the shape's normal, or random for solid shapes);
    ``spread`` the cone half-angle in radians; ``speed``, ``life`` (s) and ``size`` are (lo, hi)
    ranges drawn uniformly; ``bursts`` are (time s, count) pairs fired when the clock passes them.
    """

    kinds: Sequence[int]
    rate: float = 10.0
    shape: Shape = field(default_factory=PointShape)
    weights: Sequence[float] | None = None
    direction: tuple[float, float, float] | None = (0.0, 1.0, 0.0)
    spread: float = 0.0
    speed: tuple[float, float] = (1.0, 1.0)
    life: tuple[float, float] = (1.0, 1.0)
    size: tuple[float, float] = (1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bursts: Sequence[tuple[float, int]] = ()
    world: F64 = field(default_factory=lambda: np.eye(4))
    seed: int = 0
    enabled: bool = True

    def __post_init__(self) -> None:
        if self.rate < 0:
            raise ValueError(f"emitter rate must be >= 0, got {self.rate}")
        if not len(self.kinds):
            raise ValueError("an emitter needs at least one particle type")
        w = np.ones(len(self.kinds)) if self.weights is None else np.asarray(self.weights, np.float64)
        if w.shape != (len(self.kinds),) or (w < 0).any() or not w.sum() > 0:
            raise ValueError(f"emitter weights must be {len(self.kinds)} non-negative numbers, not all 0")
        self._p = w / w.sum()
        self.rng = np.random.default_rng(self.seed)
        self.time = 0.0
        self._carry = 0.0
        self.emitted = 0
        self._bursts = sorted((float(t), int(c)) for t, c in self.bursts)

    def attach(self, world: ArrayLike) -> None:
        """Place the emitter with a frame's world matrix (row-vector 4x4), e.g. every frame."""
        self.world = np.asarray(world, np.float64)

    def due(self, dt: float) -> int:
        """How many particles the next ``dt`` seconds bring (rate with carry-over, plus bursts);
        advances the emitter's clock."""
        t1 = self.time + dt
        self.time = t1
        n = 0
        if self.enabled:
            self._carry += self.rate * dt
            n = int(math.floor(self._carry + 1e-9))
            self._carry -= n
        while self._bursts and self._bursts[0][0] < t1:  # bursts fire once, when the clock passes them
            n += self._bursts.pop(0)[1]
        return n

    def update(self, pool: ParticlePool, dt: float) -> int:
        """Emit what the next ``dt`` seconds bring into ``pool``; returns how many were added."""
        n = self.due(dt)
        return self.emit(pool, n) if n else 0

    def emit(self, pool: ParticlePool, n: int) -> int:
        """Emit ``n`` particles now (bursts by hand); returns how many the pool took."""
        rng = self.rng
        local, normal = self.shape.sample(rng, n)
        dirs = self._directions(rng, n, normal)
        speed = rng.uniform(*self.speed, n)
        m = self.world
        pos = local @ m[:3, :3] + m[3, :3]
        vel = (dirs * speed[:, None]) @ m[:3, :3]
        kinds = np.asarray(self.kinds, np.int32)[rng.choice(len(self.kinds), n, p=self._p)] if len(self.kinds) > 1 else np.full(n, self.kinds[0], np.int32)
        s = pool.add(kinds, pos, vel=vel, size=rng.uniform(*self.size, n), color=self.color, life=rng.uniform(*self.life, n))
        added = s.stop - s.start
        self.emitted += added
        return added

    def _directions(self, rng: np.random.Generator, n: int, normal: F64 | None) -> F64:
        if self.direction is None:
            if normal is not None:
                axis = normal
            else:
                axis = rng.standard_normal((n, 3))
                axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-300)
                return axis
        else:
            d = np.asarray(self.direction, np.float64)
            ln = np.linalg.norm(d)
            if ln == 0:
                return np.zeros((n, 3))
            axis = np.tile(d / ln, (n, 1))
        if self.spread <= 0:
            return axis
        return cone(rng, axis, self.spread)


def cone(rng: np.random.Generator, axis: F64, half_angle: float) -> F64:
    """Unit vectors uniform over the spherical cap of ``half_angle`` around each row of ``axis``."""
    n = len(axis)
    cos_t = 1 - rng.random(n) * (1 - math.cos(half_angle))
    sin_t = np.sqrt(np.maximum(0.0, 1 - cos_t**2))
    phi = rng.random(n) * 2 * math.pi
    # An orthonormal basis (t, b) perpendicular to each axis.
    helper = np.where(np.abs(axis[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t = np.cross(axis, helper)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(axis, t)
    return axis * cos_t[:, None] + (t * np.cos(phi)[:, None] + b * np.sin(phi)[:, None]) * sin_t[:, None]
