"""3-vector helpers for ``(..., 3)`` arrays, cheaper than NumPy's general versions on small inputs."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["cross"]


def cross(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``np.cross`` of ``(..., 3)`` arrays without its axis bookkeeping (several times faster
    for the one-camera or few-bone calls made every frame)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out
