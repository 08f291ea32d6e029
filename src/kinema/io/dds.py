"""Uncompressed DirectDraw Surface images decoded with NumPy (Pillow decodes these per pixel in
Python: 1.7 s for the DirectX SDK's 256×256 ``Tiny_skin.dds``; this takes milliseconds).

Only the first surface of a DDS with ``DDPF_RGB`` and 16/24/32-bit channel masks is handled;
anything else (DXT/BCn, palettes, cube maps' other faces) returns ``None`` for Pillow to decode.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["decode_uncompressed"]

_DDPF_ALPHAPIXELS, _DDPF_FOURCC, _DDPF_RGB = 0x1, 0x4, 0x40


def decode_uncompressed(data: bytes) -> NDArray[np.uint8] | None:
    """``(H, W, 4)`` RGBA (or ``(H, W, 3)`` RGB) of an uncompressed masked-RGB DDS, else ``None``."""
    if len(data) < 128 or data[:4] != b"DDS ":
        return None
    head = np.frombuffer(data, "<u4", count=31, offset=4)
    height, width = int(head[2]), int(head[3])
    flags, fourcc, bits = int(head[19]), int(head[20]), int(head[21])
    masks = [int(m) for m in head[22:26]]
    if not flags & _DDPF_RGB or flags & _DDPF_FOURCC or fourcc or bits not in (16, 24, 32) or not (0 < width <= 16384 and 0 < height <= 16384):
        return None
    nbytes = bits // 8
    need = width * height * nbytes
    if len(data) < 128 + need:
        return None
    raw = np.frombuffer(data, np.uint8, count=need, offset=128).reshape(height, width, nbytes)
    px = np.zeros((height, width), np.uint32)
    for b in range(nbytes):
        px |= raw[..., b].astype(np.uint32) << (8 * b)
    alpha = bool(flags & _DDPF_ALPHAPIXELS) and masks[3] != 0
    chans = []
    for m in masks[: 4 if alpha else 3]:
        if m == 0:
            chans.append(np.zeros((height, width), np.uint8))
            continue
        shift = (m & -m).bit_length() - 1
        top = m >> shift
        chans.append(((((px & m) >> shift).astype(np.uint64) * 255 + top // 2) // top).astype(np.uint8))
    return np.ascontiguousarray(np.stack(chans, axis=-1))
