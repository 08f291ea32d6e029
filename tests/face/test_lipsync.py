"""Automatic lip sync against independent timings: espeak-ng's own phoneme events, and the CD's LISET marks.

The acceptance bar (issue 13): on espeak-ng speech, median boundary error <= 50 ms and >= 70 % of
frames on the same viseme class as espeak's phonemes; on the CD's speech3-5, >= 60 % of frames agree
with the CD's own .lwv phonemes. Classes are Rhubarb's mouth shapes (A-H, X); frames are 30 fps.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import shared_path
from kinema.cli import main
from kinema.face import espeak
from kinema.face.lipsync import Phones, align_phones, boundary_errors, lipsync, phones_to_sequence, recognize_phones, resample, viseme_agreement
from kinema.face.tables import DEMO_CODE_BY_NAME
from kinema.io.lwv import lwv_to_sequence, read_ipa, read_lwv
from kinema.io.phonemes import read_sequence
from kinema.io.rhubarb import from_keys, read_rhubarb_json

# Not the sentences the module was developed on.
SENTENCES = [
    "Please call Stella and ask her to bring these things with her from the store.",
    "The goalkeeper blocked every shot in the second half of the match.",
    "We will meet again next week to practice our passing.",
]


def _reference(sp: espeak.Speech):
    names, s, e = sp.arpabet()
    return phones_to_sequence(Phones(names, s, e), sp.duration_ms)


@pytest.fixture(scope="module")
def spoken():
    return [(text, espeak.synthesize(text)) for text in SENTENCES]


def test_espeak_events_are_real_timings(spoken):
    text, sp = spoken[0]
    assert sp.rate == 22050 and len(sp.samples) > sp.rate  # over a second of audio
    assert np.all(np.diff(sp.times) >= 0) and sp.times[-1] <= sp.duration_ms
    names, _, _ = sp.arpabet()
    assert names[:3] == ["P", "L", "IY"]  # "Please"
    # silence where espeak says silence, sound where it says a vowel
    x = sp.samples.astype(np.float64)
    i = names.index("IY")
    _, s, e = sp.arpabet()
    vowel = x[int(s[i] * sp.rate / 1000): int(e[i] * sp.rate / 1000)]
    assert np.sqrt(np.mean(vowel ** 2)) > 1000
    slow, again = espeak.synthesize("hello there", rate_wpm=120), espeak.synthesize("hello there")
    assert slow.duration_ms > 1.3 * again.duration_ms  # the rate applies to one call only


def test_aligned_lipsync_meets_espeak_timings(spoken):
    errs, agree = [], []
    for text, sp in spoken:
        ref = _reference(sp)
        x16 = resample(sp.samples / 32768.0, sp.rate)
        seq = phones_to_sequence(align_phones(x16, text), sp.duration_ms)
        errs.append(boundary_errors(ref.start[1:], seq.start[1:]))
        agree.append(viseme_agreement(ref, seq))
    med = float(np.median(np.concatenate(errs)))
    print(f"espeak, aligned: median boundary error {med:.1f} ms, frame agreement {np.round(agree, 3)}")
    assert med <= 50.0
    assert min(agree) >= 0.70


def test_audio_only_lipsync_is_far_above_chance(spoken):
    """Phone recognition without the transcript is much weaker on synthetic speech (measured and
    reported in bench/RESULTS.md); it must still follow the speech far better than chance (1/9)."""
    agree = []
    for _text, sp in spoken:
        ref = _reference(sp)
        seq = phones_to_sequence(recognize_phones(resample(sp.samples / 32768.0, sp.rate)), sp.duration_ms)
        agree.append(viseme_agreement(ref, seq))
    print(f"espeak, audio only: frame agreement {np.round(agree, 3)}")
    assert np.mean(agree) > 0.35


@pytest.mark.shared
@pytest.mark.parametrize("n", [3, 4, 5])
def test_cd_speech_agrees_with_its_lwv(n):
    data = shared_path("book", "cd", "Chap11", "Data")
    lwv = read_lwv(data / f"speech{n}.lwv")
    ref = lwv_to_sequence(lwv, read_ipa(data / "Phoneme.ipa"))
    seq, _ = lipsync(data / f"speech{n}.wav", lwv.transcript())
    a = viseme_agreement(ref, seq)
    print(f"speech{n}: {a:.3f} of frames agree with the LWV")
    assert a >= 0.60


def test_boundary_errors_and_agreement_by_hand():
    assert boundary_errors([100, 200, 300], [90, 260]).tolist() == [10, 60, 40]
    a = phones_to_sequence(Phones(["M", "AA"], np.array([0.0, 100.0]), np.array([100.0, 200.0])), 200)
    b = phones_to_sequence(Phones(["M", "AA"], np.array([0.0, 150.0]), np.array([150.0, 200.0])), 200)
    # 10 ms frames at 5, 15, ... 195: they differ on 105..145 (5 of 20 frames)
    assert viseme_agreement(a, b, frame_ms=10) == pytest.approx(0.75)
    seq = phones_to_sequence(Phones(["AY"], np.array([100.0]), np.array([300.0])), 400)
    assert seq.codes.tolist() == [0, DEMO_CODE_BY_NAME["aa"], DEMO_CODE_BY_NAME["ih"], 0]
    assert seq.start.tolist() == [0, 100, 200, 300] and seq.end.tolist() == [100, 200, 300, 400]


def test_rhubarb_cues():
    cues = from_keys(np.array([0, 100, 200, 205, 400]), np.array([100, 200, 205, 400, 500]), np.array([8, 0, 3, 3, 8]))
    # the 5 ms D (under Rhubarb's 10 ms resolution) joins the A before it; the next D starts a cue
    assert cues.values == ["X", "A", "D", "X"]
    assert cues.start.tolist() == [0.0, 0.1, 0.205, 0.4] and cues.end.tolist() == [0.1, 0.205, 0.4, 0.5]
    assert cues.to_tsv().splitlines() == ["0.00\tX", "0.10\tA", "0.20\tD", "0.40\tX", "0.50\tX"]


def test_cli_lipsync(tmp_path, capsys, spoken):
    import wave

    text, sp = spoken[1]
    wav = tmp_path / "s.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(sp.rate)
        w.writeframes(sp.samples.astype("<i2").tobytes())
    out, js = tmp_path / "s.x", tmp_path / "s.json"
    assert main(["lipsync", str(wav), "--text", text, "-o", str(out), "--json", str(js)]) == 0
    seq = read_sequence(out)
    assert seq.length_ms == pytest.approx(sp.duration_ms, abs=2)
    cues = read_rhubarb_json(js)
    assert json.loads(js.read_text())["metadata"]["soundFile"] == "s.wav"
    assert "X" in cues.values and set(cues.values) <= set("ABCDEFGHX") and len(set(cues.values)) >= 5
    assert viseme_agreement(_reference(sp), seq) >= 0.70
    # no overwrite without --force; bad audio: an error and nothing written
    assert main(["lipsync", str(wav), "--text", text, "-o", str(out)]) == 2
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF\x10\x00\x00\x00WAVEjunk")
    assert main(["lipsync", str(bad), "-o", str(tmp_path / "b.x")]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "bad.wav" in err and "Traceback" not in err
    assert not (tmp_path / "b.x").exists()


@pytest.mark.shared
def test_cd_speech_without_transcript_words_method():
    """No transcript: word recognition (bundled language model, two overlapping halves on two
    processes) then alignment, on the CD's natural speech3-5 (the acceptance's >= 60 % of frames;
    measured 62.1 / 72.6 / 73.6 %)."""
    data = shared_path("book", "cd", "Chap11", "Data")
    tab = read_ipa(data / "Phoneme.ipa")
    agree = []
    for n in (3, 4, 5):
        seq, _ = lipsync(data / f"speech{n}.wav", None, method="words")
        agree.append(viseme_agreement(lwv_to_sequence(read_lwv(data / f"speech{n}.lwv"), tab), seq))
    print("speech3-5 without transcript (words):", " ".join(f"{a:.3f}" for a in agree))
    assert min(agree) >= 0.60


def test_stereo_44k_and_a_word_the_dictionary_lacks(tmp_path):
    """Any rate and channel count; a word CMUdict lacks ("Zorblax") gets espeak-ng's pronunciation."""
    import wave

    text = "Captain Zorblax is waiting at the gate."
    sp = espeak.synthesize(text)
    x = resample(sp.samples / 32768.0, sp.rate, 44100)
    stereo = np.stack([x, 0.5 * x], axis=1)
    wav = tmp_path / "z.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(44100)
        w.writeframes(np.clip(stereo * 32767, -32768, 32767).astype("<i2").tobytes())
    seq, phones = lipsync(wav, text)
    assert "Z" in phones.names and "B" in phones.names  # zorblax was aligned, not dropped
    assert viseme_agreement(_reference(sp), seq) >= 0.70
