"""Automatic lip sync: seconds of audio processed per second (``lipsync_realtime_factor``), and accuracy.

Speed: ``kinema.face.lipsync.lipsync`` on the CD's ``speech3-5.wav`` (7.7 + 5.6 + 8.7 s of speech)
with their transcripts (forced alignment), warm (the pocketsphinx model loaded once per process,
as the library does), best of the repetitions; also the cold first call (model loading included)
and phone recognition without a transcript. The peer is pocketsphinx itself: the same two
alignment passes on audio already at 16 kHz, called directly with a warm decoder -- the floor
kinema's reading, resampling and conversion sit on (ratio < 1 means kinema's overhead). The
goal is >= 5x real time. Without the CD data, three espeak-ng sentences are used instead.
Audio-only speeds beside it: the hybrid (the default without a transcript: phone recognition
fused with the viseme-class model), phones alone, words.

Accuracy (the acceptance figures, not timings): frame agreement (30 fps, Rhubarb classes) with the
CD's LWV phonemes for speech3-5, and on espeak-ng speech the median boundary error and frame
agreement against espeak's own phoneme events -- with the transcript, and without it by the
hybrid, by phones alone and by words; the hybrid also on voices its model never heard in training.
"""

from __future__ import annotations

import os
import tempfile
import time
import wave
from pathlib import Path

import numpy as np

from .common import Result

NAME = "lipsync"

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
DATA = SHARED / "book" / "cd" / "Chap11" / "Data"
#: espeak voices the viseme model never heard in training (tools/train_visemes.py)
HELD_OUT_VOICES = ["en-gb-x-rp", "en-029", "en-us+f2"]
SENTENCES = ["Hello and welcome to the soccer report.", "The quick brown fox jumps over the lazy dog.",
             "She sells sea shells by the sea shore."]


def _inputs(tmp: Path) -> list[tuple[Path, str]]:
    if all((DATA / f"speech{n}.lwv").exists() for n in (3, 4, 5)):
        from kinema.io.lwv import read_lwv

        return [(DATA / f"speech{n}.wav", read_lwv(DATA / f"speech{n}.lwv").transcript()) for n in (3, 4, 5)]
    from kinema.face.espeak import synthesize

    out = []
    for k, text in enumerate(SENTENCES):
        sp = synthesize(text)
        p = tmp / f"s{k}.wav"
        with wave.open(str(p), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(sp.rate)
            w.writeframes(sp.samples.astype("<i2").tobytes())
        out.append((p, text))
    return out


def _duration(p: Path) -> float:
    with wave.open(str(p)) as w:
        return w.getnframes() / w.getframerate()


def run(quick: bool = False) -> list[Result]:
    from kinema.face import lipsync as ls

    reps = 1 if quick else 3
    results: list[Result] = []
    with tempfile.TemporaryDirectory() as td:
        inputs = _inputs(Path(td))
        audio_s = sum(_duration(p) for p, _ in inputs)
        ls._DECODERS.clear()
        t0 = time.perf_counter()
        ls.lipsync(inputs[0][0], inputs[0][1])
        cold = _duration(inputs[0][0]) / (time.perf_counter() - t0)

        def all_files(text: bool, method: str = "phones") -> float:
            t = time.perf_counter()
            for p, tx in inputs:
                ls.lipsync(p, tx if text else None, method=method)
            return time.perf_counter() - t

        # the peer: pocketsphinx's two alignment passes alone, on prepared 16 kHz PCM
        prepared = []
        for p, tx in inputs:
            x, r = ls.load_audio(p)
            prepared.append((ls._pcm16(ls.resample(x, r)), " ".join(ls._words(tx))))
        dec = ls._decoder("align")

        def peer() -> float:
            t = time.perf_counter()
            for data, tx in prepared:
                dec.set_align_text(tx)
                dec.start_utt(); dec.process_raw(data, full_utt=True); dec.end_utt()  # noqa: E702
                dec.set_alignment()
                dec.start_utt(); dec.process_raw(data, full_utt=True); dec.end_utt()  # noqa: E702
                dec.get_alignment()
            return time.perf_counter() - t

        # kinema and the peer alternate, so a load change on the shared machine hits both
        best_k = best_p = np.inf
        for _ in range(reps):
            best_k = min(best_k, all_files(True))
            best_p = min(best_p, peer())
        warm, raw = audio_s / best_k, audio_s / best_p
        audio_only = audio_s / min(all_files(False) for _ in range(reps))
        hybrid = audio_s / min(all_files(False, "hybrid") for _ in range(reps))
        all_files(False, "words")  # starts the word recogniser's worker process (as the first call of a session does)
        words = audio_s / min(all_files(False, "words") for _ in range(reps))
        os.environ["KINEMA_LIPSYNC_WORKERS"] = "0"
        try:
            words_1 = audio_s / min(all_files(False, "words") for _ in range(reps))
        finally:
            del os.environ["KINEMA_LIPSYNC_WORKERS"]
        src = "CD speech3-5" if inputs[0][0].parent == DATA else "espeak-ng sentences"
        results.append(Result("lipsync_realtime_factor", warm, "x real time", peer="pocketsphinx alignment alone", peer_value=raw,
                              notes=f"{src}, {audio_s:.1f} s of audio, with transcripts, warm decoder; goal >= 5"))
        results.append(Result("lipsync_realtime_factor_cold", cold, "x real time", notes="first call, acoustic model loading included"))
        results.append(Result("lipsync_realtime_factor_hybrid", hybrid, "x real time",
                              notes="no transcript: phone recognition + viseme-class model (the default); goal >= 5"))
        results.append(Result("lipsync_realtime_factor_audio_only", audio_only, "x real time", notes="phone recognition, no transcript"))
        results.append(Result("lipsync_realtime_factor_words", words, "x real time",
                              notes="no transcript: word recognition (20,000-word vocabulary, two halves on 2 processes), each hypothesis aligned; goal >= 5"))
        results.append(Result("lipsync_realtime_factor_words_1core", words_1, "x real time", notes="the same in one process (KINEMA_LIPSYNC_WORKERS=0)"))
        results += _accuracy(ls)
    return results


def _accuracy(ls) -> list[Result]:  # type: ignore[no-untyped-def]
    out: list[Result] = []
    if all((DATA / f"speech{n}.lwv").exists() for n in (3, 4, 5)):
        from kinema.io.lwv import lwv_to_sequence, read_ipa, read_lwv

        tab = read_ipa(DATA / "Phoneme.ipa")
        for tag in ("text", "hybrid", "audio_only", "words"):
            agree = []
            for n in (3, 4, 5):
                lwv = read_lwv(DATA / f"speech{n}.lwv")
                seq, _ = ls.lipsync(DATA / f"speech{n}.wav", lwv.transcript() if tag == "text" else None,
                                     method={"words": "words", "hybrid": "hybrid"}.get(tag, "phones"))
                agree.append(ls.viseme_agreement(lwv_to_sequence(lwv, tab), seq))
            out.append(Result(f"lipsync_cd_lwv_agreement_{tag}", 100 * min(agree), "% frames (worst of 3)",
                              notes="speech3/4/5: " + " ".join(f"{100 * a:.1f}" for a in agree) + "; goal >= 60"))
    from kinema.face.espeak import synthesize

    for tag, voice in (("text", "en-us"), ("hybrid", "en-us"), ("hybrid_held_out_voices", None), ("audio_only", "en-us"), ("words", "en-us")):
        errs, agree = [], []
        for k, text in enumerate(SENTENCES):
            sp = synthesize(text, voice=voice or HELD_OUT_VOICES[k % len(HELD_OUT_VOICES)])
            names, s, e = sp.arpabet()
            ref = ls.phones_to_sequence(ls.Phones(names, s, e), sp.duration_ms)
            x16 = ls.resample(sp.samples / 32768.0, sp.rate)
            if tag == "text":
                ph = ls.align_phones(x16, text)
            elif tag == "audio_only":
                ph = ls.recognize_phones(x16)
            elif tag == "words":  # why words is not the default: the language model misreads synthetic voices
                ph = ls.recognize_word_phones(x16) or ls.recognize_phones(x16)
            else:
                ph = ls.recognize_visemes(x16)
            seq = ls.phones_to_sequence(ph, sp.duration_ms)
            errs.append(ls.boundary_errors(ref.start[1:], seq.start[1:]))
            agree.append(ls.viseme_agreement(ref, seq))
        out.append(Result(f"lipsync_espeak_median_boundary_{tag}", float(np.median(np.concatenate(errs))), "ms", higher_is_better=False, notes="goal <= 50"))
        out.append(Result(f"lipsync_espeak_agreement_{tag}", 100 * min(agree), "% frames (worst of 3)",
                          notes=" ".join(f"{100 * a:.1f}" for a in agree) + "; goal >= 70"))
    return out


