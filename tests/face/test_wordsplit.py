"""Word recognition in two overlapping halves (kinema.face.wordsplit): the seam, the stitching,
and the worker process giving what this process gives."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.face import espeak, wordsplit
from kinema.face.lipsync import _decode_words_pcm, _pcm16, recognize_words, resample


def test_seam_is_the_quiet_gap_in_the_middle():
    rng = np.random.default_rng(1)
    x = rng.normal(0, 0.3, 16000 * 6)
    x[16000 * 3 - 800: 16000 * 3 + 800] *= 0.001  # 100 ms of near silence centred at 3.0 s
    x[16000 * 1: 16000 * 1 + 3200] = 0.0  # a longer silence outside the middle fifth: not chosen
    assert abs(wordsplit.split_frame(x) - 300) <= 1


def test_stitch_keeps_each_word_in_the_half_holding_its_midpoint():
    first = [("<s>", 0, 3), ("the", 4, 20), ("ball(2)", 21, 60), ("went", 61, 110), ("[NOISE]", 111, 115)]
    second = [("<sil>", 0, 5), ("all", 6, 9), ("went", 11, 60), ("in", 61, 80), ("</s>", 81, 90)]
    # seam at frame 100, second half starts at frame 50: "went" (61-110, midpoint 85.5) is the
    # first half's; the second's "all" (56-59) and "went" (61-110) are before the seam: dropped
    assert wordsplit.stitch(first, second, seam=100, offset=50) == "the ball went in"
    assert wordsplit.stitch(first, [], seam=10 ** 6, offset=0) == "the ball went"


def test_worker_recognises_what_this_process_does():
    """The second half goes to another process: it must decode exactly as this one would."""
    text = "The goalkeeper blocked every shot in the second half of the match and then we scored twice."
    sp = espeak.synthesize(text)
    pcm = _pcm16(resample(sp.samples / 32768.0, sp.rate))
    w = wordsplit.worker()
    assert w is not None  # CI machines have two cores
    with w.lock:
        w.send(pcm)
        there = w.receive()
    here = _decode_words_pcm(pcm)
    assert there == here and len([w for w, _, _ in here if w.isalpha()]) >= 5
    # long enough to be split: the stitched words are real words, in order, none twice at the seam
    words = recognize_words(resample(sp.samples / 32768.0, sp.rate)).split()
    assert len(words) >= 5 and all(not w.startswith(("<", "[")) for w in words)


def test_a_dead_worker_falls_back_to_this_process(monkeypatch):
    """The worker killed: a warning, the same words from this process, a new worker next time."""
    text = "We will meet again next week to practice our passing and our shooting."
    sp = espeak.synthesize(text)
    x16 = resample(sp.samples / 32768.0, sp.rate)
    expected = recognize_words(x16)
    w = wordsplit.worker()
    assert w is not None
    w.proc.kill()
    w.proc.wait()
    monkeypatch.setattr(wordsplit, "_WARNED", False)
    with pytest.warns(RuntimeWarning, match="one core"):
        again = recognize_words(x16)
    assert again == expected
    assert wordsplit.worker() is not w and wordsplit.worker().proc.poll() is None
    monkeypatch.setenv("KINEMA_LIPSYNC_WORKERS", "0")  # one process: the whole audio in one pass
    assert wordsplit.worker() is None
    assert recognize_words(x16) == wordsplit.stitch(_decode_words_pcm(_pcm16(x16)), [], 10 ** 9, 0)
