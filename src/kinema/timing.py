"""Time for time-based motion: clocks, a fixed-step accumulator, unit conversions.

Seconds (float) are kinema's time unit. The book counts milliseconds (``timeGetTime``) and .X
animations count *ticks*; the helpers below convert. Anything that moves over time takes a
:class:`Clock`, so tests and offline rendering drive time with a :class:`ManualClock` and get
the same frames on every run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Clock",
    "RealClock",
    "ManualClock",
    "FixedStep",
    "AudioClock",
    "FrameClock",
    "ms_to_seconds",
    "seconds_to_ms",
    "ticks_to_seconds",
    "seconds_to_ticks",
    "calc_movement",
    "DEFAULT_TICKS_PER_SECOND",
    "LOOP_MODES",
    "bound_ticks",
    "loop_mode",
]

#: Ticks per second assumed when an .X file has no ``AnimTicksPerSecond``: the book's unit, ms.
#: (D3DX's own loader is often said to assume 4800; ``kinema.load(..., ticks_per_second=4800)``
#: reproduces that. See docs/differences.md.)
DEFAULT_TICKS_PER_SECOND = 1000.0


@runtime_checkable
class Clock(Protocol):
    """Anything with ``now()`` in seconds, monotonic."""

    def now(self) -> float: ...


class RealClock:
    """Wall-clock time in seconds since construction (``time.perf_counter``), optionally scaled."""

    def __init__(self, speed: float = 1.0) -> None:
        self._start = time.perf_counter()
        self.speed = speed

    def now(self) -> float:
        return (time.perf_counter() - self._start) * self.speed


class ManualClock:
    """A clock that only moves when told: for tests and frame-exact offline rendering."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> float:
        """Move forward by ``dt`` seconds (must be ≥ 0); returns the new time."""
        if dt < 0:
            raise ValueError(f"ManualClock.advance: dt must be >= 0, got {dt}")
        self._t += float(dt)
        return self._t

    def set(self, t: float) -> None:
        self._t = float(t)


class AudioClock:
    """A clock whose time *is* an audio position: ``source.position()`` in seconds.

    ``source`` is anything with ``position()`` -- a :class:`kinema.audio.Playback` (the device's
    position while playing, real time on the null sink) or a :class:`FrameClock` offline. Video
    textures, phoneme players and demos read this clock, so picture and sound stay together.
    """

    def __init__(self, source: "_Positioned") -> None:
        self.source = source

    def now(self) -> float:
        return float(self.source.position())


class FrameClock:
    """Offline time: ``frame / fps`` (what an MP4 frame shows, and where its muxed audio is)."""

    def __init__(self, fps: float, frame: int = 0) -> None:
        if not fps > 0:
            raise ValueError(f"FrameClock: fps must be > 0, got {fps}")
        self.fps = float(fps)
        self.frame = int(frame)

    def now(self) -> float:
        return self.frame / self.fps

    position = now  # an audio source too: offline, the audio position is the frame's time

    def step(self, n: int = 1) -> float:
        """Advance ``n`` frames; returns the new time."""
        self.frame += int(n)
        return self.now()


class _Positioned(Protocol):
    def position(self) -> float: ...


@dataclass
class FixedStep:
    """Fixed-timestep accumulator: simulations step at ``dt`` whatever the frame rate.

    ``n = acc.advance(frame_time)`` returns how many steps to run now (at most ``max_steps``;
    time beyond that is dropped so a slow frame cannot spiral). ``acc.alpha`` is the fraction of
    a step left over, for interpolating the rendered state between the last two steps.
    """

    dt: float
    max_steps: int = 8
    accumulator: float = field(default=0.0)
    steps_taken: int = field(default=0)
    dropped: float = field(default=0.0)

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ValueError(f"FixedStep: dt must be > 0, got {self.dt}")

    def advance(self, elapsed: float) -> int:
        self.accumulator += max(0.0, float(elapsed))
        # Tolerate float noise so 4 × (1/240) of elapsed time gives 4 steps, not 3.
        n = int((self.accumulator + 1e-9 * self.dt) // self.dt)
        if n > self.max_steps:
            self.dropped += (n - self.max_steps) * self.dt
            n = self.max_steps
        self.accumulator = max(0.0, self.accumulator - n * self.dt)
        self.steps_taken += n
        return n

    @property
    def alpha(self) -> float:
        return min(1.0, self.accumulator / self.dt)


def ms_to_seconds(ms: float) -> float:
    return ms / 1000.0


def seconds_to_ms(s: float) -> float:
    return s * 1000.0


def ticks_to_seconds(ticks: float, ticks_per_second: float | None = None) -> float:
    tps = DEFAULT_TICKS_PER_SECOND if ticks_per_second is None else ticks_per_second
    return ticks / tps


def seconds_to_ticks(seconds: float, ticks_per_second: float | None = None) -> float:
    tps = DEFAULT_TICKS_PER_SECOND if ticks_per_second is None else ticks_per_second
    return seconds * tps


def calc_movement(elapsed_ms: float, units_per_second: float) -> float:
    """The book's ``CalcMovement``: distance covered in ``elapsed_ms`` at ``units_per_second``."""
    return units_per_second / 1000.0 * elapsed_ms


# Loop bounds shared by skeletal clips (kinema.anim) and morph sets (kinema.morph).
LoopMode = Literal["book", "repeat", "pingpong", "clamp", "once"]
LOOP_MODES: tuple[str, ...] = ("book", "repeat", "pingpong", "clamp", "once")


def loop_mode(loop: bool | str) -> str:
    """Normalise a ``loop`` argument: ``True`` is the book's looping, ``False`` its clamp at the end."""
    if loop is True:
        return "book"
    if loop is False or loop is None:
        return "clamp"
    if loop not in LOOP_MODES:
        raise ValueError(f"unknown loop mode {loop!r} (expected one of {', '.join(LOOP_MODES)} or a bool)")
    return str(loop)


def bound_ticks(ticks: ArrayLike, length: float, loop: bool | str = True) -> NDArray[np.float64]:
    """Map a time in ticks into ``[0, length]`` for a clip of ``length`` ticks.

    ``"book"`` (``loop=True``): unchanged up to ``length``, then ``T mod (length + 1)`` -- the CD
    code, where ``length + 1`` maps to 0 and nothing interpolates from the last key back to the
    first. ``"clamp"``/``"once"`` (``loop=False``): held at ``length``. ``"repeat"``: period
    ``length``. ``"pingpong"``: forwards then backwards, period ``2 · length``. Negative times clamp
    to 0 except for ``repeat``/``pingpong``, which wrap.
    """
    mode = loop_mode(loop)
    t = np.asarray(ticks, dtype=np.float64)
    L = float(length)
    if L <= 0:
        return np.zeros_like(t)
    if mode == "book":
        t = np.maximum(t, 0.0)
        return np.where(t > L, np.mod(t, L + 1.0), t)
    if mode in ("clamp", "once"):
        return np.clip(t, 0.0, L)
    if mode == "repeat":
        return np.mod(t, L)
    u = np.mod(t, 2.0 * L)
    return np.where(u > L, 2.0 * L - u, u)
