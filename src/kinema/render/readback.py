"""Reading the picture back: RGBA rows bottom first (what GL gives fastest) → RGB rows top first.

Asking GL for RGB makes Mesa's llvmpipe convert every pixel (~0.55 ms at 640x480), asking for RGBA
is a plain copy (~0.04 ms); NumPy's ``rgba[::-1, :, :3].copy()`` is a strided byte copy (~2.3 ms).
One compiled pass does the flip and drops alpha in ~0.15 ms.
"""

from __future__ import annotations

import sys

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["rgba_rows_to_rgb_top_first"]


@nb.njit(cache=True, nogil=True)
def _flip_drop_alpha(src, out):  # type: ignore[no-untyped-def]
    h, w = out.shape[0], out.shape[1]
    for y in range(h):
        s = src[h - 1 - y]
        o = out[y]
        for x in range(w):
            o[x, 0] = s[x, 0]
            o[x, 1] = s[x, 1]
            o[x, 2] = s[x, 2]


@nb.njit(cache=True, nogil=True)
def _flip_drop_alpha_words(src, out):  # type: ignore[no-untyped-def]
    # 4 RGBA pixels (4 little-endian words) -> 3 RGB words: R0G0B0R1 G1B1R2G2 B2R3G3B3
    h, n = out.shape[0], out.shape[1] // 3
    for y in range(h):
        s = src[h - 1 - y]
        o = out[y]
        for i in range(n):
            a = s[4 * i] & 0xFFFFFF
            b = s[4 * i + 1] & 0xFFFFFF
            c = s[4 * i + 2] & 0xFFFFFF
            d = s[4 * i + 3] & 0xFFFFFF
            o[3 * i] = a | (b << 24)
            o[3 * i + 1] = (b >> 8) | (c << 16)
            o[3 * i + 2] = (c >> 16) | (d << 8)


def rgba_rows_to_rgb_top_first(data: bytes | bytearray | memoryview | NDArray[np.uint8], width: int, height: int) -> NDArray[np.uint8]:
    """``(height, width, 3)`` uint8, top row first, from GL's RGBA bytes (bottom row first)."""
    src = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 4)
    if src.ctypes.data % 4:
        src = src.copy()  # word access wants aligned rows (NumPy's own buffers are)
    out = np.empty((height, width, 3), np.uint8)
    if width % 4 == 0 and sys.byteorder == "little":
        _flip_drop_alpha_words(src.view(np.uint32).reshape(height, width), out.reshape(height, -1).view(np.uint32))
    else:
        _flip_drop_alpha(src, out)
    return out
