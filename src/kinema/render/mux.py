"""A sound track muxed into a video being written (AAC through PyAV), aligned with its frames.

:class:`AudioMux` adds an AAC stream to an open PyAV output container and encodes the sound
piece by piece as the video grows (``write_until(t)`` after each frame, ``finish(t)`` at the end),
so audio sample 0 and video frame 0 both sit at t = 0 and the sound is cut at the video's
length (or repeated to fill it when looping). :class:`kinema.render.video.VideoWriter` uses it
for its ``audio=`` argument.
"""

from __future__ import annotations

import os
from fractions import Fraction
from typing import Any

import numpy as np

from ..audio import Sound, load_sound

__all__ = ["AudioMux", "MUX_RATE"]

MUX_RATE = 48000  # AAC at the rate every player handles; the source is resampled to it


class AudioMux:
    """The sound of ``path`` as the AAC stream of ``container`` (add it before the first packet)."""

    def __init__(self, container: Any, source: "str | os.PathLike[str] | Sound", *, loop: bool = False,
                 bitrate: int = 128_000) -> None:
        import av

        sound = source if isinstance(source, Sound) else load_sound(source, rate=MUX_RATE)
        if sound.rate != MUX_RATE:
            raise ValueError(f"AudioMux needs {MUX_RATE} Hz sound (load_sound(path, rate=MUX_RATE)), got {sound.rate}")
        channels = min(sound.channels, 2)
        self.samples = np.ascontiguousarray(sound.samples[:, :channels].T)  # (C, N) planar
        self.loop = loop
        self.layout = "mono" if channels == 1 else "stereo"
        self.container = container
        self.stream = container.add_stream("aac", rate=MUX_RATE)
        self.stream.layout = self.layout
        self.stream.bit_rate = bitrate
        self.stream.time_base = Fraction(1, MUX_RATE)
        self.written = 0  # samples handed to the encoder
        self._av = av

    def _chunk(self, start: int, n: int) -> np.ndarray:
        total = self.samples.shape[1]
        if self.loop and total:
            return self.samples[:, (start + np.arange(n)) % total]
        return self.samples[:, start:start + n]

    def write_until(self, t: float) -> None:
        """Encode the sound up to ``t`` seconds (whole AAC frames; the rest waits for the next call)."""
        target = int(round(t * MUX_RATE))
        if not self.loop:
            target = min(target, self.samples.shape[1])
        n = (target - self.written) // 1024 * 1024
        if n > 0:
            self._encode(n)

    def finish(self, t: float) -> None:
        """Encode the sound up to exactly ``t`` seconds (the video's length) and flush the encoder."""
        target = int(round(t * MUX_RATE))
        if not self.loop:
            target = min(target, self.samples.shape[1])
        if target > self.written:
            self._encode(target - self.written)
        for packet in self.stream.encode(None):
            self.container.mux(packet)

    def _encode(self, n: int) -> None:
        data = np.ascontiguousarray(self._chunk(self.written, n), dtype=np.float32)
        if data.shape[1] == 0:
            return
        frame = self._av.AudioFrame.from_ndarray(data, format="fltp", layout=self.layout)
        frame.sample_rate = MUX_RATE
        frame.pts = self.written
        frame.time_base = Fraction(1, MUX_RATE)
        self.written += data.shape[1]
        for packet in self.stream.encode(frame):
            self.container.mux(packet)
