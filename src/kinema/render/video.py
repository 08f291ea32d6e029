"""Writing pictures: PNG (and other stills), MP4 (H.264 through PyAV), animated GIF, contact sheets.

Frames are ``(H, W, 3)`` uint8 arrays, top row first (what :meth:`Renderer.read` returns).
"""

from __future__ import annotations

import math
import os
from fractions import Fraction
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..audio import load_sound
from .mux import MUX_RATE, AudioMux

__all__ = ["VIDEO_SUFFIXES", "IMAGE_SUFFIXES", "VideoWriter", "write_image", "write_video", "contact_sheet", "output_kind"]

U8 = NDArray[np.uint8]
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".gif")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".tif", ".tiff", ".webp")


def output_kind(path: str | os.PathLike[str]) -> str:
    """``'video'`` or ``'image'`` from the file name, or an InputError naming what is supported."""
    suffix = Path(path).suffix.lower()
    if suffix in VIDEO_SUFFIXES:
        return "video"
    if suffix in IMAGE_SUFFIXES:
        return "image"
    raise InputError(f"cannot tell what to write from the name {str(path)!r}",
                     expected="an output ending in .mp4, .gif or .png (also .mkv, .mov, .jpg, .bmp, .webp)")


def write_image(path: str | os.PathLike[str], image: U8) -> Path:
    """Save one picture; the format follows the suffix (PNG unless told otherwise)."""
    from PIL import Image

    path = Path(path)
    img = np.asarray(image, dtype=np.uint8)
    mode = "RGBA" if img.ndim == 3 and img.shape[2] == 4 else "RGB"
    pil = Image.fromarray(img, mode)
    if path.suffix.lower() in (".jpg", ".jpeg") and mode == "RGBA":
        pil = pil.convert("RGB")
    if path.suffix.lower() == ".png":
        pil.save(path, optimize=True)
    else:
        pil.save(path)
    return path


class VideoWriter:
    """Append frames to ``path``: H.264 MP4/MKV/MOV through PyAV, or an animated GIF through Pillow.

    ``size`` is ``(width, height)``; H.264 in yuv420p needs both even. Use as a context manager,
    or call :meth:`close` to finish the file.

    ``audio`` (a sound file FFmpeg reads) is muxed as AAC: its sample 0 at the first frame's time,
    cut at the video's length, repeated to fill it when ``audio_loop``. A GIF has no sound track:
    ``audio`` is ignored there.
    """

    def __init__(self, path: str | os.PathLike[str], fps: float, size: tuple[int, int], *, crf: int = 20,
                 preset: str = "medium", audio: str | os.PathLike[str] | None = None, audio_loop: bool = False) -> None:
        self.path = Path(path)
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self.frames = 0
        suffix = self.path.suffix.lower()
        if suffix not in VIDEO_SUFFIXES:
            raise InputError(f"not a video file name: {str(path)!r}", expected="a name ending in .mp4, .mkv, .mov or .gif")
        if self.fps <= 0:
            raise InputError(f"bad frame rate {fps}", expected="a positive number")
        self.gif = suffix == ".gif"
        self._gif_frames: list = []
        self._container = None
        self._audio: AudioMux | None = None
        if not self.gif:
            w, h = self.size
            if w % 2 or h % 2:
                raise InputError(f"H.264 video needs an even width and height, got {w}x{h}", expected="e.g. 640x480")
            import av

            # the sound is decoded first: a bad audio file must fail before the video file exists
            sound = None if audio is None else load_sound(audio, rate=MUX_RATE)
            self._container = av.open(str(self.path), mode="w")
            rate = Fraction(self.fps).limit_denominator(1001)
            self._stream = self._container.add_stream("libx264", rate=rate)
            self._stream.width, self._stream.height = w, h
            self._stream.pix_fmt = "yuv420p"
            self._stream.options = {"crf": str(crf), "preset": preset}
            # -- sound track (kinema.render.mux) --
            self._audio = None if sound is None else AudioMux(self._container, sound, loop=audio_loop)

    def write(self, frame: U8) -> None:
        img = np.asarray(frame, dtype=np.uint8)[..., :3]
        if (img.shape[1], img.shape[0]) != self.size:
            raise ValueError(f"frame is {img.shape[1]}x{img.shape[0]}, video is {self.size[0]}x{self.size[1]}")
        if self.gif:
            from PIL import Image

            self._gif_frames.append(Image.fromarray(np.ascontiguousarray(img), "RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
        else:
            import av

            vf = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
            assert self._container is not None
            for packet in self._stream.encode(vf):
                self._container.mux(packet)
        self.frames += 1
        if not self.gif and self._audio is not None:
            self._audio.write_until(self.frames / self.fps)

    def close(self) -> Path:
        if self.gif:
            if self._gif_frames:
                ms = max(20, int(round(1000.0 / self.fps / 10.0)) * 10)  # GIF delays are in 1/100 s
                first, rest = self._gif_frames[0], self._gif_frames[1:]
                first.save(self.path, save_all=True, append_images=rest, duration=ms, loop=0, optimize=False, disposal=1)
                self._gif_frames = []
        elif self._container is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
            if self._audio is not None:
                self._audio.finish(self.frames / self.fps)
            self._container.close()
            self._container = None
        return self.path

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, *exc: object) -> None:
        self.close()
        if exc_type is not None and self.path.exists():
            self.path.unlink()  # a half-written file is worse than none


def write_video(path: str | os.PathLike[str], frames: Iterable[U8], fps: float, size: tuple[int, int] | None = None) -> Path:
    """Write all ``frames`` to ``path`` (MP4/GIF)."""
    it = iter(frames)
    first = next(it)
    size = size or (first.shape[1], first.shape[0])
    with VideoWriter(path, fps, size) as w:
        w.write(first)
        for f in it:
            w.write(f)
    return Path(path)


def contact_sheet(images: Sequence[U8], labels: Sequence[str] | None = None, *, cols: int | None = None,
                  pad: int = 6, background: tuple[int, int, int] = (28, 28, 32), max_width: int = 1600) -> U8:
    """A grid of pictures (same size) with an optional label under each, scaled to ``max_width``."""
    from PIL import Image, ImageDraw

    from .text import font

    if not images:
        raise ValueError("contact sheet of no images")
    n = len(images)
    cols = cols or max(1, math.ceil(math.sqrt(n * 4 / 3) * 0.9))
    cols = min(cols, n)
    rows = math.ceil(n / cols)
    h0, w0 = images[0].shape[:2]
    scale = min(1.0, (max_width - pad * (cols + 1)) / (cols * w0))
    w, h = max(1, int(w0 * scale)), max(1, int(h0 * scale))
    fnt = font(12)
    label_h = 18 if labels else 0
    sheet = Image.new("RGB", (cols * w + (cols + 1) * pad, rows * (h + label_h) + (rows + 1) * pad), background)
    draw = ImageDraw.Draw(sheet)
    for i, img in enumerate(images):
        r, c = divmod(i, cols)
        x, y = pad + c * (w + pad), pad + r * (h + label_h + pad)
        tile = Image.fromarray(np.asarray(img, np.uint8)[..., :3], "RGB")
        if (w, h) != (w0, h0):
            tile = tile.resize((w, h), Image.Resampling.LANCZOS)
        sheet.paste(tile, (x, y))
        if labels:
            draw.text((x + 2, y + h + 2), labels[i], font=fnt, fill=(220, 220, 220))
    return np.asarray(sheet, dtype=np.uint8).copy()
