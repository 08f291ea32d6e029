"""Decoding sound files into one float32 array with PyAV (any format FFmpeg reads).

``load_sound(path)`` returns a :class:`Sound`: ``samples`` is ``(N, channels)`` float32 in
[-1, 1], ``rate`` samples per second. ``load_sound(path, rate=48000, channels=2)`` resamples.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["Sound", "load_sound", "tone"]

F32 = NDArray[np.float32]


@dataclass(frozen=True)
class Sound:
    """Decoded PCM: ``samples`` ``(N, C)`` float32, ``rate`` Hz."""

    samples: F32
    rate: int

    @property
    def channels(self) -> int:
        return int(self.samples.shape[1])

    @property
    def frames(self) -> int:
        return int(self.samples.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.frames / float(self.rate)


def _layout(channels: int) -> str:
    return {1: "mono", 2: "stereo"}.get(channels, f"{channels}c")


def load_sound(path: str | os.PathLike[str], *, rate: int | None = None, channels: int | None = None) -> Sound:
    """Decode the first audio stream of ``path`` (optionally resampled to ``rate``/``channels``).

    A missing file, a file without audio or undecodable data is an :class:`InputError`.
    """
    import av

    p = Path(path)
    if not p.is_file():
        raise InputError("sound file not found", path=p)
    try:
        container = av.open(str(p), metadata_errors="replace")  # a damaged header's tags are not UTF-8
    except (av.FFmpegError, OSError) as e:
        raise InputError(f"cannot open sound file ({e})", path=p, expected="a sound file FFmpeg reads (.wav, .mp3, .ogg ...)") from None
    with container:
        streams = container.streams.audio
        if not streams:
            raise InputError("file has no audio stream", path=p)
        stream = streams[0]
        if stream.codec_context is None:  # FFmpeg found a stream but has no decoder for its codec
            raise InputError("the audio stream's codec cannot be decoded", path=p, expected="a sound file FFmpeg decodes (.wav, .mp3, .ogg ...)")
        src_channels = stream.codec_context.channels or 1
        out_rate = int(rate or stream.codec_context.sample_rate or stream.rate or 44100)
        out_channels = int(channels or src_channels)
        resampler = av.AudioResampler(format="flt", layout=_layout(out_channels), rate=out_rate)
        chunks: list[np.ndarray] = []
        try:
            for frame in container.decode(stream):
                for out in resampler.resample(frame):
                    chunks.append(out.to_ndarray().reshape(-1, out_channels))
            for out in resampler.resample(None):
                chunks.append(out.to_ndarray().reshape(-1, out_channels))
        except av.FFmpegError as e:
            if not chunks:
                raise InputError(f"cannot decode sound ({e})", path=p) from None
            # keep what decoded before the damage (a truncated file still plays its start)
    data = np.concatenate(chunks, axis=0) if chunks else np.zeros((0, out_channels), np.float32)
    return Sound(np.ascontiguousarray(data, dtype=np.float32), out_rate)


def tone(freq: float = 440.0, duration: float = 1.0, rate: int = 48000, channels: int = 1, amplitude: float = 0.5) -> Sound:
    """A sine tone (for tests and examples)."""
    n = int(round(duration * rate))
    s = (amplitude * np.sin(2 * np.pi * freq * np.arange(n) / rate)).astype(np.float32)
    return Sound(np.repeat(s[:, None], channels, axis=1), int(rate))


def write_wav(path: str | os.PathLike[str], sound: Sound) -> Path:
    """Write ``sound`` as 16-bit PCM WAV (standard library ``wave``)."""
    import wave

    p = Path(path)
    pcm = (np.clip(sound.samples, -1.0, 1.0) * 32767.0).round().astype("<i2")
    with wave.open(str(p), "wb") as w:
        w.setnchannels(sound.channels)
        w.setsampwidth(2)
        w.setframerate(sound.rate)
        w.writeframes(pcm.tobytes())
    return p


__all__ += ["write_wav"]
