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

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..math import mat4, quat
from ._vec import add, cross, dot, inv_inertia_mul, norm, qmul, qnormalize, qrot, qrot_inv, scale, sub
from .colliders import Colliders
from .ragdoll import RagdollTemplate, local_from_bodies

__all__ = ["BookRagdoll", "MAXIMUM_TIME_SLICE"]

F64 = NDArray[np.float64]
MAXIMUM_TIME_SLICE = 0.01
_CORNERS = np.array([[-1, 1, -1], [-1, 1, 1], [1, 1, 1], [1, 1, -1], [-1, -1, -1], [-1, -1, 1], [1, -1, 1], [1, -1, -1]], float)


_J = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_J)
def _inv_world_mul(q, inv_i, backwards, v):
    if backwards:  # the book's Rᵀ I⁻¹ R
        b = qrot(q, v)
        return qrot_inv(q, (b[0] * inv_i[0], b[1] * inv_i[1], b[2] * inv_i[2]))
    return inv_inertia_mul(q, inv_i, v)


@njit(**_J)
def _slerp_d3dx(a, b, t):
    """D3DXQuaternionSlerp: shortest arc, lerp when 1 - |a·b| <= 0.001, not renormalised."""
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    sign = 1.0
    if d < 0.0:
        sign = -1.0
        d = -d
    if 1.0 - d <= 0.001:
        w1 = 1.0 - t
        w2 = t * sign
    else:
        th = math.acos(min(d, 1.0))
        st = math.sin(th)
        w1 = math.sin((1.0 - t) * th) / st
        w2 = math.sin(t * th) / st * sign
    return (w1 * a[0] + w2 * b[0], w1 * a[1] + w2 * b[1], w1 * a[2] + w2 * b[2], w1 * a[3] + w2 * b[3])


@njit(**_J)
def _resolve(c, q, v, L, w, mass, inv_i, backwards, e, kr, parent, joint, poff, q_rel, half,
             planes, spheres, collide, elapsed, c_lin, c_ang, g, max_slice):
    """The book's Resolve for all bones (see :class:`BookRagdoll`); arrays are updated in place."""
    for i in range(c.shape[0]):
        t = elapsed
        ii = (inv_i[i, 0], inv_i[i, 1], inv_i[i, 2])
        m = mass[i]
        while t > 0.0:
            h = min(t, max_slice)
            ci = (c[i, 0], c[i, 1], c[i, 2])
            vi = (v[i, 0], v[i, 1], v[i, 2])
            wi = (w[i, 0], w[i, 1], w[i, 2])
            force = add(scale(g, m), scale(vi, c_lin))
            torque = scale(wi, c_ang)
            ci = add(ci, scale(vi, h))
            Li = add((L[i, 0], L[i, 1], L[i, 2]), scale(torque, h))
            vi = add(vi, scale(force, h / m))
            qi = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
            dq = qmul((wi[0] * h, wi[1] * h, wi[2] * h, 0.0), qi)
            qi = qnormalize((qi[0] + 0.5 * dq[0], qi[1] + 0.5 * dq[1], qi[2] + 0.5 * dq[2], qi[3] + 0.5 * dq[3]))
            p = parent[i]
            if p >= 0 and kr != 0.0:
                target = qmul((q[p, 0], q[p, 1], q[p, 2], q[p, 3]), (q_rel[i, 0], q_rel[i, 1], q_rel[i, 2], q_rel[i, 3]))
                qi = qnormalize(_slerp_d3dx(qi, target, kr))
            wi = _inv_world_mul(qi, ii, backwards, Li)
            if collide:
                sum_j = (0.0, 0.0, 0.0)
                sum_l = (0.0, 0.0, 0.0)
                count = 0
                c_start = ci  # all 8 corners come from the pose before any push-out (TransformPoints)
                for sx, sy, sz in ((-1.0, 1.0, -1.0), (-1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, -1.0),
                                   (-1.0, -1.0, -1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, 1.0), (1.0, -1.0, -1.0)):
                    pt = add(qrot(qi, (sx * half[i, 0], sy * half[i, 1], sz * half[i, 2])), c_start)
                    for k in range(planes.shape[0] + spheres.shape[0]):
                        if k < planes.shape[0]:
                            nrm = (planes[k, 0], planes[k, 1], planes[k, 2])
                            dist = dot(nrm, pt) + planes[k, 3]
                            if not dist < 0.0:
                                continue
                            depth = -dist
                        else:
                            s = k - planes.shape[0]
                            d = (pt[0] - spheres[s, 0], pt[1] - spheres[s, 1], pt[2] - spheres[s, 2])
                            if dot(d, d) > spheres[s, 3] ** 2:
                                continue
                            ln = norm(d)
                            nrm = scale(d, 1.0 / ln) if ln > 0.0 else (0.0, 1.0, 0.0)
                            depth = spheres[s, 3] - ln
                        ci = add(ci, scale(nrm, depth))  # push-out accumulates; the point is not moved
                        r = sub(pt, ci)
                        vp = add(vi, cross(wi, r))
                        vn = dot(nrm, vp)  # no check that the point approaches
                        denom = 1.0 / m + dot(nrm, cross(_inv_world_mul(qi, ii, backwards, cross(r, nrm)), r))
                        j = -(1.0 + e) * vn / denom
                        sum_j = add(sum_j, scale(nrm, j))
                        sum_l = add(sum_l, cross(r, scale(nrm, j)))
                        count += 1
                if count:
                    vi = add(vi, scale(sum_j, 1.0 / (m * count)))
                    Li = add(Li, scale(sum_l, 1.0 / count))
                    wi = _inv_world_mul(qi, ii, backwards, Li)
            if p >= 0:
                a = add(qrot(qi, (joint[i, 0], joint[i, 1], joint[i, 2])), ci)
                b = add(qrot((q[p, 0], q[p, 1], q[p, 2], q[p, 3]), (poff[i, 0], poff[i, 1], poff[i, 2])), (c[p, 0], c[p, 1], c[p, 2]))
                d = sub(a, b)
                r = sub(a, ci)
                ci = sub(ci, d)
                Li = sub(Li, cross(r, d))
                wi = _inv_world_mul(qi, ii, backwards, Li)
            for k in range(3):
                c[i, k] = ci[k]
                v[i, k] = vi[k]
                L[i, k] = Li[k]
                w[i, k] = wi[k]
            for k in range(4):
                q[i, k] = qi[k]
            t -= h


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
        """The book's ``Resolve``: every bone through the whole ``elapsed``, parents first (numba)."""
        g = tuple(float(x) for x in np.asarray(gravity, np.float64).reshape(3))
        planes = colliders.planes if colliders is not None else np.zeros((0, 4))
        spheres = colliders.spheres if colliders is not None else np.zeros((0, 4))
        _resolve(self.c, self.q, self.v, self.L, self.w, self.mass, self.inv_inertia, self.backwards, float(self.e),
                 float(self.kr), self.parent.astype(np.int64), self.joint, self.poff, self.q_rel, self.half,
                 planes, spheres, colliders is not None, float(elapsed), float(c_lin), float(c_ang), g, MAXIMUM_TIME_SLICE)

    def _corners(self, i: int) -> F64:
        return (_CORNERS * self.half[i]) @ _rot(self.q[i]).T + self.c[i]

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
