"""Root motion: a clip's travel (horizontal translation and yaw of its root joint) as a motion track.

A locomotion clip made in a motion editor moves its root joint; a game moves the *character* and
plays the clip in place. :func:`extract` samples the root over one cycle and splits its local
matrix ``L(t)`` into an in-place part and a motion ``M(t)`` (row-vector, ``L = L_in_place @ M``):
``M(t) = Ry(ψ(t)) · T(Δ(t))``, a yaw ``ψ`` about the up axis and a horizontal translation ``Δ``,
both zero at ``t = 0``, chosen so the in-place root keeps its ``t = 0`` horizontal position and
heading.

:class:`RootMotion` then gives the character's transform at any time: inside the first cycle
``M(t)``, after ``n`` whole cycles ``M(τ) @ M_loop^n`` (``τ = t - n·period``) -- loops accumulate
exactly, turning clips included -- and :meth:`RootMotion.delta` the motion between two times, for
characters driven frame by frame. :meth:`RootMotion.in_place` removes the motion from sampled
local poses. Everything is batched over characters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4
from .animator import SceneAnimator

__all__ = ["RootMotion", "extract", "motion_matrix"]

F64 = NDArray[np.float64]


def motion_matrix(yaw: ArrayLike, dx: ArrayLike, dz: ArrayLike) -> F64:
    """``Ry(yaw) · T(dx, 0, dz)`` as row-vector matrices ``(..., 4, 4)`` (+Y up, D3DX ``RotationY``)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    dx, dz = np.broadcast_arrays(np.asarray(dx, dtype=np.float64), np.asarray(dz, dtype=np.float64))
    m = mat4.rotation_y(np.broadcast_to(yaw, np.broadcast_shapes(yaw.shape, dx.shape)))
    m[..., 3, 0], m[..., 3, 2] = dx, dz
    return m


def _yaw_of(rot3: F64, forward: F64) -> F64:
    f = forward @ rot3  # (..., 3)
    # angle of the forward vector in the XZ plane, in RotationY's sense (x -> -z for positive yaw)
    return np.arctan2(-f[..., 2], f[..., 0]) - math.atan2(-forward[2], forward[0])


@dataclass(eq=False)
class RootMotion:
    """The motion track of one clip: ``times`` (s, one cycle), ``yaw`` and ``offset`` ``(T, 2)`` (x, z)
    of ``M(t)``, and ``period`` (s). ``joint`` is the root joint it was taken from."""

    joint: int
    period: float
    times: F64
    yaw: F64
    offset: F64
    root_start: F64  # the root's local translation at t = 0
    yaw_start: float

    @property
    def loop(self) -> F64:
        """``M(period)``: one whole cycle's motion."""
        return motion_matrix(self.yaw[-1], self.offset[-1, 0], self.offset[-1, 1])

    def within(self, tau: ArrayLike) -> F64:
        """``M(τ)`` for ``0 <= τ <= period`` (linear in the sampled track; yaw unwrapped)."""
        tau = np.asarray(tau, dtype=np.float64)
        yaw = np.interp(tau, self.times, self.yaw)
        dx = np.interp(tau, self.times, self.offset[:, 0])
        dz = np.interp(tau, self.times, self.offset[:, 1])
        return motion_matrix(yaw, dx, dz)

    def at(self, t: ArrayLike) -> F64:
        """The accumulated motion at time ``t`` (any ``t >= 0``; negative ``t`` runs the loops backward)."""
        t = np.asarray(t, dtype=np.float64)
        n = np.floor(t / self.period)
        tau = t - n * self.period
        return self.within(tau) @ _power(self.loop, n)

    def delta(self, t0: ArrayLike, t1: ArrayLike) -> F64:
        """``D`` with ``at(t1) == D @ at(t0)``: the motion from ``t0`` to ``t1`` in the frame at ``t0``."""
        return self.at(t1) @ np.linalg.inv(self.at(t0))

    def velocity(self) -> float:
        """Average horizontal speed over one cycle (m/s)."""
        return float(np.hypot(*self.offset[-1]) / self.period)

    def in_place(self, local: F64, t: ArrayLike) -> F64:
        """Root locals with the motion removed: ``L @ M(τ)⁻¹`` (``local (..., F, 4, 4)`` sampled at ``t``)."""
        t = np.asarray(t, dtype=np.float64)
        tau = t - np.floor(t / self.period) * self.period
        out = np.array(local, dtype=np.float64)
        out[..., self.joint, :, :] = out[..., self.joint, :, :] @ np.linalg.inv(self.within(tau))
        return out


def _power(m: F64, n: F64) -> F64:
    """``m^n`` for planar motions, batched over integer ``n`` (negative: inverse)."""
    n = np.asarray(n, dtype=np.float64)
    out = np.broadcast_to(np.eye(4), n.shape + (4, 4)).copy()
    base = np.broadcast_to(m, n.shape + (4, 4)).copy()
    neg = n < 0
    if np.any(neg):
        base[neg] = np.linalg.inv(base[neg])
    k = np.abs(n).astype(np.int64)
    while np.any(k > 0):
        odd = (k & 1) == 1
        out[odd] = out[odd] @ base[odd]
        base = base @ base
        k >>= 1
    return out


def extract(
    animator: SceneAnimator,
    set_name: str,
    *,
    joint: str | int = "Hips",
    samples: int = 241,
    forward: ArrayLike = (0.0, 0.0, -1.0),
    yaw: bool = True,
) -> RootMotion:
    """Sample ``set_name``'s root ``joint`` over one cycle into a :class:`RootMotion`.

    ``forward`` is the root's facing axis in its local frame (the built-in character and tiny.x
    face -Z); with ``yaw=False`` only translation is extracted. The root's parent frames must be
    unanimated (the usual case: the root joint or a child of a static frame).
    """
    clip = animator.clip(set_name)
    if clip is None:
        raise KeyError(f"no animation set {set_name!r}")
    j = animator.skeleton.index(joint) if isinstance(joint, str) else int(joint)
    period = clip.duration
    times = np.linspace(0.0, period, samples)
    # Sample at the cycle's end without wrapping to 0: clamp instead of loop.
    local = animator.evaluate(times, set_name, loop=False).local[:, j]
    pos = local[:, 3, :3]
    fwd = np.asarray(forward, dtype=np.float64)
    if yaw:
        psi = np.unwrap(_yaw_of(local[:, :3, :3], fwd))
        psi = psi - psi[0]
    else:
        psi = np.zeros(samples)
    # Δ(t) so that  p(t) = p_in_place @ Ry(ψ) + Δ  with the in-place horizontal position p(0).
    p0 = pos[0].copy()
    p0[1] = 0.0
    rot_p0 = (p0[None, :] @ motion_matrix(psi, 0.0, 0.0)[:, :3, :3])[:, 0]
    delta = pos - rot_p0
    offset = np.stack([delta[:, 0], delta[:, 2]], axis=1)
    offset -= offset[0]
    return RootMotion(j, period, times, psi, offset, pos[0].copy(), float(_yaw_of(local[0, :3, :3], fwd)))
