"""Texture files: DDS with DXT1/3/5 blocks written here byte by byte, name lookup as .X files write it."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from kinema.errors import FormatError
from kinema.render.textures import find_texture, load_image

RED, GREEN, BLUE, WHITE = 0xF800, 0x07E0, 0x001F, 0xFFFF  # RGB565


def dds(fourcc: bytes, w: int, h: int, blocks: bytes) -> bytes:
    """A minimal DDS file: magic, 124-byte header with a FourCC pixel format, then the blocks."""
    flags = 0x1 | 0x2 | 0x4 | 0x1000 | 0x80000  # CAPS HEIGHT WIDTH PIXELFORMAT LINEARSIZE
    pf = struct.pack("<II4sIIIII", 32, 0x4, fourcc, 0, 0, 0, 0, 0)
    header = struct.pack("<IIIIIII", 124, flags, h, w, len(blocks), 0, 0) + b"\0" * 44 + pf + struct.pack("<IIIII", 0x1000, 0, 0, 0, 0)
    assert len(header) == 124
    return b"DDS " + header + blocks


def colour_block(c0: int, c1: int = 0, index: int = 0) -> bytes:
    """A DXT colour block: two RGB565 endpoints and 16 two-bit indices (all ``index``)."""
    bits = 0
    for i in range(16):
        bits |= index << (2 * i)
    return struct.pack("<HHI", c0, c1, bits)


def quadrants(kind: str) -> bytes:
    """8x8 texels = 2x2 blocks: red, green / blue, white (row-major blocks)."""
    out = b""
    for c in (RED, GREEN, BLUE, WHITE):
        if kind == "DXT1":
            out += colour_block(c)
        elif kind == "DXT3":
            out += struct.pack("<Q", 0x8888_8888_8888_8888) + colour_block(c)  # 4-bit alpha 8 -> 136
        else:  # DXT5: alpha endpoints 200 and 50, all indices 0 -> 200
            out += bytes([200, 50]) + b"\0" * 6 + colour_block(c)
    return out


@pytest.mark.parametrize("kind, alpha", [("DXT1", 255), ("DXT3", 136), ("DXT5", 200)])
def test_dds_dxt_blocks_decode_to_known_colours(tmp_path, kind, alpha):
    path = tmp_path / f"t_{kind}.dds"
    path.write_bytes(dds(kind.encode(), 8, 8, quadrants(kind)))
    img = load_image(path)
    assert img.shape == (8, 8, 4) and img.dtype == np.uint8
    for (y, x), rgb in {(1, 1): (255, 0, 0), (1, 6): (0, 255, 0), (6, 1): (0, 0, 255), (6, 6): (255, 255, 255)}.items():
        np.testing.assert_allclose(img[y, x, :3], rgb, atol=1)
        assert abs(int(img[y, x, 3]) - alpha) <= 1


def test_dds_texture_on_a_quad(make_renderer, tmp_path):
    from kinema.scene import Drawable, Material, Snapshot

    from .test_image import check_quadrants, front_camera, quad

    (tmp_path / "Crate.DDS").write_bytes(dds(b"DXT1", 8, 8, quadrants("DXT1")))
    r = make_renderer((160, 120), lighting=False)
    r.textures.search_dirs = [tmp_path]
    mat = Material(diffuse=(1, 1, 1, 1), texture="crate.dds")
    cam = front_camera(2.0)
    img = r.render_image(Snapshot([Drawable(quad(-0.5, -0.5, 0.5, 0.5, material=mat))], cam, background=(0, 0, 0)))
    check_quadrants(img, cam)


def test_missing_or_broken_textures_are_drawn_untextured_with_a_warning(make_renderer, tmp_path):
    from kinema.scene import Drawable, Material, Snapshot

    from .test_image import front_camera, quad

    (tmp_path / "broken.bmp").write_bytes(b"BM not really")
    r = make_renderer((64, 48), lighting=False)
    r.textures.search_dirs = [tmp_path]
    for name in ("absent.bmp", "broken.bmp"):
        mat = Material(diffuse=(0, 1, 0, 1), texture=name)
        img = r.render_image(Snapshot([Drawable(quad(-2, -2, 2, 2, material=mat))], front_camera(), background=(0, 0, 0)))
        np.testing.assert_allclose(img[24, 32], (0, 255, 0), atol=1)
    assert any("absent.bmp" in w for w in r.textures.warnings) and any("broken.bmp" in w for w in r.textures.warnings)


def test_find_texture_resolves_windows_names(tmp_path):
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "Skin.BMP").write_bytes(b"x")
    assert find_texture("tex\\skin.bmp", [tmp_path]) == tmp_path / "tex" / "Skin.BMP"
    assert find_texture("..\\elsewhere\\SKIN.bmp", [tmp_path / "tex"]) == tmp_path / "tex" / "Skin.BMP"
    assert find_texture("nothing.bmp", [tmp_path]) is None
    assert find_texture("", [tmp_path]) is None


def test_undecodable_image_is_a_format_error(tmp_path):
    p = tmp_path / "x.png"
    p.write_bytes(b"\x89PNG broken")
    with pytest.raises(FormatError):
        load_image(p)
