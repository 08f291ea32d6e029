"""Rigid-body state as structure-of-arrays, batched over every body of every doll.

Row ``i`` of each array is body ``i``: centre of mass ``x``, orientation ``q`` (x, y, z, w; body to
world, as :mod:`kinema.math.quat`), world linear velocity ``v`` and angular velocity ``w``, inverse
mass (0 = static or kinematic), body-space principal inverse inertia, shape, restitution,
friction, and a ``group`` (doll id). Derived quantities -- world inverse inertia
``R · I⁻¹ · Rᵀ``, angular momentum, kinetic energy -- are computed from these.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import mat4, quat
from .shapes import DEFAULT_DENSITY, Shape

__all__ = ["Bodies"]

F64 = NDArray[np.float64]

_FIELDS = {
    "x": (3, np.float64), "q": (4, np.float64), "v": (3, np.float64), "w": (3, np.float64),
    "inv_mass": (0, np.float64), "inv_inertia": (3, np.float64), "shape": (0, np.int32),
    "dims": (3, np.float64), "bound": (0, np.float64), "material": (2, np.float64),
    "force": (3, np.float64), "torque": (3, np.float64), "group": (0, np.int32),
}


class Bodies:
    """All rigid bodies of a world (SoA). Use :meth:`add` to append; arrays may be edited in place."""

    x: F64
    q: F64
    v: F64
    w: F64
    inv_mass: F64
    inv_inertia: F64
    shape: NDArray[np.int32]
    dims: F64
    bound: F64
    material: F64
    force: F64
    torque: F64
    group: NDArray[np.int32]

    def __init__(self) -> None:
        for name, (k, dt) in _FIELDS.items():
            setattr(self, name, np.zeros((0, k) if k else (0,), dtype=dt))
        self.names: list[str] = []

    def __len__(self) -> int:
        return len(self.inv_mass)

    def add(
        self,
        shape: Shape,
        position: ArrayLike,
        orientation: ArrayLike | None = None,
        *,
        density: float = DEFAULT_DENSITY,
        mass: float | None = None,
        velocity: ArrayLike = (0.0, 0.0, 0.0),
        angular_velocity: ArrayLike = (0.0, 0.0, 0.0),
        restitution: float = 0.2,
        friction: float = 0.6,
        group: int = -1,
        static: bool = False,
        name: str = "",
    ) -> int:
        """Append one body; returns its index. ``mass`` overrides ``density`` (inertia scales with it)."""
        m, inertia = shape.mass_inertia(density)
        if mass is not None:
            if mass <= 0:
                raise InputError(f"body mass must be positive, got {mass}")
            inertia = inertia * (mass / m)
            m = float(mass)
        q = quat.identity() if orientation is None else quat.normalize(orientation)
        row = {
            "x": np.asarray(position, np.float64).reshape(3), "q": q, "v": np.asarray(velocity, np.float64).reshape(3),
            "w": np.asarray(angular_velocity, np.float64).reshape(3),
            "inv_mass": 0.0 if static else 1.0 / m,
            "inv_inertia": np.zeros(3) if static else 1.0 / inertia,
            "shape": shape.kind, "dims": np.asarray(shape.dims, np.float64), "bound": shape.bounding_radius,
            "material": np.array([restitution, friction], np.float64), "force": np.zeros(3), "torque": np.zeros(3),
            "group": group,
        }
        for name_, (k, dt) in _FIELDS.items():
            arr = getattr(self, name_)
            val = np.asarray(row[name_], dtype=dt).reshape((1, k) if k else (1,))
            setattr(self, name_, np.concatenate([arr, val]))
        self.names.append(name)
        return len(self) - 1

    # -- derived quantities -------------------------------------------------------------------
    @property
    def mass(self) -> F64:
        return np.divide(1.0, self.inv_mass, out=np.full(len(self), np.inf), where=self.inv_mass > 0)

    def rotation(self) -> F64:
        """Column-vector rotation matrices ``R`` (N, 3, 3): world = ``R @ body``."""
        return np.swapaxes(mat4.rotation_quaternion(self.q)[:, :3, :3], -1, -2)

    def world_inverse_inertia(self) -> F64:
        """``R · diag(I⁻¹) · Rᵀ`` per body (N, 3, 3) -- the book rotates the other way (spec §0.5)."""
        r = self.rotation()
        return r @ (self.inv_inertia[:, :, None] * np.swapaxes(r, -1, -2))

    def world_inertia(self) -> F64:
        r = self.rotation()
        inertia = np.divide(1.0, self.inv_inertia, out=np.zeros_like(self.inv_inertia), where=self.inv_inertia > 0)
        return r @ (inertia[:, :, None] * np.swapaxes(r, -1, -2))

    def angular_momentum(self) -> F64:
        """World angular momentum about each body's centre, ``I_w ω`` (N, 3)."""
        return np.einsum("nij,nj->ni", self.world_inertia(), self.w)

    def kinetic_energy(self) -> F64:
        """``½ m v² + ½ ω · I_w ω`` per body (static bodies count 0)."""
        lin = np.where(self.inv_mass > 0, 0.5 * np.sum(self.v**2, axis=1) * np.where(self.inv_mass > 0, self.mass, 0.0), 0.0)
        rot = 0.5 * np.sum(self.w * self.angular_momentum(), axis=1)
        return lin + rot

    def matrices(self) -> F64:
        """Row-vector world matrices (N, 4, 4) of the bodies (rotation then translation)."""
        m = mat4.rotation_quaternion(self.q)
        m[:, 3, :3] = self.x
        return m

    def point_velocity(self, i: int, point: ArrayLike) -> F64:
        """Velocity of world point ``point`` moving with body ``i``: ``v + ω × (p - x)``."""
        return self.v[i] + np.cross(self.w[i], np.asarray(point, float) - self.x[i])

    def state(self) -> F64:
        """Positions, orientations and velocities packed (N, 13), for comparisons and snapshots."""
        return np.concatenate([self.x, self.q, self.v, self.w], axis=1)
