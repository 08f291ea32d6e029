"""Expressions (smile, frown, raised brow ...) layered over speech: weight curves per target.

An :class:`Expression` is a named target with keys ``(time_ms, weight)``; between keys the weight
eases (smoothstep) from one value to the next, before the first key it holds the first value and
after the last the last one. An :class:`ExpressionLayer` holds several and adds their weights into
a ``(N, T)`` weight array beside the visemes' (each target's total is clipped to ``[lo, hi]``).
:data:`EMOTIONS` names the book's emotion presets as target weights (angry: brows lowered;
question: one brow raised; happy: smile), used with whichever targets a face has.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .schedule import smoothstep

__all__ = ["Expression", "ExpressionLayer", "EMOTIONS"]

#: Emotion -> {target name: weight}; targets a face lacks are skipped.
EMOTIONS: dict[str, dict[str, float]] = {
    "neutral": {},
    "happy": {"smile": 1.0},
    "pleased": {"smile": 0.5},
    "sad": {"frown": 1.0},
    "angry": {"anger": 1.0, "brow_down": 1.0},
    "question": {"brow_raise_left": 1.0},
}


@dataclass
class Expression:
    """One target's weight over time: keys ``(time_ms, weight)`` eased with smoothstep."""

    target: str
    times: NDArray[np.float64]
    weights: NDArray[np.float64]

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.weights = np.asarray(self.weights, dtype=np.float64).reshape(-1)
        if len(self.times) != len(self.weights) or len(self.times) == 0:
            raise ValueError(f"expression {self.target!r}: need as many (>=1) weights as key times")
        if np.any(np.diff(self.times) < 0):
            raise ValueError(f"expression {self.target!r}: key times must not decrease")

    @classmethod
    def constant(cls, target: str, weight: float) -> "Expression":
        return cls(target, np.zeros(1), np.array([weight]))

    @classmethod
    def pulse(cls, target: str, start_ms: float, hold_ms: float, weight: float = 1.0, ease_ms: float = 300.0) -> "Expression":
        """0 until ``start``, eased up to ``weight`` over ``ease_ms``, held, eased back down."""
        t = [start_ms, start_ms + ease_ms, start_ms + ease_ms + hold_ms, start_ms + 2 * ease_ms + hold_ms]
        return cls(target, np.array(t), np.array([0.0, weight, weight, 0.0]))

    def __call__(self, t_ms: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(t_ms, dtype=np.float64)
        if len(self.times) == 1:
            return np.full(t.shape, self.weights[0])
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        span = np.where(t1 > t0, t1 - t0, 1.0)
        u = smoothstep((t - t0) / span)
        w = self.weights[i] + (self.weights[i + 1] - self.weights[i]) * u
        w = np.where(t <= self.times[0], self.weights[0], w)
        return np.where(t >= self.times[-1], self.weights[-1], w)


@dataclass
class ExpressionLayer:
    """Expressions added over the speech weights, by target name."""

    expressions: list[Expression] = field(default_factory=list)
    lo: float = 0.0
    hi: float = 1.0

    def add(self, e: Expression) -> "ExpressionLayer":
        self.expressions.append(e)
        return self

    def set_emotion(self, emotion: str, start_ms: float = 0.0, ease_ms: float = 400.0, names: list[str] | None = None) -> "ExpressionLayer":
        """Ease into an :data:`EMOTIONS` preset from ``start_ms`` (targets not in ``names`` skipped)."""
        for target, w in EMOTIONS[emotion].items():
            if names is None or target in names:
                self.expressions.append(Expression(target, np.array([start_ms, start_ms + ease_ms]), np.array([0.0, w])))
        return self

    def weights(self, names: list[str], t_ms: ArrayLike) -> NDArray[np.float32]:
        """``(N, T)`` expression weights for targets ``names`` at each time."""
        t = np.atleast_1d(np.asarray(t_ms, dtype=np.float64))
        out = np.zeros((len(t), len(names)), np.float64)
        index = {n: i for i, n in enumerate(names)}
        for e in self.expressions:
            if e.target in index:
                out[:, index[e.target]] += e(t)
        return out.astype(np.float32)
