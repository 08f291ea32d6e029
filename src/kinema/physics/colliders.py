"""Static collision geometry: half-space planes, spheres and oriented boxes (arrays).

The book's collision set (spec ch07 §2) has spheres and planes; kinema adds boxes and a material
(restitution, friction) per object. Planes are one-sided: ``n · p + d >= 0`` is outside.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import quat

__all__ = ["Colliders"]


class Colliders:
    """``planes (P, 4)`` as ``(n, d)``, ``spheres (S, 4)`` as ``(centre, r)``, ``boxes (B, 10)`` as
    ``(centre, quaternion, half extents)``; ``*_material`` rows are ``(restitution, friction)``."""

    def __init__(self) -> None:
        self.planes = np.zeros((0, 4))
        self.plane_material = np.zeros((0, 2))
        self.spheres = np.zeros((0, 4))
        self.sphere_material = np.zeros((0, 2))
        self.boxes = np.zeros((0, 10))
        self.box_material = np.zeros((0, 2))

    def add_plane(self, normal: ArrayLike = (0.0, 1.0, 0.0), offset: float = 0.0, *, restitution: float = 0.2, friction: float = 0.6) -> int:
        """The half-space ``n · p + offset >= 0`` (default: the ground ``y >= 0``)."""
        n = np.asarray(normal, np.float64).reshape(3)
        ln = np.linalg.norm(n)
        if ln == 0:
            raise InputError("plane normal must not be zero")
        self.planes = np.concatenate([self.planes, np.r_[n / ln, offset / ln][None]])
        self.plane_material = np.concatenate([self.plane_material, [[restitution, friction]]])
        return len(self.planes) - 1

    def add_sphere(self, center: ArrayLike, radius: float, *, restitution: float = 0.2, friction: float = 0.6) -> int:
        if radius <= 0:
            raise InputError(f"sphere radius must be positive, got {radius}")
        self.spheres = np.concatenate([self.spheres, np.r_[np.asarray(center, np.float64).reshape(3), radius][None]])
        self.sphere_material = np.concatenate([self.sphere_material, [[restitution, friction]]])
        return len(self.spheres) - 1

    def add_box(self, center: ArrayLike, size: ArrayLike, orientation: ArrayLike | None = None, *, restitution: float = 0.2, friction: float = 0.6) -> int:
        """A box of full ``size`` at ``center`` turned by ``orientation`` (quaternion xyzw)."""
        s = np.asarray(size, np.float64).reshape(3)
        if np.any(s <= 0):
            raise InputError(f"box size must be positive, got {s.tolist()}")
        q = quat.identity() if orientation is None else quat.normalize(orientation)
        self.boxes = np.concatenate([self.boxes, np.r_[np.asarray(center, np.float64).reshape(3), q, s / 2][None]])
        self.box_material = np.concatenate([self.box_material, [[restitution, friction]]])
        return len(self.boxes) - 1

    def clear_spheres(self) -> None:
        self.spheres = np.zeros((0, 4))
        self.sphere_material = np.zeros((0, 2))

    def count(self) -> int:
        return len(self.planes) + len(self.spheres) + len(self.boxes)

    def plane_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of ``points (..., 3)`` to every plane ``(..., P)``."""
        p = np.asarray(points, np.float64)
        return p @ self.planes[:, :3].T + self.planes[:, 3]
