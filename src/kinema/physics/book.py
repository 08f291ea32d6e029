"""The book's rag doll solver (spec ch07 §1.6-1.13), kept for comparison -- bugs included.

What it reproduces, on the same bodies as kinema's doll:

- explicit Euler (position with the old velocity, orientation with the old ω);
- the box inertia without its 1/12 (``inertia_scale = 12``) and the world inverse inertia rotated
  the wrong way, ``Rᵀ I⁻¹ R`` instead of ``R I⁻¹ Rᵀ`` (§0.5, §5.1);
- forces rebuilt every substep: ``F = m g + c_lin v``, ``τ = c_ang ω`` (damping constants negative);
- each bone runs through the whole frame, parents first, in substeps of at most 10 ms with a
  remainder (§1.10): one-way coupling, frame-rate dependent;
- only the 8 corners hit static planes (``dist < 0``) and spheres (``|δ|² <= ρ²``); every hit
  pushes the centre out by its full depth and the impulses are averaged (§1.12);
- joints are exact position snaps of the child plus an angular "kick" ``L -= r × d`` (§1.13);
- the 5 % "resolution" slerp toward the rest pose relative to the parent (§1.9).

Written in physical conventions (world point ``R x + c``): the book's conjugated quaternion and
negated ω/L cancel out (§0.1-0.3), so the behaviour is the book's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4, quat
from .colliders import Colliders
from .ragdoll import RagdollTemplate, local_from_bodies

__all__ = ["BookRagdoll", "MAXIMUM_TIME_SLICE"]

F64 = NDArray[np.float64]
MAXIMUM_TIME_SLICE = 0.01
_CORNERS = np.array([[-1, 1, -1], [-1, 1, 1], [1, 1, 1], [1, 1, -1], [-1, -1, -1], [-1, -1, 1], [1, -1, 1], [1, -1, -1]], float)


def _rot(q: F64) -> F64:
    """Column-vector rotation matrix of quaternion ``q``."""
    return mat4.rotation_quaternion(q)[:3, :3].T


class BookRagdoll:
    """A template's boxes driven by the book's ``cRagdoll::Resolve`` (see the module docstring)."""

    def __init__(
        self,
        template: RagdollTemplate,
        model: ArrayLike | None = None,
        placement: ArrayLike | None = None,
        *,
        restitution: float = 0.4,
        resolution_rate: float = 0.05,
        inertia_scale: float = 12.0,
        backwards_inertia: bool = True,
        root_momentum: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        t = template
        self.template = t
        self.placement = np.eye(4) if placement is None else np.asarray(placement, np.float64)
        model = t.rest_model if model is None else np.asarray(model, np.float64)
        bw = t.body_world(model, self.placement)
        n = len(t)
        self.c = bw[:, 3, :3].copy()
        self.q = quat.from_matrix(bw)
        self.v = np.zeros((n, 3))
        self.L = np.zeros((n, 3))
        self.w = np.zeros((n, 3))
        self.half = np.array([s.dims for s in t.shapes], np.float64)
        if any(s.kind != 0 for s in t.shapes):
            raise ValueError("the book's solver handles boxes only")
        self.mass = t.masses.copy()
        size = 2 * self.half
        sq = size**2
        inertia = self.mass[:, None] * np.stack([sq[:, 1] + sq[:, 2], sq[:, 0] + sq[:, 2], sq[:, 0] + sq[:, 1]], axis=1) / 12.0
        self.inv_inertia = 1.0 / (inertia * inertia_scale)
        self.backwards = backwards_inertia
        self.e = restitution
        self.kr = resolution_rate
        self.parent = t.parent_body.copy()
        inv_off = mat4.inverse(t.offsets)
        self.joint = inv_off[:, 3, :3].copy()  # J: frame origin (the joint) in body coordinates
        self.poff = np.zeros((n, 3))
        self.q_rel = quat.identity(n)
        for i in range(n):
            p = self.parent[i]
            if p >= 0:
                p8 = _rot(self.q[i]) @ self.joint[i] + self.c[i]
                self.poff[i] = _rot(self.q[p]).T @ (p8 - self.c[p])
                self.q_rel[i] = quat.multiply(quat.conjugate(self.q[p]), self.q[i])
        self._last_model = model.copy()
        self.L[0] = np.asarray(root_momentum, np.float64)
        self._update_omega(0)

    def _inv_world(self, i: int) -> F64:
        r = _rot(self.q[i])
        d = np.diag(self.inv_inertia[i])
        return r.T @ d @ r if self.backwards else r @ d @ r.T

    def _update_omega(self, i: int) -> None:
        self.w[i] = self._inv_world(i) @ self.L[i]

    def resolve(self, elapsed: float, c_lin: float = -0.5, c_ang: float = -0.4,
                gravity: ArrayLike = (0.0, -9.8, 0.0), colliders: Colliders | None = None) -> None:
        """The book's ``Resolve``: every bone through the whole ``elapsed``, parents first."""
        g = np.asarray(gravity, np.float64)
        for i in range(len(self.mass)):
            t = float(elapsed)
            while t > 0:
                h = min(t, MAXIMUM_TIME_SLICE)
                m = self.mass[i]
                force = m * g + c_lin * self.v[i]
                torque = c_ang * self.w[i]
                # explicit Euler, in the book's order
                self.c[i] = self.c[i] + h * self.v[i]
                self.L[i] = self.L[i] + h * torque
                self.v[i] = self.v[i] + h * force / m
                dq = quat.multiply(np.r_[self.w[i] * h, 0.0], self.q[i])
                self.q[i] = quat.normalize(self.q[i] + 0.5 * dq)
                p = self.parent[i]
                if p >= 0 and self.kr != 0:
                    self.q[i] = quat.normalize(quat.slerp(self.q[i], quat.multiply(self.q[p], self.q_rel[i]), self.kr))
                self._update_omega(i)
                if colliders is not None:
                    self._collide(i, colliders)
                if p >= 0:
                    self._connect(i)
                t -= h

    def _corners(self, i: int) -> F64:
        return (_CORNERS * self.half[i]) @ _rot(self.q[i]).T + self.c[i]

    def _collide(self, i: int, col: Colliders) -> None:
        pts = self._corners(i)
        inv_w = self._inv_world(i)
        m = self.mass[i]
        sum_j = np.zeros(3)
        sum_l = np.zeros(3)
        count = 0
        for p in pts:
            hits = []
            for pl in col.planes:
                dist = pl[:3] @ p + pl[3]
                if dist < 0:
                    hits.append((pl[:3], -dist))
            for sp in col.spheres:
                d = p - sp[:3]
                if d @ d <= sp[3] ** 2:
                    ln = np.linalg.norm(d)
                    nrm = d / ln if ln > 0 else np.array([0.0, 1.0, 0.0])
                    hits.append((nrm, sp[3] - ln))
            for nrm, depth in hits:
                self.c[i] = self.c[i] + nrm * depth  # push-out accumulates, the point is not moved
                r = p - self.c[i]
                vp = self.v[i] + np.cross(self.w[i], r)
                vn = nrm @ vp  # no check that the point approaches
                denom = 1.0 / m + nrm @ np.cross(inv_w @ np.cross(r, nrm), r)
                j = -(1.0 + self.e) * vn / denom
                sum_j += j * nrm
                sum_l += np.cross(r, j * nrm)
                count += 1
        if count:
            self.v[i] = self.v[i] + sum_j / (m * count)
            self.L[i] = self.L[i] + sum_l / count
            self._update_omega(i)

    def _connect(self, i: int) -> None:
        p = self.parent[i]
        a = _rot(self.q[i]) @ self.joint[i] + self.c[i]
        b = _rot(self.q[p]) @ self.poff[i] + self.c[p]
        d = a - b
        r = a - self.c[i]
        self.c[i] = self.c[i] - d
        self.L[i] = self.L[i] - np.cross(r, d)
        self._update_omega(i)

    # -- output like :class:`~kinema.physics.ragdoll.Ragdoll` -------------------------------------
    def body_matrices(self) -> F64:
        m = mat4.rotation_quaternion(self.q)
        m[:, 3, :3] = self.c
        return m

    def local(self) -> F64:
        """Local matrices of the hierarchy for the current body poses (as :meth:`Ragdoll.local`)."""
        return local_from_bodies(self.template, self.body_matrices(), self.placement, self._last_model)

    def model(self) -> F64:
        return self.template.scene.frames.model(self.local())

    def joint_gaps(self) -> F64:
        gaps = []
        for i in range(len(self.mass)):
            p = self.parent[i]
            if p >= 0:
                a = _rot(self.q[i]) @ self.joint[i] + self.c[i]
                b = _rot(self.q[p]) @ self.poff[i] + self.c[p]
                gaps.append(np.linalg.norm(a - b))
        return np.array(gaps)

    def lowest_corner(self) -> float:
        return float(min(self._corners(i)[:, 1].min() for i in range(len(self.mass))))
