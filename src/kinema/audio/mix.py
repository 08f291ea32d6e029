"""Building one sound track from several sounds placed in time (music, engine loops, hit effects).

``mix([(0.0, engine, True), (1.25, hit), (3.0, hit)], duration=6.0)`` returns one :class:`Sound`:
each entry ``(start seconds, sound[, loop])`` is resampled to the mix's rate and channel count
(mono spreads to every channel; more channels than the mix keep the first ones), added in at its
start sample (a looping one repeats to the end), and the sum is clipped to [-1, 1]. Write it with
:func:`~kinema.audio.write_wav` and return the path from ``Demo.audio_track()``: the window plays
it and ``--headless`` videos carry it.
"""

from __future__ import annotations

from typing import Sequence, Union

import numpy as np

from .decode import Sound

__all__ = ["mix", "resample"]

Entry = Union[tuple[float, Sound], tuple[float, Sound, bool]]


def resample(sound: Sound, rate: int) -> Sound:
    """Linear-interpolation resampling (for mixing effects; use ``load_sound(path, rate=...)`` for files)."""
    if sound.rate == rate or sound.frames == 0:
        return sound
    n = int(round(sound.frames * rate / sound.rate))
    x = np.arange(n) * (sound.rate / rate)
    src = np.arange(sound.frames)
    out = np.stack([np.interp(x, src, sound.samples[:, c]) for c in range(sound.channels)], axis=1)
    return Sound(out.astype(np.float32), int(rate))


def mix(entries: Sequence[Entry], duration: float, *, rate: int = 48000, channels: int = 2) -> Sound:
    """The sum of ``entries`` over ``[0, duration)`` seconds (see the module docstring)."""
    total = max(0, int(round(duration * rate)))
    out = np.zeros((total, channels), np.float64)
    for entry in entries:
        start, sound = float(entry[0]), entry[1]
        loop = bool(entry[2]) if len(entry) > 2 else False  # type: ignore[misc]
        s = resample(sound, rate).samples
        if s.shape[1] == 1:
            s = np.repeat(s, channels, axis=1)
        elif s.shape[1] < channels:
            s = np.concatenate([s, np.repeat(s[:, -1:], channels - s.shape[1], axis=1)], axis=1)
        s = s[:, :channels]
        a = int(round(start * rate))
        if len(s) == 0 or a >= total:
            continue
        if a < 0:  # started before the track: its later part is heard
            s = s[-a:] if not loop else np.roll(s, a, axis=0)
            a = 0
        n = total - a
        if loop:
            reps = -(-n // len(s))
            s = np.tile(s, (reps, 1))
        k = min(n, len(s))
        out[a:a + k] += s[:k]
    return Sound(np.clip(out, -1.0, 1.0).astype(np.float32), int(rate))
