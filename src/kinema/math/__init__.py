"""Math core: D3DX row-vector 4x4 matrices (:mod:`.mat4`), quaternions x,y,z,w (:mod:`.quat`).

Everything is vectorised over leading axes: pass ``(N, 4, 4)`` or ``(N, 4)`` arrays to do N at once.
The convention used throughout kinema (row vectors, left-handed, translation in row 3) and its
mapping to OpenGL is documented in :mod:`kinema.conventions`.
"""

from . import mat4, quat, vec

__all__ = ["mat4", "quat", "vec"]
