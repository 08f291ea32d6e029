"""4x4 matrices in the D3DX row-vector convention, vectorised over leading axes.

A point transforms as ``p' = [x y z 1] @ M``; translation lives in row 3 (``M[..., 3, :3]``);
"apply A, then B" is ``A @ B``; a frame's model-space matrix is ``local @ parent``. Arrays are
``(..., 4, 4)`` float64 unless a function says otherwise, so one call handles N matrices.
The memory order of a ``(4, 4)`` array equals D3DXMATRIX (``_11, _12, ..., _44``), which is also
the order of the 16 floats of an .X ``Matrix4x4``.

Formulas follow D3DX (Wine's d3dx9 ``math.c``); see spec ch04-06 §0.3 and ch01-03 §0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .vec import cross

__all__ = [
    "identity",
    "translation",
    "scaling",
    "rotation_x",
    "rotation_y",
    "rotation_z",
    "rotation_axis",
    "rotation_quaternion",
    "compose",
    "decompose",
    "perspective_fov_lh",
    "look_at_lh",
    "inverse",
    "transform_points",
    "transform_coords",
    "transform_normals",
    "normal_matrix",
    "lerp",
    "rigid_lerp",
    "get_translation",
]

Array = NDArray[np.float64]


def _f(x: ArrayLike) -> Array:
    return np.asarray(x, dtype=np.float64)


def identity(shape: int | tuple[int, ...] = ()) -> Array:
    """Identity matrices of shape ``shape + (4, 4)``."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    return np.broadcast_to(np.eye(4), shape + (4, 4)).copy()


def translation(t: ArrayLike) -> Array:
    """``D3DXMatrixTranslation``: identity with row 3 = ``(x, y, z, 1)``. ``t`` is ``(..., 3)``."""
    t = _f(t)
    m = identity(t.shape[:-1])
    m[..., 3, :3] = t
    return m


def scaling(s: ArrayLike) -> Array:
    """``D3DXMatrixScaling``: ``diag(sx, sy, sz, 1)``. ``s`` is ``(..., 3)`` or a scalar."""
    s = _f(s)
    if s.ndim == 0:
        s = np.full(3, float(s))
    m = identity(s.shape[:-1])
    m[..., 0, 0] = s[..., 0]
    m[..., 1, 1] = s[..., 1]
    m[..., 2, 2] = s[..., 2]
    return m


def _rot(angle: ArrayLike, i: int, j: int) -> Array:
    a = _f(angle)
    c, s = np.cos(a), np.sin(a)
    m = identity(a.shape)
    m[..., i, i] = c
    m[..., i, j] = s
    m[..., j, i] = -s
    m[..., j, j] = c
    return m


def rotation_x(angle: ArrayLike) -> Array:
    """``D3DXMatrixRotationX``: rows ``[1,0,0], [0,c,s], [0,-s,c]`` (radians)."""
    return _rot(angle, 1, 2)


def rotation_y(angle: ArrayLike) -> Array:
    """``D3DXMatrixRotationY``: rows ``[c,0,-s], [0,1,0], [s,0,c]`` (radians)."""
    return _rot(angle, 2, 0)


def rotation_z(angle: ArrayLike) -> Array:
    """``D3DXMatrixRotationZ``: rows ``[c,s,0], [-s,c,0], [0,0,1]`` (radians)."""
    return _rot(angle, 0, 1)


def rotation_axis(axis: ArrayLike, angle: ArrayLike) -> Array:
    """``D3DXMatrixRotationAxis``: rotation by ``angle`` about ``axis`` (normalised here)."""
    axis = _f(axis)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    a = _f(angle)
    c, s = np.cos(a), np.sin(a)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    t = 1.0 - c
    m = identity(np.broadcast_shapes(axis.shape[:-1], a.shape))
    m[..., 0, 0] = t * x * x + c
    m[..., 0, 1] = t * x * y + s * z
    m[..., 0, 2] = t * x * z - s * y
    m[..., 1, 0] = t * x * y - s * z
    m[..., 1, 1] = t * y * y + c
    m[..., 1, 2] = t * y * z + s * x
    m[..., 2, 0] = t * x * z + s * y
    m[..., 2, 1] = t * y * z - s * x
    m[..., 2, 2] = t * z * z + c
    return m


def rotation_quaternion(q: ArrayLike) -> Array:
    """``D3DXMatrixRotationQuaternion`` for ``q = (x, y, z, w)`` (not normalised here).

    This is the transpose of the textbook column-vector ``R(q)``: under row vectors it applies
    the same rotation ``q v q*``, so ``rotation_quaternion(quat.from_axis_angle(a, t)) ==
    rotation_axis(a, t)``.
    """
    q = _f(q)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = identity(q.shape[:-1])
    m[..., 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    m[..., 0, 1] = 2.0 * (x * y + z * w)
    m[..., 0, 2] = 2.0 * (x * z - y * w)
    m[..., 1, 0] = 2.0 * (x * y - z * w)
    m[..., 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    m[..., 1, 2] = 2.0 * (y * z + x * w)
    m[..., 2, 0] = 2.0 * (x * z + y * w)
    m[..., 2, 1] = 2.0 * (y * z - x * w)
    m[..., 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return m


def compose(scale: ArrayLike | None, rotation: ArrayLike | None, translation_: ArrayLike | None) -> Array:
    """``S · R(q) · T`` (scale, then rotate, then translate), the .X key composition order.

    Any part may be ``None``. ``rotation`` is a quaternion ``(x, y, z, w)``.
    """
    parts = []
    if scale is not None:
        parts.append(scaling(scale))
    if rotation is not None:
        parts.append(rotation_quaternion(rotation))
    if translation_ is not None:
        parts.append(translation(translation_))
    if not parts:
        return identity()
    m = parts[0]
    for p in parts[1:]:
        m = m @ p
    return m


def decompose(m: ArrayLike) -> tuple[Array, Array, Array]:
    """Split affine ``m`` into ``(scale (...,3), rotation quaternion (...,4), translation (...,3))``.

    ``compose(*decompose(m)) == m`` for any ``S·R·T`` matrix. A mirroring matrix (negative
    determinant) gets a negative x scale so the rotation stays proper. Zero scale raises.
    """
    from . import quat  # local import: quat imports this module

    m = _f(m)
    rows = m[..., :3, :3]
    scale = np.linalg.norm(rows, axis=-1)
    if np.any(scale == 0.0):
        raise ValueError("decompose: matrix has a zero-length axis (zero scale)")
    det = np.linalg.det(rows)
    scale = np.where((det < 0)[..., None], scale * np.array([-1.0, 1.0, 1.0]), scale)
    rot = rows / scale[..., :, None]
    q = quat.from_matrix(rot)
    return scale, q, m[..., 3, :3].copy()


def perspective_fov_lh(fov_y: float, aspect: float, z_near: float, z_far: float) -> Array:
    """``D3DXMatrixPerspectiveFovLH``: clip z in [0, 1], w = view-space z."""
    ys = 1.0 / np.tan(fov_y / 2.0)
    xs = ys / aspect
    m = np.zeros((4, 4))
    m[0, 0] = xs
    m[1, 1] = ys
    m[2, 2] = z_far / (z_far - z_near)
    m[2, 3] = 1.0
    m[3, 2] = -z_near * z_far / (z_far - z_near)
    return m


def look_at_lh(eye: ArrayLike, at: ArrayLike, up: ArrayLike = (0.0, 1.0, 0.0)) -> Array:
    """``D3DXMatrixLookAtLH``: view matrix with +z looking from ``eye`` toward ``at``."""
    eye, at, up = _f(eye), _f(at), _f(up)
    zaxis = at - eye
    zaxis = zaxis / np.linalg.norm(zaxis, axis=-1, keepdims=True)
    xaxis = cross(up, zaxis)
    n = np.linalg.norm(xaxis, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise ValueError("look_at_lh: up vector is parallel to the view direction")
    xaxis = xaxis / n
    yaxis = cross(zaxis, xaxis)
    m = identity(np.broadcast_shapes(eye.shape[:-1], at.shape[:-1], up.shape[:-1]))
    m[..., :3, 0] = xaxis
    m[..., :3, 1] = yaxis
    m[..., :3, 2] = zaxis
    m[..., 3, 0] = -np.sum(xaxis * eye, axis=-1)
    m[..., 3, 1] = -np.sum(yaxis * eye, axis=-1)
    m[..., 3, 2] = -np.sum(zaxis * eye, axis=-1)
    return m


def inverse(m: ArrayLike) -> Array:
    """General inverse of ``(..., 4, 4)`` matrices."""
    return np.linalg.inv(_f(m))


def transform_points(points: ArrayLike, m: ArrayLike) -> Array:
    """Affine transform of ``(..., N, 3)`` points by ``(..., 4, 4)``: ``p @ M[:3,:3] + M[3,:3]``."""
    p, m = _f(points), _f(m)
    return p @ m[..., :3, :3] + m[..., None, 3, :3]


def transform_coords(points: ArrayLike, m: ArrayLike) -> Array:
    """``D3DXVec3TransformCoord``: full 4x4 transform of points, divided by w."""
    p, m = _f(points), _f(m)
    h = p @ m[..., :3, :] + m[..., None, 3, :]
    return h[..., :3] / h[..., 3:4]


def transform_normals(normals: ArrayLike, m: ArrayLike, *, renormalize: bool = True) -> Array:
    """Transform directions by the inverse-transpose of ``m``'s 3x3 part (correct for any scale)."""
    n, m = _f(normals), _f(m)
    out = n @ normal_matrix(m)
    if renormalize:
        ln = np.linalg.norm(out, axis=-1, keepdims=True)
        out = np.divide(out, ln, out=np.zeros_like(out), where=ln > 0)
    return out


def normal_matrix(m: ArrayLike) -> Array:
    """Row-vector normal matrix: ``n' = n @ X`` with ``X = inv(A).T``, ``A = M[..., :3, :3]``."""
    return np.swapaxes(np.linalg.inv(_f(m)[..., :3, :3]), -1, -2)


def lerp(a: ArrayLike, b: ArrayLike, s: ArrayLike) -> Array:
    """Element-wise ``a + s·(b - a)`` (the book's matrix-key interpolation; not rigid)."""
    a, b, s = _f(a), _f(b), _f(s)
    return a + s[..., None, None] * (b - a)


def rigid_lerp(a: ArrayLike, b: ArrayLike, s: ArrayLike) -> Array:
    """Interpolate ``a``→``b`` as scale/rotation/translation (lerp, slerp, lerp): stays rigid."""
    from . import quat

    sa, qa, ta = decompose(a)
    sb, qb, tb = decompose(b)
    s = _f(s)[..., None]
    return compose(sa + s * (sb - sa), quat.slerp(qa, qb, s[..., 0], normalize=True), ta + s * (tb - ta))


def get_translation(m: ArrayLike) -> Array:
    """Row 3 (the translation) of ``(..., 4, 4)`` matrices."""
    return _f(m)[..., 3, :3].copy()
