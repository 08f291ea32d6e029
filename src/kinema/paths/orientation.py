"""Facing the direction of travel (the book's TimedMovement / Route / Cinematic robots).

The book turns a mesh by "an angle computed from the movement vector" without giving the formula
(ch01-03 §2 item 42, §6 item 6). kinema's choice: a yaw about +Y, ``yaw = atan2(dir.x, dir.z)``
(left-handed, row vectors: ``rotation_y(yaw)`` turns +Z onto ``dir``'s horizontal part); when the
horizontal movement is (nearly) zero -- standing still, or moving straight up or down -- the
previous angle is kept.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4

__all__ = ["yaw_from_direction", "yaws_along", "forward_yaw", "facing_matrix", "Facing"]

F64 = NDArray[np.float64]

#: Horizontal movement shorter than this keeps the previous heading.
STILL = 1e-9


def yaw_from_direction(direction: ArrayLike, previous: ArrayLike = 0.0, eps: float = STILL) -> F64:
    """``atan2(x, z)`` of ``(..., 3)`` directions; ``previous`` where ``hypot(x, z) <= eps``."""
    d = np.asarray(direction, dtype=np.float64)
    x, z = d[..., 0], d[..., 2]
    moving = np.hypot(x, z) > eps
    return np.where(moving, np.arctan2(x, z), np.asarray(previous, dtype=np.float64))


def yaws_along(positions: ArrayLike, initial: float = 0.0, eps: float = STILL) -> F64:
    """The book's per-update headings for a sequence of ``(N, 3)`` positions: sample ``i`` faces
    ``p[i] - p[i-1]``; sample 0 and still samples keep the previous yaw (``initial`` at first)."""
    p = np.asarray(positions, dtype=np.float64)
    out = np.empty(len(p))
    yaw = float(initial)
    for i in range(len(p)):
        if i:
            yaw = float(yaw_from_direction(p[i] - p[i - 1], yaw, eps))
        out[i] = yaw
    return out


def forward_yaw(forward: ArrayLike) -> float:
    """Yaw of a model's forward axis (``(0,0,1)`` → 0, ``(1,0,0)`` → π/2)."""
    f = np.asarray(forward, dtype=np.float64)
    return math.atan2(float(f[0]), float(f[2]))


def facing_matrix(position: ArrayLike, yaw: ArrayLike, forward: ArrayLike = (0.0, 0.0, 1.0)) -> F64:
    """World matrix ``rotation_y(yaw - forward_yaw) @ translation(position)``: the model's
    ``forward`` axis turned to heading ``yaw``, then moved to ``position`` (vectorised)."""
    return mat4.rotation_y(np.asarray(yaw, dtype=np.float64) - forward_yaw(forward)) @ mat4.translation(position)


class Facing:
    """The book's stateful version: remember the last position, turn toward each new one."""

    def __init__(self, yaw: float = 0.0, eps: float = STILL) -> None:
        self.yaw = float(yaw)
        self.eps = eps
        self.position: F64 | None = None

    def update(self, position: ArrayLike) -> float:
        p = np.asarray(position, dtype=np.float64)
        if self.position is not None:
            self.yaw = float(yaw_from_direction(p - self.position, self.yaw, self.eps))
        self.position = p.copy()
        return self.yaw

    def reset(self, yaw: float = 0.0) -> None:
        self.yaw = float(yaw)
        self.position = None
