"""Train the audio-only lip sync's viseme-class model (``src/kinema/face/data/viseme_mlp.npz``).

    PYTHONPATH=src python tools/train_visemes.py [--utterances 1000] [--epochs 4] [--hidden 160] [--seed 0]

Data: espeak-ng speech (its own phoneme events are the labels) of random words from
pocketsphinx's bundled CMUdict, in :data:`TRAIN_VOICES` at random rates, with random gain, added
noise (so the model does not learn espeak's digital silence) and a random recording channel
(low-pass, spectral tilt). Held out from training, so the tests and the benchmark measure speech
the model never heard: every word of
:data:`HELD_OUT_TEXT` (the sentences they speak) and the voices in :data:`HELD_OUT_VOICES`.
Deterministic for a given seed; the defaults made the shipped model (about 8 minutes on a shared core).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

from kinema.face import espeak
from kinema.face import lipsync as ls
from kinema.face import visemenet as vn

TRAIN_VOICES = ["en-us", "en", "en-gb-scotland", "en-gb-x-gbclan", "en-gb-x-gbcwmd", "en-us+m1", "en+m2", "en-us+m4", "en+m5",
                "en-us+m6", "en+m7", "en-us+f1", "en+f4", "en-us+f5", "en-us+klatt", "en+klatt2", "en-us+adam", "en+john"]
HELD_OUT_VOICES = ["en-gb-x-rp", "en-029", "en-us-nyc", "en-us+f2", "en-us+f3", "en-us+m3"]
#: the evaluation sentences (tests/face/test_lipsync.py, bench/bench_lipsync.py, the held-out measurements)
HELD_OUT_TEXT = """
Please call Stella and ask her to bring these things with her from the store.
The goalkeeper blocked every shot in the second half of the match.
We will meet again next week to practice our passing.
Hello and welcome to the soccer report. The quick brown fox jumps over the lazy dog.
She sells sea shells by the sea shore. Captain Zorblax is waiting at the gate.
Our coach thinks the young striker will become a famous champion.
Before the game, both teams sang loudly while the crowd waved flags.
Good evening, here are tonight's football results from around the country.
My mother brought fresh fruit and vegetables from the market on Friday.
Every player on the field was tired after ninety minutes of running.
Would you like a cup of warm tea before we go to bed?
"""


def vocabulary() -> list[str]:
    _hmm, dic, _lm = ls._model()
    banned = set(re.findall(r"[a-z']+", HELD_OUT_TEXT.lower()))
    words = set()
    for line in Path(dic).read_text(encoding="utf-8", errors="replace").splitlines():
        w = line.split(" ", 1)[0]
        if re.fullmatch(r"[a-z]{2,9}", w) and w not in banned:
            words.add(w)
    return sorted(words)


def colour(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random recording channel: half the time a low-pass (3.4-7.5 kHz, as low-rate and
    telephone recordings are), mostly a spectral tilt of -6..+3 dB per octave around 1 kHz."""
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(len(x), 1.0 / vn.RATE)
    gain = np.ones_like(f)
    if rng.random() < 0.5:
        cut = rng.uniform(3400.0, 7500.0)
        width = rng.uniform(100.0, 800.0)
        gain *= np.clip(0.5 + 0.5 * np.cos(np.pi * np.clip((f - cut) / width, 0.0, 1.0)), 0.0, 1.0) * (1 - 1e-3) + 1e-3
    if rng.random() < 0.7:
        gain *= 10 ** (rng.uniform(-6.0, 3.0) * np.log2(np.maximum(f, 100.0) / 1000.0) / 20.0)
    return np.fft.irfft(spec * gain, len(x))


def utterance(rng: np.random.Generator, vocab: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """One random utterance: (features (N, D), class labels (N,))."""
    n = int(rng.integers(4, 12))
    words = [vocab[i] for i in rng.integers(0, len(vocab), n)]
    text = ""
    for k, w in enumerate(words):
        text += w + (rng.choice([", ", ". ", " "], p=[0.1, 0.05, 0.85]) if k < n - 1 else ".")
    voice = TRAIN_VOICES[int(rng.integers(len(TRAIN_VOICES)))]
    sp = espeak.synthesize(text, voice=voice, rate_wpm=int(rng.integers(120, 230)))
    names, s, e = sp.arpabet()
    ref = ls.phones_to_sequence(ls.Phones(names, s, e), sp.duration_ms)
    x = ls.resample(sp.samples / 32768.0, sp.rate)
    lead = np.zeros(int(rng.integers(0, 4000)))  # some leading silence, as recordings have
    x = np.concatenate([lead, x, np.zeros(int(rng.integers(0, 4000)))])
    x *= 10 ** (rng.uniform(-1.5, 0.3))
    peak = np.abs(x).max() + 1e-9
    snr_db = rng.uniform(15, 60)
    noise = rng.standard_normal(len(x))
    if rng.random() < 0.5:  # pinkish noise
        noise = np.cumsum(noise) * 0.05
        noise -= np.convolve(noise, np.ones(64) / 64, "same")
    noise *= peak * 10 ** (-snr_db / 20) / (noise.std() + 1e-9)
    x = colour(x + noise, rng)
    feats = vn.features(x)
    t = (np.arange(len(feats)) * 10.0 + 5.0) - 1000.0 * len(lead) / vn.RATE
    labels = ls.class_timeline(ref, np.clip(t, 0, None))
    labels[(t < 0) | (t >= sp.duration_ms)] = 8
    return feats, labels.astype(np.int64)


def train(x: np.ndarray, y: np.ndarray, xv: np.ndarray, yv: np.ndarray, hidden: int, epochs: int, seed: int, out: Path) -> vn.Mlp:
    """Adam on the cross entropy, minibatches of 256; the model is saved after every epoch."""
    log_prior = np.log(np.bincount(y, minlength=vn.N_CLASSES) / len(y) + 1e-6).astype(np.float32)
    rng = np.random.default_rng(seed)
    mean, std = x.mean(0), x.std(0) + 1e-5
    xs, xvs = (x - mean) / std, (xv - mean) / std
    sizes = [x.shape[1], hidden, hidden, vn.N_CLASSES]
    w = [(rng.standard_normal((a, b)) * np.sqrt(2.0 / a)).astype(np.float32) for a, b in zip(sizes[:-1], sizes[1:])]
    b = [np.zeros(s, np.float32) for s in sizes[1:]]
    mw = [np.zeros_like(a) for a in w]; vw = [np.zeros_like(a) for a in w]  # noqa: E702
    mb = [np.zeros_like(a) for a in b]; vb = [np.zeros_like(a) for a in b]  # noqa: E702
    lr, step, batch = 1e-3, 0, 256
    for ep in range(epochs):
        order = rng.permutation(len(xs))
        for i in range(0, len(order), batch):
            idx = order[i:i + batch]
            hs = [xs[idx]]
            for k in range(len(w)):
                h = hs[-1] @ w[k] + b[k]
                hs.append(np.maximum(h, 0) if k < len(w) - 1 else h)
            z = hs[-1] - hs[-1].max(1, keepdims=True)
            p = np.exp(z); p /= p.sum(1, keepdims=True)
            p[np.arange(len(idx)), y[idx]] -= 1.0
            g = p / len(idx)
            step += 1
            for k in range(len(w) - 1, -1, -1):
                gw, gb = hs[k].T @ g, g.sum(0)
                if k > 0:
                    g = (g @ w[k].T) * (hs[k] > 0)
                gw += 1e-5 * w[k]
                for arr, m, v, gr in ((w[k], mw[k], vw[k], gw), (b[k], mb[k], vb[k], gb)):
                    m *= 0.9; m += 0.1 * gr
                    v *= 0.999; v += 0.001 * gr * gr
                    arr -= (lr * np.sqrt(1 - 0.999 ** step) / (1 - 0.9 ** step)) * m / (np.sqrt(v) + 1e-8)
        lr *= 0.7
        model = vn.Mlp(mean.astype(np.float32), std.astype(np.float32), w, b, log_prior)
        acc = float(np.mean(np.argmax(model.log_posteriors(xv), 1) == yv))
        model.save(out)
        print(f"epoch {ep + 1}: validation frame accuracy {acc:.3f} (saved)", flush=True)
    return model


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--utterances", type=int, default=1000)
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--hidden", type=int, default=160)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", type=Path, default=vn.MODEL_PATH)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    vocab = vocabulary()
    t0 = time.perf_counter()
    data = [utterance(rng, vocab) for _ in range(a.utterances)]
    nv = max(1, a.utterances // 10)
    x = np.concatenate([d[0] for d in data[nv:]]); y = np.concatenate([d[1] for d in data[nv:]])  # noqa: E702
    xv = np.concatenate([d[0] for d in data[:nv]]); yv = np.concatenate([d[1] for d in data[:nv]])  # noqa: E702
    print(f"{len(x)} training frames, {len(xv)} validation frames ({time.perf_counter() - t0:.0f} s)", flush=True)
    train(x, y, xv, yv, a.hidden, a.epochs, a.seed, a.output)
    print(f"wrote {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
