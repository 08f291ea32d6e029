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
