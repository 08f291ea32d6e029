"""Viseme weights over time from a phoneme track: the book's cross-fade and co-articulated schedules.

Both give an ``(N, T)`` float32 array: for each of ``N`` times (ms) the weight of each of ``T``
morph targets. ``viseme_of_code[code]`` names the target a phoneme code shows (``-1``: the base,
i.e. no target -- silence and the neutral face).

- :func:`crossfade_weights` -- the demo's ``GetAnimData`` pair: ``w1`` on the viseme of phoneme
  ``i``, ``w2`` on the next one's (``curve="smoothstep"`` eases the same fade).
- :func:`coarticulated_weights` -- a dominance model (Cohen-Massaro style): each key's viseme ramps
  in over ``attack`` ms before its start, holds over the key and releases over ``release`` ms after
  its end, weighted by a per-code strength (weak for t/d/k/g/h, whose mouth shape neighbours
  dictate); overlapping dominances are normalised, silence included, so gaps return to neutral.
  Closure phonemes (M/B/P) take the mouth entirely for the middle half of their key (weight
  exactly 1.0), eased in and out over its first and last quarter.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .tables import DEMO_CODE_BY_NAME, DEMO_CODES
from .track import PhonemeTrack

__all__ = ["crossfade_weights", "coarticulated_weights", "default_strength", "CLOSURE_CODES", "smoothstep"]

F32 = NDArray[np.float32]

#: Demo codes of the bilabial closures (M, B, P).
CLOSURE_CODES: tuple[int, ...] = tuple(DEMO_CODE_BY_NAME[n] for n in ("m", "b", "p"))
_WEAK = ("t", "d", "k", "g", "hh", "n", "nx", "y", "l", "r")


def smoothstep(x: ArrayLike) -> NDArray[np.float64]:
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def default_strength(n_codes: int = len(DEMO_CODES)) -> NDArray[np.float64]:
    """Dominance strength per demo code: 1, weak consonants 0.5 (their shape is the neighbours')."""
    s = np.ones(max(n_codes, len(DEMO_CODES)))
    for n in _WEAK:
        s[DEMO_CODE_BY_NAME[n]] = 0.5
    return s


def _lookup(table: NDArray[np.int64], codes: NDArray[np.int64]) -> NDArray[np.int64]:
    inside = (codes >= 0) & (codes < len(table))
    out = np.full(codes.shape, -1, np.int64)
    out[inside] = table[codes[inside]]
    return out


def crossfade_weights(track: PhonemeTrack, viseme_of_code: ArrayLike, n_targets: int, t_ms: ArrayLike, *, curve: str = "linear") -> F32:
    """The book's two-viseme cross-fade at each time (``t_ms`` already wrapped if looping)."""
    t = np.atleast_1d(np.asarray(t_ms, dtype=np.float64))
    vis = np.asarray(viseme_of_code, dtype=np.int64)
    d = track.anim_data(t)
    w2 = d.w2 if curve == "linear" else smoothstep(d.w2)
    if curve not in ("linear", "smoothstep"):
        raise ValueError(f"curve must be 'linear' or 'smoothstep', got {curve!r}")
    w1 = 1.0 - w2
    out = np.zeros((len(t), n_targets), np.float64)
    rows = np.arange(len(t))
    for code, w in ((d.code1, w1), (d.code2, w2)):
        v = _lookup(vis, code)
        ok = (v >= 0) & (v < n_targets)
        np.add.at(out, (rows[ok], v[ok]), w[ok])
    return out.astype(np.float32)


def coarticulated_weights(
    track: PhonemeTrack,
    viseme_of_code: ArrayLike,
    n_targets: int,
    t_ms: ArrayLike,
    *,
    attack: float = 80.0,
    release: float = 100.0,
    strength: ArrayLike | None = None,
    closure_codes: tuple[int, ...] = CLOSURE_CODES,
    silence_strength: float = 1.0,
) -> F32:
    """Dominance-blended viseme weights (see the module doc). Rows sum to at most 1."""
    t = np.atleast_1d(np.asarray(t_ms, dtype=np.float64))
    vis = np.asarray(viseme_of_code, dtype=np.int64)
    codes = track.codes
    s, e = track.start, track.end
    if len(codes) == 0:
        return np.zeros((len(t), n_targets), np.float32)
    strength_tab = default_strength() if strength is None else np.asarray(strength, np.float64)
    alpha = np.where(codes < len(strength_tab), strength_tab[np.minimum(codes, len(strength_tab) - 1)], 1.0)
    v = _lookup(vis, codes)
    alpha = np.where(v >= 0, alpha, silence_strength)
    out = np.zeros((len(t), n_targets), np.float64)
    total = np.zeros(len(t))
    closure = np.isin(codes, np.asarray(closure_codes, np.int64)) & (v >= 0)
    bump = np.zeros(len(t))
    core_target = np.full(len(t), -1, np.int64)
    # Keys only reach ``attack``/``release`` ms beyond themselves: visit, per key, the times it touches.
    order = np.argsort(t, kind="stable")
    ts = t[order]
    lo = np.searchsorted(ts, s - attack, side="left")
    hi = np.searchsorted(ts, e + release, side="right")
    for k in range(len(codes)):
        if hi[k] <= lo[k]:
            continue
        idx = order[lo[k] : hi[k]]
        tk = t[idx]
        dom = np.ones(len(idx))
        before = tk < s[k]
        after = tk > e[k]
        if attack > 0:
            dom[before] = smoothstep(1.0 - (s[k] - tk[before]) / attack)
        else:
            dom[before] = 0.0
        if release > 0:
            dom[after] = smoothstep(1.0 - (tk[after] - e[k]) / release)
        else:
            dom[after] = 0.0
        dom *= alpha[k]
        total[idx] += dom
        if v[k] >= 0 and v[k] < n_targets:
            out[idx, v[k]] += dom
        if closure[k] and v[k] < n_targets and e[k] > s[k]:
            # 0 at the key's ends, eased to 1 over its first and last quarter, 1 in between
            q = 0.25 * (e[k] - s[k])
            b = np.minimum(smoothstep((tk - s[k]) / q), smoothstep((e[k] - tk) / q))
            take = b > bump[idx]
            bump[idx[take]] = b[take]
            core_target[idx[take]] = v[k]
    w = out / np.maximum(total, 1.0)[:, None]
    rows = np.nonzero(bump > 0)[0]
    if len(rows):
        # closure emphasis: the bilabial's weight is eased to exactly 1.0 in the middle of its key
        w[rows] *= (1.0 - bump[rows])[:, None]
        w[rows, core_target[rows]] += bump[rows]
    return w.astype(np.float32)
