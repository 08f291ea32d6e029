"""Quaternions stored as ``(..., 4)`` arrays in the order **x, y, z, w** (as D3DXQUATERNION).

A quaternion ``q`` means the rotation whose row-vector matrix is
``mat4.rotation_quaternion(q)`` (``v' = v @ M`` rotates ``v`` by ``q v q*``).
``multiply(a, b)`` is the Hamilton product ``a·b``: rotate by ``b`` first, then by ``a``, so
``rotation_quaternion(multiply(a, b)) == rotation_quaternion(b) @ rotation_quaternion(a)``.
(D3DX's ``D3DXQuaternionMultiply(q1, q2)`` returns ``q2·q1``; use ``multiply(q2, q1)``.)

.X files store rotation keys as ``w, x, y, z`` and, read the way D3DX tools do, conjugated:
see :func:`from_x_rotation_key` and spec ch04-06 §5.7.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .vec import cross

__all__ = [
    "identity",
    "multiply",
    "conjugate",
    "inverse",
    "normalize",
    "dot",
    "from_axis_angle",
    "to_axis_angle",
    "from_matrix",
    "to_matrix",
    "rotate",
    "slerp",
    "nlerp",
    "canonical",
    "from_x_rotation_key",
    "to_x_rotation_key",
    "SLERP_LERP_THRESHOLD",
]

Array = NDArray[np.float64]

#: D3DXQuaternionSlerp falls back to a lerp when ``1 - |dot| <= 0.001``.
SLERP_LERP_THRESHOLD = 0.001


def _f(x: ArrayLike) -> Array:
    return np.asarray(x, dtype=np.float64)


def identity(shape: int | tuple[int, ...] = ()) -> Array:
    """Identity quaternions ``(0, 0, 0, 1)`` of shape ``shape + (4,)``."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    q = np.zeros(shape + (4,))
    q[..., 3] = 1.0
    return q


def multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product ``a·b`` (apply ``b``, then ``a``)."""
    a, b = _f(a), _f(b)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def conjugate(q: ArrayLike) -> Array:
    """``(-x, -y, -z, w)``: the inverse rotation for unit quaternions."""
    q = _f(q).copy()
    q[..., :3] *= -1.0
    return q


def dot(a: ArrayLike, b: ArrayLike) -> Array:
    return np.sum(_f(a) * _f(b), axis=-1)


def inverse(q: ArrayLike) -> Array:
    """Multiplicative inverse (``conjugate / |q|²``)."""
    q = _f(q)
    return conjugate(q) / dot(q, q)[..., None]


def normalize(q: ArrayLike) -> Array:
    """Unit quaternions; zero quaternions become the identity."""
    q = _f(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.divide(q, n, out=identity(q.shape[:-1]), where=n > 0)
    return out


def canonical(q: ArrayLike) -> Array:
    """Sign-fixed form with ``w >= 0`` (``q`` and ``-q`` are the same rotation)."""
    q = _f(q)
    return np.where((q[..., 3] < 0)[..., None], -q, q)


def from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """``D3DXQuaternionRotationAxis``: ``(axis·sin(θ/2), cos(θ/2))`` with ``axis`` normalised."""
    axis = _f(axis)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = _f(angle)[..., None] / 2.0
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def to_axis_angle(q: ArrayLike) -> tuple[Array, Array]:
    """Unit axis ``(..., 3)`` and angle in ``[0, π]``; identity gives axis +X, angle 0."""
    q = canonical(normalize(q))
    s = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    axis = np.divide(q[..., :3], s[..., None], out=np.tile([1.0, 0.0, 0.0], q.shape[:-1] + (1,)), where=s[..., None] > 1e-15)
    return axis, angle


def from_matrix(m: ArrayLike) -> Array:
    """Quaternion of a row-vector rotation matrix (``(..., 3, 3)`` or ``(..., 4, 4)``).

    Inverse of :func:`mat4.rotation_quaternion` (up to sign); Shepperd's method, stable for any
    rotation including 180°. Result has ``w >= 0``.
    """
    m = _f(m)[..., :3, :3]
    # Row-vector matrix M = R^T of the textbook column-vector matrix R.
    r = np.swapaxes(m, -1, -2)
    r00, r11, r22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    trace = r00 + r11 + r22
    cand = np.stack([trace, r00, r11, r22], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    # case w largest
    t = np.sqrt(np.maximum(1.0 + trace, 0.0)) * 2.0
    qw = np.stack(
        [(r[..., 2, 1] - r[..., 1, 2]), (r[..., 0, 2] - r[..., 2, 0]), (r[..., 1, 0] - r[..., 0, 1]), 0.25 * t * t], axis=-1
    )
    # case x largest
    tx = np.sqrt(np.maximum(1.0 + r00 - r11 - r22, 0.0)) * 2.0
    qx = np.stack([0.25 * tx * tx, r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 2, 1] - r[..., 1, 2]], axis=-1)
    ty = np.sqrt(np.maximum(1.0 - r00 + r11 - r22, 0.0)) * 2.0
    qy = np.stack([r[..., 0, 1] + r[..., 1, 0], 0.25 * ty * ty, r[..., 1, 2] + r[..., 2, 1], r[..., 0, 2] - r[..., 2, 0]], axis=-1)
    tz = np.sqrt(np.maximum(1.0 - r00 - r11 + r22, 0.0)) * 2.0
    qz = np.stack([r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1], 0.25 * tz * tz, r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where((k == 0)[..., None], qw / t[..., None], q)
        q = np.where((k == 1)[..., None], qx / tx[..., None], q)
        q = np.where((k == 2)[..., None], qy / ty[..., None], q)
        q = np.where((k == 3)[..., None], qz / tz[..., None], q)
    return canonical(normalize(q))


def to_matrix(q: ArrayLike) -> Array:
    """Row-vector 4x4 rotation matrix (same as :func:`mat4.rotation_quaternion`)."""
    from .mat4 import rotation_quaternion

    return rotation_quaternion(q)


def rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q``: ``q v q*``."""
    q, v = _f(q), _f(v)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * cross(u, v)
    return v + w * t + cross(u, t)


def slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike, *, normalize: bool = False) -> Array:
    """``D3DXQuaternionSlerp``: shortest arc, lerp when ``1 - |a·b| <= 0.001``.

    Like D3DX the result is *not* renormalised unless ``normalize=True`` (the "normalised
    variant"). ``t`` broadcasts against the leading axes of ``a`` and ``b``.
    """
    a, b, t = _f(a), _f(b), _f(t)
    d = dot(a, b)
    sign = np.where(d < 0.0, -1.0, 1.0)
    d = np.abs(d)
    lerp_mask = (1.0 - d) <= SLERP_LERP_THRESHOLD
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin_theta = np.sin(theta)
    safe = np.where(lerp_mask, 1.0, sin_theta)
    w1 = np.where(lerp_mask, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w2 = np.where(lerp_mask, t, np.sin(t * theta) / safe) * sign
    out = w1[..., None] * a + w2[..., None] * b
    if normalize:
        out = globals()["normalize"](out)
    return out


def nlerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
    """Normalised lerp along the shortest arc (cheap, monotonic, not constant-speed)."""
    a, b, t = _f(a), _f(b), _f(t)
    sign = np.where(dot(a, b) < 0.0, -1.0, 1.0)
    return normalize((1.0 - t)[..., None] * a + (t * sign)[..., None] * b)


def from_x_rotation_key(wxyz: ArrayLike, convention: str = "conjugate") -> Array:
    """Turn .X rotation-key values ``(w, x, y, z)`` into a kinema quaternion ``(x, y, z, w)``.

    ``"conjugate"`` (default) reads them as D3DX-era exporters, Assimp, Blender and Irrlicht
    do: the rotation is ``rotation_quaternion(conj(q_file))``. ``"book"`` reproduces the book's
    CD code, which uses the file quaternion unconjugated (wrong for real files; spec §5.7).
    """
    v = _f(wxyz)
    q = np.concatenate([v[..., 1:4], v[..., 0:1]], axis=-1)
    if convention == "conjugate":
        return conjugate(q)
    if convention == "book":
        return q
    raise ValueError(f"unknown rotation-key convention {convention!r} (expected 'conjugate' or 'book')")


def to_x_rotation_key(q: ArrayLike, convention: str = "conjugate") -> Array:
    """Inverse of :func:`from_x_rotation_key`: kinema ``(x, y, z, w)`` to file ``(w, x, y, z)``."""
    q = _f(q)
    if convention == "conjugate":
        q = conjugate(q)
    elif convention != "book":
        raise ValueError(f"unknown rotation-key convention {convention!r} (expected 'conjugate' or 'book')")
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)
