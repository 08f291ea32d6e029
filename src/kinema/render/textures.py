"""Textures: the image files .X materials name (BMP, DDS with DXT1/3/5, TGA, PNG, JPEG) and
in-memory ``Material.image`` arrays, decoded with Pillow and uploaded once per context.

Images are kept top row first, as files store them; GL texture row 0 is then the image's top,
which is exactly where D3D texture coordinate ``v = 0`` points -- no flip is needed.
"""

from __future__ import annotations

import os
import weakref
from pathlib import Path, PureWindowsPath
from typing import Iterable

import moderngl
import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError
from ..scene import Material
from .context import SOFTWARE_RENDERERS, software_rasterizer

__all__ = ["load_image", "find_texture", "TextureCache", "default_anisotropy", "SOFTWARE_RENDERERS", "HARDWARE_ANISOTROPY"]

U8 = NDArray[np.uint8]

#: Anisotropic filtering used on a GPU when none is asked for.
HARDWARE_ANISOTROPY = 8.0


def default_anisotropy(ctx: moderngl.Context) -> float:
    """The anisotropy to use when none is asked for: 8 on a GPU, 1 (off) on a CPU rasteriser.

    llvmpipe filters anisotropically by scanning every texel of the pixel footprint's bounding
    box (Heckbert's EWA): on the CD's Tiny it costs 1.4-4x the frame time of trilinear filtering
    (docs/rendering.md), for sharper ground planes at grazing angles only.
    """
    return 1.0 if software_rasterizer(ctx) else HARDWARE_ANISOTROPY


def load_image(path: str | os.PathLike[str]) -> U8:
    """An image file as ``(H, W, 4)`` RGBA uint8, top row first (Pillow decodes DXT1/3/5 DDS too)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            rgba = im.convert("RGBA")
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise FormatError(f"cannot decode image ({e})", path=path) from None
    return np.asarray(rgba, dtype=np.uint8).copy()


def find_texture(name: str, search_dirs: Iterable[str | os.PathLike[str]]) -> Path | None:
    """Where the texture ``name`` (as written in a file: maybe ``..\\tex\\a.bmp``) is on disk.

    Each folder is tried with the name's relative path, then its bare file name; matching is
    case-insensitive on the file name (files written on Windows).
    """
    if not name:
        return None
    rel = Path(*PureWindowsPath(name.replace("/", "\\")).parts) if "\\" in name or "/" in name else Path(name)
    if rel.is_absolute() and rel.is_file():
        return rel
    for d in search_dirs:
        d = Path(d)
        for cand in (d / rel, d / rel.name):
            if cand.is_file():
                return cand
            parent = cand.parent
            if parent.is_dir():
                low = cand.name.lower()
                for q in parent.iterdir():
                    if q.name.lower() == low and q.is_file():
                        return q
    return None


class TextureCache:
    """GL textures for materials, made on first use; missing or broken files give ``None`` once."""

    def __init__(self, ctx: moderngl.Context, search_dirs: Iterable[str | os.PathLike[str]] = (), anisotropy: float = 1.0) -> None:
        self.ctx = ctx
        self.anisotropy = float(anisotropy)
        self.search_dirs = [Path(d) for d in search_dirs]
        self._by_material: "weakref.WeakKeyDictionary[Material, moderngl.Texture | None]" = weakref.WeakKeyDictionary()
        self._by_path: dict[Path, moderngl.Texture | None] = {}
        self.warnings: list[str] = []

    def upload(self, image: U8, *, mipmaps: bool = True) -> moderngl.Texture:
        """An ``(H, W, 3|4)`` uint8 image (top row first) as a repeating texture: trilinear mipmapped
        (plus anisotropic filtering when the cache's ``anisotropy`` > 1), or plain linear."""
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] not in (3, 4) or img.dtype != np.uint8:
            raise FormatError(f"texture image must be (H, W, 3|4) uint8, got {img.shape} {img.dtype}")
        if img.shape[2] == 3:
            img = np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)
        h, w = img.shape[:2]
        tex = self.ctx.texture((w, h), 4, np.ascontiguousarray(img).tobytes())
        tex.repeat_x = tex.repeat_y = True
        if mipmaps:
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            if self.anisotropy > 1.0:
                try:
                    tex.anisotropy = self.anisotropy
                except Exception:  # pragma: no cover - extension missing
                    pass
        else:
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        return tex

    def _file(self, path: Path) -> moderngl.Texture | None:
        if path not in self._by_path:
            try:
                self._by_path[path] = self.upload(load_image(path))
            except (FormatError, OSError) as e:
                self.warnings.append(f"texture {path}: {e}")
                self._by_path[path] = None
        return self._by_path[path]

    def get(self, material: Material) -> moderngl.Texture | None:
        """The material's texture: its in-memory ``image``, its ``texture_path``, or its name found on disk."""
        if material in self._by_material:
            return self._by_material[material]
        tex: moderngl.Texture | None = None
        if material.image is not None:
            tex = self.upload(material.image)
        elif material.texture_path is not None and Path(material.texture_path).is_file():
            tex = self._file(Path(material.texture_path))
        elif material.texture:
            path = find_texture(material.texture, self.search_dirs)
            if path is None:
                self.warnings.append(f"texture {material.texture!r} not found (material {material.name!r}); drawn untextured")
            else:
                tex = self._file(path)
        self._by_material[material] = tex
        return tex
