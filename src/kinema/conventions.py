"""The one place that says how kinema's coordinates map to other conventions.

**kinema's own convention is the .X / D3DX one**, everywhere in the core (``io``, ``scene``,
``anim``, ``physics``, paths): row vectors (``p' = p @ M``), translation in row 3, composition
left to right (``world = local @ parent``), **left-handed** axes with +Y up, +X right and +Z
pointing *into* the screen for a default camera, quaternions ``(x, y, z, w)``, front faces wound
**clockwise** as seen by the viewer. File data and the book's numbers therefore stay untouched.

**The renderer (OpenGL 3.3 core)** works in clip space with column vectors. The mapping is
exact and needs no mirroring of the scene:

1. *Matrices*: a row-vector matrix ``M`` is uploaded as-is (row-major bytes). GLSL reads the
   bytes column-major, i.e. it sees ``Mᵀ``, and ``Mᵀ * v == (v @ M)ᵀ`` -- so shaders write
   ``gl_Position = u_mvp * vec4(p, 1)`` with ``u_mvp = world @ view @ proj`` computed here.
2. *Depth*: D3D clip z runs in ``[0, w]``, GL in ``[-w, w]``; :data:`D3D_TO_GL_CLIP`
   (``z_gl = 2 z - w``) is appended to the D3D projection.
3. *Winding*: x and y of normalised device coordinates mean the same in both APIs (x right,
   y up), so a triangle D3D shows as clockwise on screen is clockwise in GL too: the renderer
   sets ``front_face = 'cw'``.
4. *Images*: GL reads framebuffers bottom row first; the renderer flips rows so images are top
   row first, as D3D and every image file store them.

**Right-handed column-vector tools** (Assimp's JSON export, glTF, Blender): a file point ``p``
is ``(x, y, -z)`` of theirs and a file matrix is ``S · Aᵀ · S`` with ``S = diag(1, 1, -1, 1)``
(:func:`matrix_from_rh_columns`, :func:`points_from_rh`). Triangle winding reverses.

**glTF 2.0** (:mod:`kinema.scene.to_gltf`, :mod:`kinema.scene.from_gltf`) uses exactly that map,
applied once on export and once on import: points and normals ``(x, y, z) → (x, y, -z)``, node
and inverse-bind matrices ``S · Mᵀ · S``, quaternions ``(x, y, z, w) → (-x, -y, z, w)``
(:func:`quaternion_to_rh`: the mirror ``S`` turns a rotation by θ about ``a`` into one by -θ about
``S a``), scales unchanged, and each triangle's last two indices swapped
(:func:`triangles_to_rh`): the mirror keeps a triangle clockwise on screen, and glTF's front
faces are counter-clockwise, so swapping keeps the same faces in front ("winding preserved").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "D3D_TO_GL_CLIP",
    "FRONT_FACE",
    "FLIP_Z",
    "gl_projection",
    "gl_matrix_bytes",
    "matrix_from_rh_columns",
    "matrix_to_rh_columns",
    "points_from_rh",
    "points_to_rh",
    "quaternion_from_rh",
    "quaternion_to_rh",
    "triangles_to_rh",
    "trs_to_rh",
]

#: Row-vector matrix taking D3D clip coordinates (z in [0, w]) to GL clip coordinates (z in [-w, w]).
D3D_TO_GL_CLIP: NDArray[np.float64] = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0], [0.0, 0.0, -1.0, 1.0]]
)

#: Winding of front faces on screen, the D3D default kept by the GL renderer.
FRONT_FACE = "cw"

#: ``S = diag(1, 1, -1, 1)``: the handedness flip between left- and right-handed axes.
FLIP_Z: NDArray[np.float64] = np.diag([1.0, 1.0, -1.0, 1.0])


def gl_projection(d3d_projection: ArrayLike) -> NDArray[np.float64]:
    """A D3D (LH, z in [0, 1]) projection turned into one for GL's z in [-1, 1] (row-vector)."""
    return np.asarray(d3d_projection, dtype=np.float64) @ D3D_TO_GL_CLIP


def gl_matrix_bytes(m: ArrayLike) -> bytes:
    """float32 bytes of row-vector matrices, ready for a GLSL ``mat4`` (which sees ``Mᵀ``)."""
    return np.ascontiguousarray(m, dtype=np.float32).tobytes()


def matrix_from_rh_columns(a: ArrayLike) -> NDArray[np.float64]:
    """Right-handed column-vector matrix ``A`` (Assimp, glTF) → kinema row-vector LH: ``S·Aᵀ·S``."""
    a = np.asarray(a, dtype=np.float64)
    return FLIP_Z @ np.swapaxes(a, -1, -2) @ FLIP_Z


def matrix_to_rh_columns(m: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`matrix_from_rh_columns` (the map is its own inverse up to transpose)."""
    m = np.asarray(m, dtype=np.float64)
    return np.swapaxes(FLIP_Z @ m @ FLIP_Z, -1, -2)


def points_from_rh(p: ArrayLike) -> NDArray[np.float64]:
    """Right-handed points ``(x, y, z)`` → kinema's ``(x, y, -z)``."""
    p = np.array(p, dtype=np.float64)
    p[..., 2] *= -1.0
    return p


def points_to_rh(p: ArrayLike) -> NDArray[np.float64]:
    """kinema points → right-handed ``(x, y, -z)`` (same map)."""
    return points_from_rh(p)


def quaternion_to_rh(q: ArrayLike) -> NDArray[np.float64]:
    """kinema quaternions ``(x, y, z, w)`` (row-vector LH, ``mat4.rotation_quaternion``) → glTF's
    ``(x, y, z, w)`` (column-vector RH): ``(-x, -y, z, w)``. The map is its own inverse."""
    q = np.array(q, dtype=np.float64)
    q[..., :2] *= -1.0
    return q


def quaternion_from_rh(q: ArrayLike) -> NDArray[np.float64]:
    """glTF quaternions → kinema's (same map as :func:`quaternion_to_rh`)."""
    return quaternion_to_rh(q)


def triangles_to_rh(triangles: ArrayLike) -> NDArray[np.int64]:
    """Triangle indices ``(T, 3)`` with the last two swapped, so front faces stay in front after
    the mirror (D3D fronts are clockwise, glTF's counter-clockwise). Its own inverse."""
    t = np.array(triangles)
    return t[..., [0, 2, 1]]


def trs_to_rh(scale: ArrayLike, rotation: ArrayLike, translation: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A kinema ``S · R(q) · T`` (row-vector, :func:`kinema.math.mat4.compose`) as glTF's
    ``scale``, ``rotation``, ``translation`` (``T · R · S`` in column vectors, right-handed)."""
    return np.array(scale, dtype=np.float64), quaternion_to_rh(rotation), points_to_rh(translation)
