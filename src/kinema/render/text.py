"""Text as an RGBA image (Pillow's built-in font): help lines and labels drawn as textured quads."""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

__all__ = ["text_image", "font"]


@functools.lru_cache(maxsize=8)
def font(size: int = 13):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def _fit(line: str, fnt, max_width: int) -> str:
    if fnt.getlength(line) <= max_width:
        return line
    while line and fnt.getlength(line + "…") > max_width:
        line = line[:-1]
    return line + "…"


def _wrap(text: str, fnt, max_width: int, wrap: bool = True) -> list[str]:
    if not wrap:
        return [_fit(t, fnt, max_width) for t in text.split("\n")]
    lines: list[str] = []
    for para in text.split("\n"):
        body = para.lstrip(" ")
        indent = para[: len(para) - len(body)]  # leading spaces are kept (indented listings)
        cur = indent
        for w in body.split(" "):
            cand = cur + w if cur == indent else cur + " " + w
            if cur != indent and fnt.getlength(cand) > max_width:
                lines.append(cur)
                cur = indent + w  # continuation lines keep the indent
            else:
                cur = cand
        lines.append(cur)
    return lines


def text_image(
    text: str, *, max_width: int = 10_000, scale: int = 1, color=(255, 255, 255, 255), box=(0, 0, 0, 150), pad: int = 4,
    wrap: bool = True,
) -> NDArray[np.uint8]:
    """White text on a translucent dark box, ``(H, W, 4)`` uint8, wrapped (or cut) to ``max_width`` pixels."""
    from PIL import Image, ImageDraw

    fnt = font(13 * scale)
    lines = _wrap(text, fnt, max_width - 2 * pad, wrap)
    asc, desc = fnt.getmetrics() if hasattr(fnt, "getmetrics") else (11, 3)
    line_h = asc + desc + 2
    w = int(max(fnt.getlength(t) for t in lines)) + 2 * pad
    w = max(1, min(w, max_width))
    h = line_h * len(lines) + 2 * pad
    img = Image.new("RGBA", (w, h), box)
    draw = ImageDraw.Draw(img)
    for i, t in enumerate(lines):
        draw.text((pad, pad + i * line_h), t, font=fnt, fill=color)
    return np.asarray(img, dtype=np.uint8).copy()
