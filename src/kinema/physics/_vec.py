"""Scalar 3-vector and quaternion helpers for the numba kernels (tuples in, tuples out).

Quaternions are ``(x, y, z, w)`` like :mod:`kinema.math.quat`; ``qrot(q, v)`` is ``q v q*``, the
rotation a body with orientation ``q`` applies to its body-space vectors. Formulas are written
component-wise, so they hold in kinema's left-handed frame exactly as in a right-handed one.
"""

from __future__ import annotations

import math

from numba import njit

_J = dict(cache=True, nogil=True, error_model="numpy")
# Leaf kernels (they allocate nothing and return no array) compile without reference counting: each
# array argument otherwise costs an atomic increment and decrement per call, a third of a rag-doll
# step. What such a kernel calls is compiled the same way (numba: a callee takes its caller's flags).
LEAF = dict(_J, _nrt=False)


@njit(**LEAF)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**LEAF)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**LEAF)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**LEAF)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**LEAF)
def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**LEAF)
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(**LEAF)
def unit(a):
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if n < 1e-300:
        return (0.0, 0.0, 0.0), 0.0
    r = 1.0 / n
    return (a[0] * r, a[1] * r, a[2] * r), n


@njit(**LEAF)
def qmul(a, b):
    """Hamilton product ``a·b``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@njit(**LEAF)
def qconj(q):
    return (-q[0], -q[1], -q[2], q[3])


@njit(**LEAF)
def qnormalize(q):
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 1e-300:
        return (0.0, 0.0, 0.0, 1.0)
    r = 1.0 / n
    return (q[0] * r, q[1] * r, q[2] * r, q[3] * r)


@njit(**LEAF)
def qrot(q, v):
    """``q v q*`` for unit ``q``."""
    ux, uy, uz, w = q
    tx = 2.0 * (uy * v[2] - uz * v[1])
    ty = 2.0 * (uz * v[0] - ux * v[2])
    tz = 2.0 * (ux * v[1] - uy * v[0])
    return (
        v[0] + w * tx + (uy * tz - uz * ty),
        v[1] + w * ty + (uz * tx - ux * tz),
        v[2] + w * tz + (ux * ty - uy * tx),
    )


@njit(**LEAF)
def qrot_inv(q, v):
    """``q* v q``: world vector into body space."""
    return qrot((-q[0], -q[1], -q[2], q[3]), v)


@njit(**LEAF)
def qexp_axis(axis_index, angle):
    """Rotation by ``angle`` about body axis 0, 1 or 2."""
    s = math.sin(0.5 * angle)
    c = math.cos(0.5 * angle)
    if axis_index == 0:
        return (s, 0.0, 0.0, c)
    if axis_index == 1:
        return (0.0, s, 0.0, c)
    return (0.0, 0.0, s, c)


@njit(**LEAF)
def qfrom_rotvec(r):
    """Unit quaternion of rotation vector ``r`` (axis × angle)."""
    a = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if a < 1e-12:
        return qnormalize((0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0))
    s = math.sin(0.5 * a) / a
    return (r[0] * s, r[1] * s, r[2] * s, math.cos(0.5 * a))


@njit(**LEAF)
def qlog(q):
    """Rotation vector (axis × angle, angle in [0, π]) of unit quaternion ``q``."""
    x, y, z, w = q
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        f = 2.0 / w if w > 0.0 else 2.0
        return (x * f, y * f, z * f)
    f = 2.0 * math.atan2(s, w) / s
    return (x * f, y * f, z * f)


@njit(**LEAF)
def qadd_rotvec(q, r):
    """Müller et al.'s position-level update ``q + ½ (r, 0)·q``, renormalised."""
    dq = qmul((r[0], r[1], r[2], 0.0), q)
    return qnormalize((q[0] + 0.5 * dq[0], q[1] + 0.5 * dq[1], q[2] + 0.5 * dq[2], q[3] + 0.5 * dq[3]))


@njit(**LEAF)
def inv_inertia_mul(q, inv_i, v):
    """``I_w⁻¹ v = R · diag(inv_i) · Rᵀ v`` (world inverse inertia, the correct rotation)."""
    b = qrot_inv(q, v)
    return qrot(q, (b[0] * inv_i[0], b[1] * inv_i[1], b[2] * inv_i[2]))


@njit(**LEAF)
def inertia_mul(q, inv_i, v):
    """``I_w v = R · diag(1 / inv_i) · Rᵀ v`` (zero where the inverse is zero)."""
    b = qrot_inv(q, v)
    ix = 1.0 / inv_i[0] if inv_i[0] > 0.0 else 0.0
    iy = 1.0 / inv_i[1] if inv_i[1] > 0.0 else 0.0
    iz = 1.0 / inv_i[2] if inv_i[2] > 0.0 else 0.0
    return qrot(q, (b[0] * ix, b[1] * iy, b[2] * iz))
