"""Viseme classes straight from audio: MFCC frames -> a small MLP -> per-frame class posteriors.

The audio-only lip sync's second opinion beside pocketsphinx's phone recognition
(:mod:`kinema.face.lipsync` fuses both with a Viterbi pass over the classes). The metric that
matters for a mouth is the per-frame *viseme class* (Rhubarb's A-H, X), so this model predicts
the class directly, 100 frames a second:

- features: 13 MFCCs (c0 included) per 25 ms Hamming window every 10 ms, normalised per
  utterance (mean and variance), plus the frame's log energy below the utterance's loudest;
  +-:data:`CONTEXT` neighbouring frames stacked;
- model: two ReLU layers and a softmax (weights in ``data/viseme_mlp.npz``, a few hundred KiB),
  trained by ``tools/train_visemes.py`` on espeak-ng speech of random dictionary words in many
  voices, rates and noise levels (its own phoneme events are the labels) -- never on the sentences
  or voices the tests and the benchmark evaluate.

Frame ``k`` stands for ``[10 k, 10 k + 10)`` ms (its window is centred there).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["mfcc_frames", "stack_context", "features", "Mlp", "load_model", "class_log_posteriors", "viterbi_classes", "N_CLASSES", "CONTEXT"]

RATE = 16000
HOP = 160
WIN = 400
NFFT = 512
N_MEL = 40
N_CEP = 13
CONTEXT = 6
N_CLASSES = 9  # Rhubarb A..H, X
MODEL_PATH = Path(__file__).with_name("data") / "viseme_mlp.npz"


@lru_cache(maxsize=2)
def _mel_dct(rate: int = RATE) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Triangular mel filters (133-6855 Hz, as Sphinx's front end) and the orthonormal DCT-II."""
    def mel(f: NDArray[np.float64] | float) -> NDArray[np.float64]:
        return 2595.0 * np.log10(1.0 + np.asarray(f) / 700.0)

    edges = 700.0 * (10 ** (np.linspace(mel(133.33), mel(6855.5), N_MEL + 2) / 2595.0) - 1.0)
    freqs = np.arange(NFFT // 2 + 1) * rate / NFFT
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    fb = np.maximum(0.0, np.minimum((freqs - lo) / (mid - lo), (hi - freqs) / (hi - mid)))
    n = np.arange(N_MEL)
    dct = np.cos(math.pi / N_MEL * (n[None, :] + 0.5) * np.arange(N_CEP)[:, None]) * math.sqrt(2.0 / N_MEL)
    dct[0] /= math.sqrt(2.0)
    return fb, dct


def mfcc_frames(x16: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(mfcc (N, 13), log energy (N,))`` of 16 kHz mono audio, one row per 10 ms."""
    x = np.asarray(x16, dtype=np.float64)
    n = max(1, -(-len(x) // HOP))
    x = np.append(x[0] if len(x) else 0.0, x[1:] - 0.97 * x[:-1]) if len(x) > 1 else np.zeros(1)
    pad = np.concatenate([np.zeros(WIN // 2 - HOP // 2), x, np.zeros(WIN + HOP)])
    idx = np.arange(n)[:, None] * HOP + np.arange(WIN)[None, :]
    frames = pad[idx] * np.hamming(WIN)
    power = np.abs(np.fft.rfft(frames, NFFT)) ** 2
    fb, dct = _mel_dct()
    logmel = np.log(power @ fb.T + 1e-10)
    energy = np.log(np.sum(frames ** 2, axis=1) + 1e-10)
    return logmel @ dct.T, energy


def stack_context(f: NDArray[np.float64], k: int = CONTEXT) -> NDArray[np.float32]:
    """Each row with its ``k`` neighbours either side (edges repeated): ``(N, (2k+1) D)``."""
    n = len(f)
    idx = np.clip(np.arange(n)[:, None] + np.arange(-k, k + 1)[None, :], 0, n - 1)
    return f[idx].reshape(n, -1).astype(np.float32)


def features(x16: ArrayLike) -> NDArray[np.float32]:
    """The model's input rows: per-utterance normalised MFCCs and relative log energy, in context."""
    cep, energy = mfcc_frames(x16)
    cep = (cep - cep.mean(0)) / (cep.std(0) + 1e-6)
    rel = np.maximum(energy - energy.max(), -30.0)[:, None] / 10.0  # natural logs: 0 .. -3
    return stack_context(np.hstack([cep, rel]))


class Mlp:
    """Input standardisation, ReLU layers, a softmax: arrays in, log posteriors out."""

    def __init__(self, mean: NDArray[np.float32], std: NDArray[np.float32], weights: list[NDArray[np.float32]], biases: list[NDArray[np.float32]],
                 log_prior: NDArray[np.float32]):
        self.mean, self.std, self.weights, self.biases, self.log_prior = mean, std, weights, biases, log_prior

    def log_posteriors(self, x: NDArray[np.float32]) -> NDArray[np.float32]:
        h = (x - self.mean) / self.std
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w + b
            if k < len(self.weights) - 1:
                np.maximum(h, 0.0, out=h)
        h -= h.max(1, keepdims=True)
        return h - np.log(np.exp(h).sum(1, keepdims=True))

    def save(self, path: Path) -> None:
        arrays = {"mean": self.mean, "std": self.std, "log_prior": self.log_prior}
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            arrays[f"w{k}"], arrays[f"b{k}"] = w, b
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **arrays)


@lru_cache(maxsize=1)
def load_model(path: Path = MODEL_PATH) -> Mlp:
    """The shipped model (loaded once per process)."""
    from ..errors import InputError

    if not path.exists():
        raise InputError(f"the viseme model is missing: {path}", expected="run tools/train_visemes.py")
    z = np.load(path)
    n = sum(1 for k in z.files if k.startswith("w"))
    return Mlp(z["mean"], z["std"], [z[f"w{k}"] for k in range(n)], [z[f"b{k}"] for k in range(n)], z["log_prior"])


def class_log_posteriors(x16: ArrayLike) -> NDArray[np.float32]:
    """``(N, 9)`` log posteriors of the Rhubarb classes, one row per 10 ms of 16 kHz audio."""
    return load_model().log_posteriors(features(x16))


def viterbi_classes(score: NDArray[np.float64], switch: float) -> NDArray[np.int64]:
    """The best class path through per-frame scores ``(N, C)`` (log domain) with ``switch``
    subtracted at every change of class (a minimum-duration prior: short flickers cost more than
    they gain)."""
    score = np.ascontiguousarray(score, dtype=np.float64)
    if score.shape[0] == 0:
        return np.zeros(0, np.int64)
    return _viterbi(score, float(switch))


@numba.njit(cache=True, nogil=True)
def _viterbi(score: NDArray[np.float64], switch: float) -> NDArray[np.int64]:  # pragma: no cover - compiled
    n, c = score.shape
    back = np.empty((n, c), np.int64)
    acc = score[0].copy()
    nxt = np.empty(c)
    for t in range(1, n):
        best = 0
        for k in range(1, c):
            if acc[k] > acc[best]:
                best = k
        move = acc[best] - switch
        for k in range(c):
            if move > acc[k]:
                back[t, k] = best
                nxt[k] = move + score[t, k]
            else:
                back[t, k] = k
                nxt[k] = acc[k] + score[t, k]
        acc[:] = nxt
    path = np.empty(n, np.int64)
    best = 0
    for k in range(1, c):
        if acc[k] > acc[best]:
            best = k
    path[n - 1] = best
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path
