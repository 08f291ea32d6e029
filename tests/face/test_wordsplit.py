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
    first = [("<s>", 0, 3, [("SIL", 0, 4)]), ("the", 4, 20, [("DH", 4, 7), ("AH", 11, 10)]), ("ball(2)", 21, 60, [("B", 21, 40)]),
             ("went", 61, 110, [("W", 61, 50)]), ("[NOISE]", 111, 115, [("+NSN+", 111, 5)])]
    second = [("<sil>", 0, 5, [("SIL", 0, 6)]), ("all", 6, 9, [("AO", 6, 4)]), ("went", 11, 60, [("W", 11, 20), ("EH", 31, 30)]),
              ("in", 61, 80, [("IH", 61, 10), ("N", 71, 10)]), ("</s>", 81, 90, [("SIL", 81, 10)])]
    # seam at frame 100, second half starts at frame 50: "went" (61-110, midpoint 85.5) is the
    # first half's; the second's "all" (56-59) and "went" (61-110) are before the seam: dropped
    words = wordsplit.stitch(first, second, seam=100, offset=50)
    assert [w for w, _, _, _ in words] == ["<s>", "the", "ball(2)", "went", "in", "</s>"]
    assert words[4] == ("in", 111, 130, [("IH", 111, 10), ("N", 121, 10)])  # frames made absolute, phones too
    assert words[3] == first[3]
    assert wordsplit.text_of(words) == "the ball went in"
    assert wordsplit.text_of(wordsplit.stitch(first, [], seam=10 ** 6, offset=0)) == "the ball went"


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
    assert there == here and len([w for w, _, _, _ in here if w.isalpha()]) >= 5
    # each word carries its phones, inside the word and in order
    assert all(ph and ph[0][1] == a and ph[-1][1] + ph[-1][2] - 1 == b for _, a, b, ph in here)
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
    assert recognize_words(x16) == wordsplit.text_of(_decode_words_pcm(_pcm16(x16)))


def test_word_vocabulary_is_the_language_models_most_probable_words(tmp_path, monkeypatch):
    """The recogniser's dictionary: exactly WORDS_VOCABULARY spellings, those the bundled language
    model ranks highest (checked against the model here), every pronunciation of each, made once
    into kinema's cache folder and reused."""
    import re
    from pathlib import Path

    from pocketsphinx import NGramModel

    from kinema.face import lipsync

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    _, dic, phone_lm = lipsync._model()
    lm = str(Path(phone_lm).with_name("en-us.lm.bin"))
    cut = Path(lipsync._word_dict(dic, lm))
    assert cut.parent == tmp_path / "kinema" / "lipsync"
    lines = Path(dic).read_text(encoding="utf-8").splitlines()
    kept = cut.read_text(encoding="utf-8").splitlines()
    assert set(kept) <= set(lines)

    def spelled(line: str) -> str:
        return re.sub(r"\(\d+\)$", "", line.split(" ", 1)[0])

    words = {spelled(x) for x in kept}
    assert len(words) == lipsync.WORDS_VOCABULARY
    assert len(kept) == sum(spelled(x) in words for x in lines)  # all pronunciations of a kept word
    model = NGramModel.readfile(lm)
    dropped = {spelled(x) for x in lines} - words
    assert min(model.prob([w]) for w in words) >= max(model.prob([w]) for w in dropped)
    assert {"the", "goal", "ball", "match"} <= words
    stamp = cut.stat().st_mtime_ns
    assert lipsync._word_dict(dic, lm) == str(cut) and cut.stat().st_mtime_ns == stamp  # reused, not rewritten


def test_cache_folder_falls_back_to_the_temporary_folder(tmp_path, monkeypatch):
    from kinema.outputs import cache_folder

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "c"))
    assert cache_folder("x") == tmp_path / "c" / "kinema" / "x" and (tmp_path / "c" / "kinema" / "x").is_dir()
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    assert cache_folder("x") == tmp_path / "tmp" / "kinema-x"


def test_words_without_phones_are_aligned_again_as_text(monkeypatch):
    """A half whose hypothesis could not be aligned (its words have no phones): the recognised text
    is aligned as a whole instead; nothing recognised: None (lipsync then recognises phones)."""
    from kinema.face import lipsync

    text = "The goalkeeper blocked every shot in the second half."
    sp = espeak.synthesize(text)
    x16 = resample(sp.samples / 32768.0, sp.rate)
    words = [("<s>", 0, 9, [("SIL", 0, 10)]), ("the", 10, 20, []), ("goalkeeper", 21, 80, []), ("</s>", 81, 90, [("SIL", 81, 10)])]
    monkeypatch.setattr(lipsync, "_recognized_words", lambda x: words)
    got = lipsync.recognize_word_phones(x16)
    want = lipsync.align_phones(x16, "the goalkeeper")
    assert got.names == want.names and np.array_equal(got.start, want.start) and np.array_equal(got.end, want.end)
    monkeypatch.setattr(lipsync, "_recognized_words", lambda x: [("<s>", 0, 9, [("SIL", 0, 10)]), ("<sil>", 10, 90, [("SIL", 10, 81)])])
    assert lipsync.recognize_word_phones(x16) is None
    # all words aligned: their own phones, frames in ms
    monkeypatch.setattr(lipsync, "_recognized_words", lambda x: [("<s>", 0, 9, [("SIL", 0, 10)]), ("he", 10, 20, [("HH", 10, 5), ("IY", 15, 6)])])
    ph = lipsync.recognize_word_phones(x16)
    assert ph.names == ["SIL", "HH", "IY"] and ph.start.tolist() == [0, 100, 150] and ph.end.tolist() == [100, 150, 210]
