"""Collision shapes and their mass properties from dimensions and density.

Each shape is centred on its body's centre of mass with its principal axes along the body axes,
so the inertia tensor is diagonal in body space. Units: metres, kilograms (density in kg/m³,
default 1000, water). The book's box inertia omits the 1/12 factor (spec ch07 §1.4);
:func:`book_box_inertia` gives it for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "BOX", "SPHERE", "CAPSULE", "SHAPE_NAMES", "Shape", "box", "sphere", "capsule",
    "box_mass_inertia", "sphere_mass_inertia", "capsule_mass_inertia", "book_box_inertia",
    "DEFAULT_DENSITY",
]

BOX, SPHERE, CAPSULE = 0, 1, 2
SHAPE_NAMES = {BOX: "box", SPHERE: "sphere", CAPSULE: "capsule"}
DEFAULT_DENSITY = 1000.0

F64 = NDArray[np.float64]


def box_mass_inertia(size: ArrayLike, density: float = DEFAULT_DENSITY) -> tuple[float, F64]:
    """Mass and principal inertia ``(Ixx, Iyy, Izz)`` of a solid box of full ``size = (sx, sy, sz)``.

    ``I_xx = m (sy² + sz²) / 12`` and so on.
    """
    s = np.asarray(size, dtype=np.float64).reshape(3)
    if np.any(s <= 0):
        raise InputError(f"box size must be positive, got {s.tolist()}")
    m = float(density * s[0] * s[1] * s[2])
    sq = s * s
    return m, m / 12.0 * np.array([sq[1] + sq[2], sq[0] + sq[2], sq[0] + sq[1]])


def book_box_inertia(size: ArrayLike, mass: float | None = None) -> F64:
    """The book's box inertia ``m (sy² + sz²)`` etc. (12× too large); mass defaults to the volume."""
    s = np.asarray(size, dtype=np.float64).reshape(3)
    m = float(s.prod()) if mass is None else float(mass)
    sq = s * s
    return m * np.array([sq[1] + sq[2], sq[0] + sq[2], sq[0] + sq[1]])


def sphere_mass_inertia(radius: float, density: float = DEFAULT_DENSITY) -> tuple[float, F64]:
    """Solid sphere: ``m = 4/3 π r³ ρ``, ``I = 2/5 m r²`` about every axis."""
    if radius <= 0:
        raise InputError(f"sphere radius must be positive, got {radius}")
    m = density * 4.0 / 3.0 * math.pi * radius**3
    return m, np.full(3, 0.4 * m * radius * radius)


def capsule_mass_inertia(radius: float, half_length: float, density: float = DEFAULT_DENSITY) -> tuple[float, F64]:
    """Solid capsule along Y: a cylinder of length ``2·half_length`` capped by two hemispheres.

    Cylinder ``m_c = π r² L ρ``; hemispheres ``m_h = 2/3 π r³ ρ`` each, whose centres of mass sit
    ``3r/8`` beyond the cylinder ends (parallel-axis theorem for the transverse axes).
    """
    if radius <= 0 or half_length < 0:
        raise InputError(f"capsule needs radius > 0 and half_length >= 0, got {radius}, {half_length}")
    r, L = float(radius), 2.0 * float(half_length)
    mc = math.pi * r * r * L * density
    mh = 2.0 / 3.0 * math.pi * r**3 * density
    iy = mc * r * r / 2.0 + 2.0 * mh * 2.0 * r * r / 5.0
    d = L / 2.0 + 3.0 * r / 8.0
    ih_own = mh * (83.0 / 320.0) * r * r  # a hemisphere about a transverse axis through its centre of mass
    ix = mc * (r * r / 4.0 + L * L / 12.0) + 2.0 * (ih_own + mh * d * d)
    return mc + 2.0 * mh, np.array([ix, iy, ix])


@dataclass(frozen=True)
class Shape:
    """A shape kind and its ``dims`` as the kernels read them (see :mod:`.narrowphase`)."""

    kind: int
    dims: tuple[float, float, float]

    @property
    def bounding_radius(self) -> float:
        if self.kind == BOX:
            return float(np.linalg.norm(self.dims))
        if self.kind == SPHERE:
            return float(self.dims[0])
        return float(self.dims[0] + self.dims[1])

    def mass_inertia(self, density: float = DEFAULT_DENSITY) -> tuple[float, F64]:
        if self.kind == BOX:
            return box_mass_inertia(2.0 * np.asarray(self.dims), density)
        if self.kind == SPHERE:
            return sphere_mass_inertia(self.dims[0], density)
        return capsule_mass_inertia(self.dims[0], self.dims[1], density)

    @property
    def name(self) -> str:
        return SHAPE_NAMES[self.kind]


def box(size: ArrayLike) -> Shape:
    """A box of full ``size = (sx, sy, sz)``."""
    s = np.asarray(size, dtype=np.float64).reshape(3)
    if np.any(s <= 0):
        raise InputError(f"box size must be positive, got {s.tolist()}")
    return Shape(BOX, tuple(float(v) for v in s / 2.0))


def sphere(radius: float) -> Shape:
    if radius <= 0:
        raise InputError(f"sphere radius must be positive, got {radius}")
    return Shape(SPHERE, (float(radius), 0.0, 0.0))


def capsule(radius: float, half_length: float) -> Shape:
    """A capsule whose segment runs from ``-half_length`` to ``+half_length`` along body Y."""
    if radius <= 0 or half_length < 0:
        raise InputError(f"capsule needs radius > 0 and half_length >= 0, got {radius}, {half_length}")
    return Shape(CAPSULE, (float(radius), float(half_length), 0.0))
