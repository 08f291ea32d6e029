"""Automatic features that run without a script: blinking and small head motion (spec ch. 11 item 5).

- :func:`blink_demo` -- the CD demo's blink: a 300 ms triangle peaking at 1.0, every 3301 ms.
- :func:`blink_book` -- the book text's variant: every 3000 ms, lasting 1/3 s, peak 1 (its "33 ms"
  and "0 to 1 without return" are errata; this is the triangle it describes otherwise).
- :class:`BlinkSchedule` -- natural blinking: jittered intervals at a rate per minute (adults 10-20,
  x2 nervous, lower when concentrating or angry), fast close and slower open.
- :class:`HeadMotion` -- low-amplitude smoothed noise for yaw/pitch/roll (the book: "small random
  rotations, but don't over-rotate"); the demo's fixed orientation stays the mean.

All take times in ms (arrays welcome) and are deterministic for a given ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4

__all__ = ["blink_demo", "blink_book", "BlinkSchedule", "HeadMotion", "EMOTION_BLINK_RATE"]

F64 = NDArray[np.float64]

#: Blinks per minute by state (book: 10-20 normal, 3-8 concentrating, ~2x nervous, less angry).
EMOTION_BLINK_RATE: dict[str, float] = {"neutral": 15.0, "concentrating": 5.0, "nervous": 30.0, "excited": 30.0, "angry": 8.0}


def blink_demo(t_ms: ArrayLike) -> F64:
    """The demo's blink weight: ``b = t % 3301``; 0 below 3000, up to 1 at 3150, down to 0 at 3300."""
    b = np.mod(np.asarray(t_ms, dtype=np.float64), 3301.0)
    up = (b - 3000.0) / 150.0
    down = (3300.0 - b) / 150.0
    return np.where(b < 3000.0, 0.0, np.where(b <= 3150.0, up, np.clip(down, 0.0, 1.0)))


def blink_book(t_ms: ArrayLike, period: float = 3000.0, duration: float = 1000.0 / 3.0) -> F64:
    """The book text's rule: a blink every ``period`` ms lasting ``duration`` (triangle, peak 1)."""
    b = np.mod(np.asarray(t_ms, dtype=np.float64), period)
    half = duration / 2.0
    return np.clip(1.0 - np.abs(b - half) / half, 0.0, 1.0) * (b <= duration)


@dataclass
class BlinkSchedule:
    """Blinks at ``rate`` per minute with intervals jittered by ±``jitter`` (fraction), each closing
    in ``close_ms`` and opening in ``open_ms`` (eyelids shut faster than they open)."""

    rate: float = 15.0
    jitter: float = 0.5
    close_ms: float = 100.0
    open_ms: float = 200.0
    seed: int = 0
    horizon_ms: float = 600_000.0
    _starts: F64 = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.rate <= 0:
            self._starts = np.zeros(0)
            return
        mean = 60_000.0 / self.rate
        rng = np.random.default_rng(self.seed)
        n = int(self.horizon_ms / mean * 1.5) + 2
        gaps = mean * (1.0 + self.jitter * rng.uniform(-1.0, 1.0, n))
        gaps = np.maximum(gaps, self.close_ms + self.open_ms + 50.0)
        self._starts = np.cumsum(gaps) - gaps[0] * 0.5

    @classmethod
    def for_emotion(cls, emotion: str, **kw: float) -> "BlinkSchedule":
        return cls(rate=EMOTION_BLINK_RATE.get(emotion, 15.0), **kw)  # type: ignore[arg-type]

    @property
    def starts(self) -> F64:
        """Start time (ms) of each blink within the horizon (the schedule wraps after it)."""
        return self._starts[self._starts < self.horizon_ms]

    def __call__(self, t_ms: ArrayLike) -> F64:
        t = np.mod(np.asarray(t_ms, dtype=np.float64), self.horizon_ms)
        starts = self.starts
        if len(starts) == 0:
            return np.zeros(np.shape(t))
        i = np.searchsorted(starts, t, side="right") - 1
        dt = t - starts[np.maximum(i, 0)]
        dt = np.where(i >= 0, dt, np.inf)
        closing = np.clip(dt / self.close_ms, 0.0, 1.0)
        opening = np.clip(1.0 - (dt - self.close_ms) / self.open_ms, 0.0, 1.0)
        return np.where(dt <= self.close_ms, closing, opening)


@dataclass
class HeadMotion:
    """Yaw/pitch/roll offsets (radians) of low-pass noise, at most ``amplitude`` on each axis.

    Each axis sums three sines of incommensurate periods (``periods_ms``) with random phases and
    weights normalised so the sum never exceeds ``amplitude``; ``base`` is the rest orientation
    (the demo's yaw 0.191017, pitch -0.1, roll 0).
    """

    amplitude: tuple[float, float, float] = (0.05, 0.03, 0.02)
    base: tuple[float, float, float] = (0.191017, -0.1, 0.0)
    periods_ms: tuple[float, float, float] = (2900.0, 4700.0, 7300.0)
    seed: int = 0

    def angles(self, t_ms: ArrayLike) -> F64:
        """``(..., 3)`` yaw, pitch, roll at each time."""
        t = np.asarray(t_ms, dtype=np.float64)[..., None, None]
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0, 2 * np.pi, (3, 3))
        w = rng.uniform(0.5, 1.0, (3, 3))
        w /= w.sum(axis=1, keepdims=True)
        per = np.asarray(self.periods_ms)[None, :] * rng.uniform(0.8, 1.25, (3, 3))
        s = (w * np.sin(2 * np.pi * t / per + phase)).sum(axis=-1)
        return np.asarray(self.base) + np.asarray(self.amplitude) * s

    def matrix(self, t_ms: float) -> F64:
        """D3DX ``YawPitchRoll`` rotation (roll, then pitch, then yaw; row vectors) at ``t_ms``."""
        yaw, pitch, roll = (float(a) for a in self.angles(t_ms))
        return yaw_pitch_roll(yaw, pitch, roll)


def yaw_pitch_roll(yaw: float, pitch: float, roll: float) -> F64:
    """``D3DXMatrixRotationYawPitchRoll``: roll about Z, then pitch about X, then yaw about Y."""
    return mat4.rotation_z(roll) @ mat4.rotation_x(pitch) @ mat4.rotation_y(yaw)
