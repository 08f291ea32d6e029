"""Ball joints with swing/twist limits and soft drives, as rows of arrays the solver reads.

A joint ties body ``b`` (the child) to body ``a`` (the parent, or ``-1`` for a fixed point in the
world) at one point. Optional angular parts, all solved in the same XPBD pass as contacts:

- a **swing** limit: the child's twist axis stays within a cone of half-angle ``swing`` around
  the parent's (both set from one world axis at creation);
- a **twist** limit: rotation about that axis stays in ``[twist_min, twist_max]``;
- a **drive**: a soft spring (compliance in rad/(N·m)) pulling the child's orientation relative
  to the parent toward a target, e.g. the animated pose -- what the book's 5 % slerp stands in for.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import quat
from .bodies import Bodies
from .xpbd import (
    J_AXIS_A, J_AXIS_B, J_COLS, J_COMPLIANCE, J_DRIVE_COMPLIANCE, J_DRIVE_Q, J_LA, J_LB,
    J_LIMIT_COMPLIANCE, J_PERP_A, J_PERP_B, J_SWING, J_TWIST_MAX, J_TWIST_MIN,
)

__all__ = ["Joints"]


def _perpendicular(a: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = np.cross(a, helper)
    return p / np.linalg.norm(p)


class Joints:
    """All joints of a world: ``bodies (J, 2)`` int32 and ``params (J, 28)`` float64 (see ``xpbd.J_*``)."""

    def __init__(self) -> None:
        self.bodies = np.zeros((0, 2), np.int32)
        self.params = np.zeros((0, J_COLS), np.float64)

    def __len__(self) -> int:
        return len(self.bodies)

    def add_ball(
        self,
        bodies: Bodies,
        a: int,
        b: int,
        anchor: ArrayLike,
        *,
        compliance: float = 0.0,
        axis: ArrayLike | None = None,
        swing: float | None = None,
        twist: tuple[float, float] | None = None,
        limit_compliance: float = 0.0,
        drive_compliance: float | None = None,
    ) -> int:
        """Join ``b`` to ``a`` (``-1`` = world) at world point ``anchor`` in the bodies' current poses.

        ``axis`` (world, default: from ``a``'s centre to ``b``'s) is the twist axis the limits
        refer to; the current relative orientation is the rest pose (zero swing and twist) and the
        drive's initial target.
        """
        n = len(bodies)
        if not (-1 <= a < n) or not (0 <= b < n) or a == b:
            raise InputError(f"joint bodies ({a}, {b}) out of range for {n} bodies")
        p = np.asarray(anchor, np.float64).reshape(3)
        qa = quat.identity() if a < 0 else bodies.q[a]
        qb = bodies.q[b]
        row = np.zeros(J_COLS)
        row[J_LA:J_LA + 3] = p if a < 0 else quat.rotate(quat.conjugate(qa), p - bodies.x[a])
        row[J_LB:J_LB + 3] = quat.rotate(quat.conjugate(qb), p - bodies.x[b])
        row[J_COMPLIANCE] = compliance
        if axis is None:
            base = p if a < 0 else bodies.x[a]
            axis = bodies.x[b] - base
            if np.linalg.norm(axis) < 1e-12:
                axis = np.array([0.0, 1.0, 0.0])
        ax = np.asarray(axis, np.float64).reshape(3)
        ax = ax / np.linalg.norm(ax)
        perp = _perpendicular(ax)
        row[J_AXIS_A:J_AXIS_A + 3] = quat.rotate(quat.conjugate(qa), ax)
        row[J_AXIS_B:J_AXIS_B + 3] = quat.rotate(quat.conjugate(qb), ax)
        row[J_PERP_A:J_PERP_A + 3] = quat.rotate(quat.conjugate(qa), perp)
        row[J_PERP_B:J_PERP_B + 3] = quat.rotate(quat.conjugate(qb), perp)
        row[J_SWING] = math.pi if swing is None else float(swing)
        tmin, tmax = (-math.pi, math.pi) if twist is None else (float(twist[0]), float(twist[1]))
        if tmin > tmax:
            raise InputError(f"twist limits must have min <= max, got {twist}")
        row[J_TWIST_MIN], row[J_TWIST_MAX] = tmin, tmax
        row[J_LIMIT_COMPLIANCE] = limit_compliance
        row[J_DRIVE_Q:J_DRIVE_Q + 4] = quat.multiply(quat.conjugate(qa), qb)
        row[J_DRIVE_COMPLIANCE] = -1.0 if drive_compliance is None else float(drive_compliance)
        self.bodies = np.concatenate([self.bodies, np.array([[a, b]], np.int32)])
        self.params = np.concatenate([self.params, row[None]])
        return len(self) - 1

    # -- queries and drive targets -------------------------------------------------------------
    def anchors(self, bodies: Bodies) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World positions of both anchors of every joint, ``(J, 3)`` each."""
        a, b = self.bodies[:, 0], self.bodies[:, 1]
        la, lb = self.params[:, J_LA:J_LA + 3], self.params[:, J_LB:J_LB + 3]
        pa = np.where((a >= 0)[:, None], bodies.x[a] + quat.rotate(bodies.q[a], la), la)
        pb = bodies.x[b] + quat.rotate(bodies.q[b], lb)
        return pa, pb

    def gaps(self, bodies: Bodies) -> NDArray[np.float64]:
        """Distance between each joint's two anchors (0 for a joint that holds)."""
        pa, pb = self.anchors(bodies)
        return np.linalg.norm(pa - pb, axis=1)

    def relative_orientation(self, bodies: Bodies) -> NDArray[np.float64]:
        """Current orientation of each child relative to its parent, ``qa⁻¹ qb`` (J, 4)."""
        a, b = self.bodies[:, 0], self.bodies[:, 1]
        qa = np.where((a >= 0)[:, None], bodies.q[a], quat.identity())
        return quat.multiply(quat.conjugate(qa), bodies.q[b])

    def set_drive_targets(self, targets: ArrayLike, joints: ArrayLike | None = None) -> None:
        """Target orientations of the children relative to their parents ((J, 4), e.g. an animated pose)."""
        idx = np.arange(len(self)) if joints is None else np.asarray(joints, np.intp)
        self.params[idx, J_DRIVE_Q:J_DRIVE_Q + 4] = quat.normalize(np.asarray(targets, np.float64).reshape(-1, 4))

    def set_drive_compliance(self, compliance: float | ArrayLike | None, joints: ArrayLike | None = None) -> None:
        """Drive compliance in rad/(N·m) (0 = rigid, larger = softer); ``None`` switches the drives off."""
        idx = np.arange(len(self)) if joints is None else np.asarray(joints, np.intp)
        self.params[idx, J_DRIVE_COMPLIANCE] = -1.0 if compliance is None else compliance

    def pair_keys(self, n_bodies: int) -> NDArray[np.int64]:
        """Jointed body pairs as sorted keys ``min * n_bodies + max`` (the broad phase skips them)."""
        ab = self.bodies[(self.bodies[:, 0] >= 0)].astype(np.int64)
        lo, hi = ab.min(axis=1), ab.max(axis=1)
        return np.unique(lo * n_bodies + hi)
