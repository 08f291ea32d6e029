"""Playback: actions and a mixer (after three.js ``AnimationMixer``/``AnimationAction``).

An :class:`Action` plays one clip: its own clock (``time`` in seconds, advanced by
``dt · time_scale · mixer.time_scale``), a loop mode, a weight, fades, a blend mode (normal or
additive) and an optional per-joint mask. The :class:`Mixer` advances all actions, reports
``loop``/``finished`` :class:`Event` s, and blends the actions into a :class:`~.animator.Pose`:
normal actions with :func:`~.blending.blend_normalized` (weights per joint normalised above 1,
the rest pose filling in below 1), then additive actions on top.

Loop modes: ``"repeat"`` (period = clip duration), ``"pingpong"``, ``"once"`` (stops and drops
out when done, unless ``clamp_when_finished``), ``"clamp"`` (once, holding the last pose), and
``"book"`` (the book's bound: period ``length + 1`` ticks, spec ch04-06 §5.6). ``repetitions``
limits repeat/pingpong/book.

>>> mixer = Mixer(SceneAnimator(scene))                   # doctest: +SKIP
>>> walk = mixer.clip_action("walk").play()
>>> wave = mixer.clip_action("wave")
>>> walk.cross_fade_to(wave, 0.5)
>>> events = mixer.update(1 / 60); pose = mixer.pose()
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .animator import Pose, SceneAnimator
from .blending import Layer, blend_additive, blend_normalized
from .sampling import Clip, bound_ticks

__all__ = ["Action", "Mixer", "Event", "PLAYBACK_LOOPS"]

PLAYBACK_LOOPS = ("repeat", "pingpong", "once", "clamp", "book")
_BOUND = {"repeat": "repeat", "pingpong": "pingpong", "once": "clamp", "clamp": "clamp", "book": "book"}


@dataclass(frozen=True)
class Event:
    """``type`` is ``"loop"`` or ``"finished"``; ``time`` is the mixer time it happened in this update."""

    type: str
    action: "Action"
    time: float
    loop: int = 0


@dataclass(eq=False)
class _Ramp:
    start: float
    duration: float
    v0: float
    v1: float

    def value(self, now: float) -> tuple[float, bool]:
        u = 1.0 if self.duration <= 0 else min(max((now - self.start) / self.duration, 0.0), 1.0)
        return self.v0 + (self.v1 - self.v0) * u, u >= 1.0


@dataclass(eq=False)
class Action:
    """Playback state of one clip in a :class:`Mixer` (create with :meth:`Mixer.clip_action`)."""

    mixer: "Mixer"
    clip: Clip
    loop: str = "repeat"
    repetitions: float = math.inf
    clamp_when_finished: bool = False
    weight: float = 1.0
    time_scale: float = 1.0
    blend: Literal["normal", "additive"] = "normal"
    mask: NDArray[np.float64] | None = None
    time: float = 0.0
    enabled: bool = True
    paused: bool = False
    running: bool = False
    finished: bool = False
    loops_done: int = 0
    _fade: _Ramp | None = field(default=None, repr=False)
    _warp: _Ramp | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.loop not in PLAYBACK_LOOPS:
            raise ValueError(f"unknown loop mode {self.loop!r} (expected one of {', '.join(PLAYBACK_LOOPS)})")

    # -------------------------------------------------------------------------------- control
    def play(self) -> "Action":
        self.running = True
        self.enabled = True
        return self

    def stop(self) -> "Action":
        self.running = False
        self._fade = self._warp = None
        return self.reset()

    def reset(self) -> "Action":
        self.time = 0.0 if self.time_scale >= 0 else self.clip.duration
        self.finished = False
        self.loops_done = 0
        self.paused = False
        self.enabled = True
        return self

    def set_loop(self, mode: str, repetitions: float = math.inf) -> "Action":
        if mode not in PLAYBACK_LOOPS:
            raise ValueError(f"unknown loop mode {mode!r}")
        self.loop, self.repetitions = mode, repetitions
        return self

    @property
    def period(self) -> float:
        """Seconds per loop."""
        c = self.clip
        return (c.length + 1.0) / c.ticks_per_second if self.loop == "book" else c.duration

    def fade_in(self, duration: float) -> "Action":
        self._fade = _Ramp(self.mixer.time, duration, 0.0, 1.0)
        return self.play()

    def fade_out(self, duration: float) -> "Action":
        self._fade = _Ramp(self.mixer.time, duration, self._fade_factor(), 0.0)
        return self

    def cross_fade_to(self, other: "Action", duration: float, warp: bool = False) -> "Action":
        """Fade this action out and ``other`` in over ``duration`` seconds (``other`` restarts).

        ``warp`` also ramps the time scales so the two clips' durations meet half way (three.js).
        """
        other.reset()
        other.fade_in(duration)
        self.fade_out(duration)
        if warp and self.clip.duration > 0 and other.clip.duration > 0:
            r = other.clip.duration / self.clip.duration
            now = self.mixer.time
            self._warp = _Ramp(now, duration, 1.0, r)
            other._warp = _Ramp(now, duration, 1.0 / r, 1.0)
        return other

    def cross_fade_from(self, other: "Action", duration: float, warp: bool = False) -> "Action":
        other.cross_fade_to(self, duration, warp)
        return self

    # ------------------------------------------------------------------------------- weights
    def _fade_factor(self) -> float:
        return 1.0 if self._fade is None else self._fade.value(self.mixer.time)[0]

    @property
    def effective_weight(self) -> float:
        if not (self.enabled and self.running):
            return 0.0
        return self.weight * self._fade_factor()

    @property
    def effective_time_scale(self) -> float:
        w = 1.0 if self._warp is None else self._warp.value(self.mixer.time)[0]
        return 0.0 if self.paused else self.time_scale * w

    # ---------------------------------------------------------------------------------- time
    def ticks(self) -> float:
        """The clip time sampled now, in ticks."""
        c = self.clip
        if self.finished:
            end_at_start = self.time_scale < 0 or (self.loop == "pingpong" and self.loops_done % 2 == 0)
            return 0.0 if end_at_start else c.length
        return float(bound_ticks(self.time * c.ticks_per_second, c.length, _BOUND[self.loop]))

    def _advance(self, dt: float, now: float, events: list[Event]) -> None:
        if not self.running or not self.enabled:
            return
        if self._fade is not None:
            v, done = self._fade.value(now)
            if done:
                self._fade = None
                if v <= 0.0:
                    self.enabled = False
                    self.running = False
                    return
        if self._warp is not None and self._warp.value(now)[1]:
            self.time_scale *= self._warp.v1
            self._warp = None
        if self.finished:
            return
        self.time += dt * self.effective_time_scale
        P = self.period
        if P <= 0:
            return
        if self.loop in ("once", "clamp"):
            if self.time >= P or self.time <= 0 and dt * self.effective_time_scale < 0:
                self.time = min(max(self.time, 0.0), P)
                self._finish(now, events)
            return
        count = math.floor(self.time / P) if self.time >= 0 else math.floor(-self.time / P) + 1
        last_loop = min(count, math.ceil(self.repetitions) - 1) if math.isfinite(self.repetitions) else count
        for k in range(self.loops_done + 1, last_loop + 1):
            events.append(Event("loop", self, now, k))
        self.loops_done = max(self.loops_done, last_loop)
        if count >= self.repetitions:
            self.loops_done = int(self.repetitions)
            self.time = self.repetitions * P * (1 if self.time >= 0 else -1)
            self._finish(now, events)

    def _finish(self, now: float, events: list[Event]) -> None:
        self.finished = True
        events.append(Event("finished", self, now, self.loops_done))
        if not (self.clamp_when_finished or self.loop == "clamp"):
            self.enabled = False
            self.running = False


class Mixer:
    """Advances actions and blends them. ``time`` is mixer time in seconds (after ``time_scale``)."""

    def __init__(self, animator: SceneAnimator, *, additive_reference: Literal["rest", "first"] = "rest") -> None:
        self.animator = animator
        self.actions: list[Action] = []
        self.time = 0.0
        self.time_scale = 1.0
        self.additive_reference = additive_reference
        self._listeners: list = []

    def clip_action(
        self,
        set_name: str | None = None,
        *,
        loop: str = "repeat",
        blend: Literal["normal", "additive"] = "normal",
        mask: ArrayLike | None = None,
        weight: float = 1.0,
        time_scale: float = 1.0,
    ) -> Action:
        """A new action for the set ``set_name`` (case-insensitive; ``None`` = first set)."""
        clip = self.animator.clip(set_name)
        if clip is None:
            raise KeyError(f"no animation set {set_name!r}")
        a = Action(self, clip, loop=loop, blend=blend, weight=weight, time_scale=time_scale, mask=None if mask is None else np.asarray(mask, dtype=np.float64))
        self.actions.append(a)
        return a

    def add_listener(self, fn) -> None:  # type: ignore[no-untyped-def]
        """Call ``fn(event)`` for every event."""
        self._listeners.append(fn)

    def stop_all(self) -> None:
        for a in self.actions:
            a.stop()

    def update(self, dt: float) -> list[Event]:
        """Advance by ``dt`` seconds of wall time; returns the events that happened."""
        step = dt * self.time_scale
        self.time += step
        events: list[Event] = []
        for a in self.actions:
            a._advance(step, self.time, events)
        for e in events:
            for fn in self._listeners:
                fn(e)
        return events

    def set_time(self, t: float) -> list[Event]:
        """Restart every action and advance to mixer time ``t`` in one step."""
        self.time = 0.0
        for a in self.actions:
            a.reset()
        return self.update(t)

    def pose(self) -> Pose:
        """Blend the running actions into a pose (rest pose when nothing plays)."""
        an = self.animator
        rest = an.skeleton.rest
        normal, additive = [], []
        for a in self.actions:
            w = a.effective_weight
            if w <= 0.0 and a.blend == "normal":
                continue
            if w == 0.0:
                continue
            c = a.clip
            layer = Layer(c.joints, an._sample(c, a.ticks()), w, a.mask)
            (additive if a.blend == "additive" else normal).append((a, layer))
        local, wsum = blend_normalized(rest, [lay for _, lay in normal]) if normal else (rest.copy(), np.zeros(len(rest)))
        for a, lay in additive:
            ref = rest
            if self.additive_reference == "first":
                ref = rest.copy()
                ref[a.clip.joints] = an._sample(a.clip, 0.0)
            local = blend_additive(local, [lay], ref)
        pose = an.pose(local)
        pose.ticks = {a.clip.name: np.asarray(a.ticks()) for a, _ in normal + additive}
        pose.weight_sum = wsum
        return pose
