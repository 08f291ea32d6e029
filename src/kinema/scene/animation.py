"""Key-framed animation data: key tracks, per-frame animations, animation sets.

This is the *data* (what a file stores); sampling, blending and playback live in
:mod:`kinema.anim`. Times are in the file's ticks. Rotation keys are kinema quaternions
``(x, y, z, w)`` whose row-vector matrix is ``mat4.rotation_quaternion(q)`` -- the .X loader
has already applied the file's sign convention (spec ch04-06 §5.7).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["KeyTrack", "Animation", "AnimationSet", "MorphWeights", "KEY_TYPES"]

#: .X ``AnimationKey.keyType`` → (track name, values per key). 3 is a matrix key too (MS docs).
KEY_TYPES: dict[int, tuple[str, int]] = {0: ("rotation", 4), 1: ("scale", 3), 2: ("position", 3), 3: ("matrix", 16), 4: ("matrix", 16)}


@dataclass(eq=False)
class KeyTrack:
    """Keys of one channel: ``times (K,)`` ascending ticks, ``values (K, D)`` (matrices ``(K, 4, 4)``)."""

    times: NDArray[np.float64]
    values: NDArray[np.float64]

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.values = np.asarray(self.values, dtype=np.float64)
        if len(self.values) != len(self.times):
            raise InputError(f"KeyTrack: {len(self.times)} times but {len(self.values)} values")
        if len(self.times) > 1 and (self.times[1:] < self.times[:-1]).any():
            order = np.argsort(self.times, kind="stable")
            self.times, self.values = self.times[order], self.values[order]

    def __len__(self) -> int:
        return len(self.times)

    @property
    def end(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0


@dataclass(eq=False)
class Animation:
    """The keys that drive one frame (the .X ``Animation`` with its ``{FrameName}`` reference)."""

    target: str | None
    rotation: KeyTrack | None = None
    scale: KeyTrack | None = None
    position: KeyTrack | None = None
    matrix: KeyTrack | None = None
    name: str | None = None
    open_closed: int | None = None
    position_quality: int | None = None

    def tracks(self) -> dict[str, KeyTrack]:
        out = {}
        for k in ("scale", "rotation", "position", "matrix"):
            t = getattr(self, k)
            if t is not None:
                out[k] = t
        return out

    def key_counts(self) -> dict[str, int]:
        return {k: (0 if getattr(self, k) is None else len(getattr(self, k))) for k in ("rotation", "scale", "position", "matrix")}

    @property
    def end(self) -> float:
        return max((t.end for t in self.tracks().values()), default=0.0)

    @property
    def has_keys(self) -> bool:
        return any(len(t) for t in self.tracks().values())


# --- morph weight tracks (glTF import/export, #17) ---------------------------------------------
@dataclass(eq=False)
class MorphWeights:
    """Morph-target weights of one mesh over time: ``weights.values`` is ``(K, T)`` for the mesh's
    ``T`` targets (glTF's ``weights`` channel; a .X MorphAnimationSet can land here too)."""

    mesh: str
    weights: KeyTrack

    @property
    def end(self) -> float:
        return self.weights.end
# --- end morph weight tracks --------------------------------------------------------------------


@dataclass(eq=False)
class AnimationSet:
    """A named clip (.X ``AnimationSet``): animations of several frames sharing one timeline."""

    name: str | None
    animations: list[Animation] = field(default_factory=list)
    ticks_per_second: float | None = None
    #: morph weight tracks (#17); frames' tracks stay in ``animations``
    morph: list[MorphWeights] = field(default_factory=list)

    @property
    def length(self) -> float:
        """Largest key time of any key in the set (the book's set length, in ticks)."""
        return max([a.end for a in self.animations] + [m.end for m in self.morph], default=0.0)

    def duration(self, default_ticks_per_second: float | None = None) -> float:
        """Length in seconds, using the set's ticks per second or the given default."""
        from ..timing import ticks_to_seconds

        return ticks_to_seconds(self.length, self.ticks_per_second or default_ticks_per_second)

    def find(self, target: str) -> Animation | None:
        for a in self.animations:
            if a.target == target:
                return a
        return None


def matrix_track(times: ArrayLike, matrices: ArrayLike) -> KeyTrack:
    """A matrix-key track from ``(K,)`` times and ``(K, 4, 4)`` row-vector matrices."""
    return KeyTrack(times, np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4))
