"""Playing a :class:`~kinema.audio.decode.Sound`: on the sound device (sounddevice) or a null sink.

``play(sound, loop=True)`` starts it and returns a :class:`Playback`; its :meth:`~Playback.position`
is the audio position in seconds -- monotonic, counting loops (``offset()`` is the place within the
file) -- so ``kinema.timing.AudioClock(playback)`` makes a clock that *is* the sound.

Sinks: ``"device"`` (PortAudio through sounddevice; the position is the sample at the DAC, from the
stream's own timing), ``"null"`` (no sound; the position advances with real time, so a machine
without an audio device behaves the same), ``"auto"`` (the device if one exists, else null; the
environment variable ``KINEMA_AUDIO=null`` forces null).
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import numpy as np

from ..errors import InputError
from .decode import Sound

__all__ = ["Playback", "play", "SINKS", "device_available"]

SINKS = ("auto", "device", "null")


def device_available() -> bool:
    """True when PortAudio has a default output device."""
    try:
        import sounddevice as sd

        sd.query_devices(kind="output")
        return True
    except Exception:  # no PortAudio library, no device, no server
        return False


class Playback:
    """One sound playing from position 0 (``start=False`` waits for :meth:`resume`)."""

    def __init__(self, sound: Sound, *, loop: bool = False, sink: str = "auto", start: bool = True) -> None:
        if sink not in SINKS:
            raise InputError(f"bad audio sink {sink!r}", expected=" or ".join(SINKS))
        auto = sink == "auto"
        if auto:
            sink = "null" if os.environ.get("KINEMA_AUDIO", "").lower() == "null" or not device_available() else "device"
        self.sound = sound
        self.loop = bool(loop)
        self.backend = sink
        self._lock = threading.Lock()
        self._playing = False
        # null sink: position = _base + (perf_counter() - _since) while playing
        self._base = 0.0
        self._since = 0.0
        # device sink: frames handed to PortAudio so far, and the DAC time of the last block
        self._cursor = 0
        self._block: tuple[int, float] | None = None
        self._stream: Any = None
        if sink == "device":
            try:
                self._open_device()
            except InputError:
                if not auto:
                    raise
                self.backend = "null"  # a device that refuses the stream: play silently, same clock
        if start:
            self.resume()

    # -- device ---------------------------------------------------------------------------
    def _open_device(self) -> None:
        try:
            import sounddevice as sd

            self._stream = sd.OutputStream(samplerate=self.sound.rate, channels=self.sound.channels, dtype="float32",
                                           callback=self._callback)
        except Exception as e:  # no PortAudio, no device, a rate the device refuses
            raise InputError(f"cannot open the audio device ({e})", expected="a sound card, or sink='null'/'auto'") from None

    def _callback(self, outdata: np.ndarray, frames: int, time_info: Any, status: Any) -> None:
        with self._lock:
            start = self._cursor
            self._block = (start, float(time_info.outputBufferDacTime))
            self._cursor = start + frames
        outdata[:] = self._samples(start, frames)

    def _samples(self, start: int, frames: int) -> np.ndarray:
        """``frames`` samples from audio frame ``start`` (wrapping when looping, silence past the end)."""
        s = self.sound.samples
        n = len(s)
        out = np.zeros((frames, self.sound.channels), np.float32)
        if n == 0:
            return out
        if self.loop:
            idx = (start + np.arange(frames)) % n
            return s[idx]
        if start < n:
            k = min(frames, n - start)
            out[:k] = s[start:start + k]
        return out

    # -- the clock ------------------------------------------------------------------------
    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def finished(self) -> bool:
        """True once a non-looping sound has played to its end."""
        return not self.loop and self.position() >= self.sound.duration

    def position(self) -> float:
        """Seconds of audio played since position 0 (counting loops; stops at the end unless looping)."""
        if self.backend == "null":
            t = self._base + (time.perf_counter() - self._since if self._playing else 0.0)
        else:
            with self._lock:
                block, cursor = self._block, self._cursor
            if block is None:
                t = cursor / self.sound.rate
            else:
                start, dac = block
                now = self._stream.time if self._playing else dac
                t = min(cursor, max(0.0, start + (now - dac) * self.sound.rate)) / self.sound.rate
        return t if self.loop else min(t, self.sound.duration)

    def offset(self) -> float:
        """Position within the file in seconds (``position()`` modulo the length when looping)."""
        d = self.sound.duration
        t = self.position()
        return (t % d) if (self.loop and d > 0) else t

    # -- control --------------------------------------------------------------------------
    def pause(self) -> None:
        if not self._playing:
            return
        t = self.position()
        self._playing = False
        self._base = t
        if self._stream is not None:
            self._stream.stop()
            self._set_cursor(t)

    def resume(self) -> None:
        if self._playing:
            return
        self._since = time.perf_counter()
        self._playing = True
        if self._stream is not None:
            self._stream.start()

    def seek(self, t: float) -> None:
        """Jump to ``t`` seconds (position and clock both move there)."""
        t = max(0.0, float(t))
        self._base = t
        self._since = time.perf_counter()
        if self._stream is not None:
            self._set_cursor(t)

    def _set_cursor(self, t: float) -> None:
        with self._lock:
            self._cursor = int(round(t * self.sound.rate))
            self._block = None

    def close(self) -> None:
        """Stop and release the device."""
        self.pause()
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def __enter__(self) -> "Playback":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def play(sound: Sound, *, loop: bool = False, sink: str = "auto") -> Playback:
    """Start playing ``sound`` now; see :class:`Playback`."""
    return Playback(sound, loop=loop, sink=sink)
