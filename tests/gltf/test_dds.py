"""kinema.io.dds (the NumPy decoder for uncompressed DDS) against Pillow's decoder."""

from __future__ import annotations

import io
import struct

import numpy as np
import pytest
from PIL import Image

from kinema.io.dds import decode_uncompressed
from tests.conftest import shared_path


def _dds(pixels: np.ndarray, bits: int, masks: tuple[int, int, int, int], alpha: bool) -> bytes:
    h, w = pixels.shape
    flags = 0x40 | (0x1 if alpha else 0)
    pf = struct.pack("<8I", 32, flags, 0, bits, *masks)
    head = struct.pack("<7I", 124, 0x100F, h, w, w * bits // 8, 0, 0) + b"\0" * 44 + pf + struct.pack("<5I", 0x1000, 0, 0, 0, 0)
    assert len(head) == 124
    raw = pixels.astype("<u4").view(np.uint8).reshape(h, w, 4)[..., : bits // 8].tobytes()
    return b"DDS " + head + raw


@pytest.mark.parametrize("bits, masks, alpha", [
    (16, (0xF800, 0x07E0, 0x001F, 0), False),           # R5G6B5
    (16, (0x7C00, 0x03E0, 0x001F, 0x8000), True),       # A1R5G5B5
    (24, (0xFF0000, 0x00FF00, 0x0000FF, 0), False),     # R8G8B8
    (32, (0x00FF0000, 0x0000FF00, 0x000000FF, 0xFF000000), True),  # A8R8G8B8
])
def test_matches_pillow(bits, masks, alpha):
    rng = np.random.default_rng(bits)
    px = rng.integers(0, 2 ** bits, size=(5, 7), dtype=np.uint64).astype(np.uint32)
    data = _dds(px, bits, masks, alpha)
    mine = decode_uncompressed(data)
    theirs = np.asarray(Image.open(io.BytesIO(data)).convert("RGBA" if alpha else "RGB"))
    assert mine.shape == theirs.shape
    assert np.abs(mine.astype(int) - theirs).max() <= 1  # Pillow rounds 5/6-bit channels its own way


@pytest.mark.shared
def test_tiny_skin_exactly_like_pillow():
    p = shared_path("corpus", "x", "dxsdk", "Media", "Tiny", "Tiny_skin.dds")
    assert np.array_equal(decode_uncompressed(p.read_bytes()), np.asarray(Image.open(p)))


def test_compressed_and_garbage_are_left_to_pillow():
    assert decode_uncompressed(b"DDS " + b"\0" * 10) is None
    assert decode_uncompressed(b"not a dds at all" * 20) is None
    dxt = bytearray(_dds(np.zeros((4, 4), np.uint32), 32, (0xFF0000, 0xFF00, 0xFF, 0), False))
    struct.pack_into("<2I", dxt, 80, 0x4, 0x31545844)  # DDPF_FOURCC 'DXT1'
    assert decode_uncompressed(bytes(dxt)) is None
