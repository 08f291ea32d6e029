"""A phoneme track: the book's ``cXPhonemeParser`` lookups (``FindPhoneme``, ``GetAnimData``), batched.

Times are milliseconds (the book's DWORD unit), as scalars or arrays; every method takes an array
of times and returns arrays, so a whole clip's frames are looked up at once.

``GetAnimData(t)`` (spec ch. 11 item 9) gives two codes and two weights: phoneme ``i``'s code at
full weight at its StartTime, cross-fading linearly into the next phoneme's by its EndTime.
``rule="book"`` reproduces the book exactly, including what it does in a gap between phonemes
(``FindPhoneme`` falls back to key 0, whose ``u`` then runs past 1) and the 0/0 of a zero-length
key (NaN). ``rule="fixed"`` (the default) treats a gap, and any time before the first key, as
silence (``gap_code`` at weight 1) and a zero-length key as weight 1 at its instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..io.phonemes import PhonemeSequence

__all__ = ["PhonemeTrack", "AnimData"]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass
class AnimData:
    """``GetAnimData`` for each time: ``code1`` at ``w1`` plus ``code2`` at ``w2`` (``w1 + w2 == 1``)."""

    code1: I64
    w1: F64
    code2: I64
    w2: F64


class PhonemeTrack:
    """Keys ``(code, start_ms, end_ms)`` of one :class:`~kinema.io.phonemes.PhonemeSequence`."""

    def __init__(self, seq: PhonemeSequence, *, rule: str = "fixed", gap_code: int = 0) -> None:
        if rule not in ("book", "fixed"):
            raise ValueError(f"rule must be 'book' or 'fixed', got {rule!r}")
        self.seq = seq
        self.rule = rule
        self.gap_code = int(gap_code)
        self.codes = seq.codes.astype(np.int64)
        self.start = seq.start.astype(np.float64)
        self.end = seq.end.astype(np.float64)
        n = len(self.codes)
        # The usual case -- keys sorted by start, each ending where (or before) the next one
        # starts -- is a binary search; anything else (overlaps) a masked scan.
        self._simple = bool(n == 0 or (np.all(np.diff(self.start) >= 0) and np.all(self.end[:-1] <= self.start[1:])))

    @classmethod
    def from_arrays(cls, codes: ArrayLike, start: ArrayLike, end: ArrayLike, **kw: object) -> "PhonemeTrack":
        return cls(PhonemeSequence(codes, start, end), **kw)  # type: ignore[arg-type]

    def __len__(self) -> int:
        return len(self.codes)

    @property
    def length(self) -> int:
        """The book's ``m_Length`` = last EndTime + 1 (ms)."""
        return self.seq.length_ms

    def _find(self, t: F64) -> tuple[I64, NDArray[np.bool_]]:
        """First key ``i`` with ``start_i <= t <= end_i`` and whether one was found."""
        n = len(self.codes)
        if n == 0:
            return np.zeros(t.shape, np.int64), np.zeros(t.shape, bool)
        if self._simple:
            i = np.searchsorted(self.start, t, side="right") - 1
            i = np.clip(i, 0, n - 1)
            # touching keys: t == start_i == end_{i-1} belongs to the earlier key (first match)
            prev = np.maximum(i - 1, 0)
            earlier = (i > 0) & (self.start[prev] <= t) & (t <= self.end[prev])
            i = np.where(earlier, prev, i)
            # equal starts (zero-length keys in a row): step back to the first of them
            while True:
                prev = np.maximum(i - 1, 0)
                back = (i > 0) & (self.start[prev] == self.start[i]) & (t <= self.end[prev])
                if not back.any():
                    break
                i = np.where(back, prev, i)
            found = (self.start[i] <= t) & (t <= self.end[i])
            return i, found
        inside = (self.start[None, :] <= t.reshape(-1, 1)) & (t.reshape(-1, 1) <= self.end[None, :])
        found = inside.any(axis=1)
        return np.argmax(inside, axis=1).reshape(t.shape).astype(np.int64), found.reshape(t.shape)

    def find(self, t_ms: ArrayLike) -> I64:
        """The book's ``FindPhoneme``: the first key holding ``t`` (ends inclusive), else 0."""
        t = np.asarray(t_ms, dtype=np.float64)
        i, found = self._find(t)
        return np.where(found, i, 0)

    def anim_data(self, t_ms: ArrayLike) -> AnimData:
        """``GetAnimData`` at each time (ms, not wrapped: use :meth:`wrap` for the demo's ``t % Length``)."""
        t = np.asarray(t_ms, dtype=np.float64)
        n = len(self.codes)
        if n == 0:
            z = np.zeros(t.shape)
            g = np.full(t.shape, self.gap_code, np.int64)
            return AnimData(g, z + 1.0, g, z)
        i, found = self._find(t)
        if self.rule == "book":
            i = np.where(found, i, 0)
        i2 = np.minimum(i + 1, n - 1)
        span = self.end[i] - self.start[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (t - self.start[i]) / span
        if self.rule == "fixed":
            u = np.where(span > 0, u, 0.0)
        code1, code2 = self.codes[i].copy(), self.codes[i2].copy()
        w1, w2 = 1.0 - u, u
        if self.rule == "fixed":
            gap = ~found
            code1 = np.where(gap, self.gap_code, code1)
            code2 = np.where(gap, self.gap_code, code2)
            w1 = np.where(gap, 1.0, w1)
            w2 = np.where(gap, 0.0, w2)
        past = t >= self.length
        code1 = np.where(past, self.codes[-1], code1)
        code2 = np.where(past, 0, code2)
        w1 = np.where(past, 1.0, w1)
        w2 = np.where(past, 0.0, w2)
        return AnimData(code1, w1, code2, w2)

    def wrap(self, t_ms: ArrayLike) -> F64:
        """The demo's ``PhonemeTime = Time % m_Length``."""
        t = np.asarray(t_ms, dtype=np.float64)
        return np.mod(t, self.length) if self.length else t

    def code_at(self, t_ms: ArrayLike) -> I64:
        """The key's code holding each time (gaps: ``gap_code``); the ground truth for frame agreement."""
        t = np.asarray(t_ms, dtype=np.float64)
        i, found = self._find(t)
        return np.where(found, self.codes[i] if len(self.codes) else self.gap_code, self.gap_code)
