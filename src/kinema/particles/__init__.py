"""Particles (chapter 12): a structure-of-arrays pool, numba update kernels, emitters and the
book's "intelligent" behaviours, drawn through :class:`kinema.scene.ParticleBatch`.

>>> import numpy as np
>>> from kinema.particles import Emitter, Kind, ParticleSystem, SphereShape
>>> ps = ParticleSystem(1000, [Kind("spark", accel=(0, -9.8, 0), ground=0.0, restitution=0.5)])
>>> ps.emitters.append(Emitter([0], rate=100, shape=SphereShape(0.1, (0, 1, 0)), life=(2, 2), seed=1))
>>> ps.advance(1.0)
60
>>> ps.pool.count
100
"""

from . import book
from .emitter import BoxShape, Emitter, MeshSurfaceShape, PointShape, RingShape, Shape, SphereShape
from .kinds import Kind, KindTable
from .pool import ParticlePool
from .system import Look, ParticleSystem, Proximity

__all__ = [
    "BoxShape", "Emitter", "Kind", "KindTable", "Look", "MeshSurfaceShape", "ParticlePool", "ParticleSystem",
    "PointShape", "Proximity", "RingShape", "Shape", "SphereShape", "book",
]
