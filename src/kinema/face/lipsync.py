"""Automatic lip sync: a phoneme sequence from audio alone, or from audio plus its transcript.

The modern LISET (spec ch08-11 §5.1). Audio is read with :func:`kinema.audio.load_sound` (anything FFmpeg reads),
mixed to mono and resampled to 16 kHz (band-limited, FFT), then decoded with pocketsphinx's
bundled US-English acoustic model -- nothing is downloaded:

- with ``text``: forced alignment of the transcript (pocketsphinx's ``set_align_text`` /
  ``set_alignment``, words from the bundled CMUdict; words it lacks get espeak-ng's pronunciation);
- without (``method="hybrid"``, the default): phone recognition (``allphone`` with the bundled phone
  language model) fused with :mod:`kinema.face.visemenet`'s per-frame viseme-class posteriors by a
  Viterbi pass over the classes (a switch penalty as minimum-duration prior); the key keeps the
  recognised phone where it shows the chosen class, else the class's representative phone;
- ``method="phones"``: the phone recognition alone; ``method="words"``: word recognition with the
  bundled language model, each hypothesis aligned phone by phone (long audio in two overlapping halves
  on two processes, :mod:`kinema.face.wordsplit`) -- the most accurate on natural speech.

Phones (ARPAbet) become the book demo's codes 0..37 (diphthongs AY/AW/OY split in two halves),
times in ms, in a :class:`~kinema.io.phonemes.PhonemeSequence` whose IPA comments give Table 11.2's
values. :func:`viseme_agreement` and :func:`boundary_errors` are the measures the acceptance uses.
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FormatError, InputError
from ..io.phonemes import PhonemeSequence
from .tables import ARPABET_TO_CODE, DEMO_CODES, IPA_BY_NAME, RHUBARB_OF_CODE, arpabet_codes

__all__ = [
    "load_audio", "resample", "align_phones", "recognize_phones", "recognize_words", "recognize_word_phones", "recognize_visemes", "phones_to_sequence", "lipsync", "Phones",
    "class_timeline", "viseme_agreement", "boundary_errors", "code_ipa",
]

RATE = 16000
FRAME_MS = 10  # pocketsphinx frames are 10 ms


@dataclass
class Phones:
    """ARPAbet phones with ``start``/``end`` ms."""

    names: list[str]
    start: NDArray[np.float64]
    end: NDArray[np.float64]


def load_audio(path: str | PathLike[str]) -> tuple[NDArray[np.float64], int]:
    """Mono samples in [-1, 1] and the rate of any file FFmpeg reads (:func:`kinema.audio.load_sound`)."""
    from ..audio import load_sound

    sound = load_sound(path, channels=1)
    return sound.samples[:, 0].astype(np.float64), sound.rate


def _smooth(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n (a fast FFT length)."""
    best = 1 << max(0, (n - 1).bit_length())
    f5 = 1
    while f5 < best:
        f35 = f5
        while f35 < best:
            f = f35
            while f < n:
                f *= 2
            best = min(best, f)
            f35 *= 3
        f5 *= 5
    return best


def resample(x: ArrayLike, rate: int, to: int = RATE) -> NDArray[np.float64]:
    """Band-limited resampling by FFT (exact for the band both rates share).

    The signal is zero-padded to ``p * k`` samples (``p/q`` the reduced rate ratio, ``k`` a fast FFT
    size) so both transforms have smooth lengths; the padding is cut from the result.
    """
    a = np.asarray(x, dtype=np.float64)
    if rate == to or len(a) == 0:
        return a.copy()
    g = math.gcd(int(rate), int(to))
    p, q = int(rate) // g, int(to) // g
    k = _smooth(-(-len(a) // p))
    n, m = p * k, q * k
    spec = np.fft.rfft(a, n)
    out = np.zeros(m // 2 + 1, complex)
    c = min(len(spec), len(out))
    out[:c] = spec[:c]
    y = np.fft.irfft(out, m) * (m / n)
    return y[: int(round(len(a) * to / rate))]


def _pcm16(x: NDArray[np.float64]) -> bytes:
    peak = float(np.abs(x).max(initial=0.0))
    gain = 0.9 / peak if 0 < peak < 0.25 else 1.0  # quiet recordings: normalise (the book's "maximize volume")
    return np.clip(np.round(x * gain * 32767.0), -32768, 32767).astype("<i2").tobytes()


def _model() -> tuple[str, str, str]:
    from pocketsphinx import get_model_path

    root = Path(get_model_path()) / "en-us"
    hmm, dic, phone_lm = root / "en-us", root / "cmudict-en-us.dict", root / "en-us-phone.lm.bin"
    for q in (hmm, dic, phone_lm):
        if not q.exists():
            raise InputError(f"pocketsphinx's bundled model is incomplete: {q} is missing", expected="pip install pocketsphinx (it ships en-us)")
    return str(hmm), str(dic), str(phone_lm)


_WORD = re.compile(r"[a-z0-9']+")


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower().replace("’", "'"))


#: Word search limits: at most 3000 active HMMs and 5 word exits per frame (pocketsphinx's defaults:
#: 30000, unlimited). The tightest of 3000/2000/1500/1000 that left the frame agreement of the tuning
#: sets unchanged (the CD's speech1-2 and 12 espeak-ng sentences; speech3-5, which the tests and the
#: benchmark use, were not looked at): 1.2x faster than the defaults in one process (bench/RESULTS.md).
WORDS_SEARCH = {"maxhmmpf": 3000, "maxwpf": 5}

#: The word recogniser's vocabulary: the bundled language model's most probable words (it has 72,544
#: that CMUdict spells; the dictionary has 126,052). Lip sync needs a word's phones, not its spelling:
#: a rarer word comes out as a common one that sounds like it. The smallest of 40,000 / 20,000 /
#: 10,000 / 5,000 that left the agreement on the tuning set (the CD's speech1-2) unchanged; 1.3x
#: faster than the whole dictionary in one process (CPU time, three interleaved runs).
WORDS_VOCABULARY = 20000


def _word_dict(dic: str, lm: str) -> str:
    """CMUdict cut to the :data:`WORDS_VOCABULARY` words the language model gives the highest
    unigram probability (ties by spelling), every pronunciation kept: made once, then read from
    kinema's cache (:func:`kinema.outputs.cache_folder`), named by the model files it comes from."""
    import hashlib

    from ..outputs import atomic_output, cache_folder
    from .wordsplit import spelling

    stamp = [(str(Path(q).resolve()), Path(q).stat().st_size, Path(q).stat().st_mtime_ns) for q in (dic, lm)]
    key = hashlib.sha1(repr((stamp, WORDS_VOCABULARY)).encode()).hexdigest()[:16]
    out = cache_folder("lipsync") / f"words-{WORDS_VOCABULARY}-{key}.dict"
    if not out.exists():
        from pocketsphinx import NGramModel

        model = NGramModel.readfile(lm)
        lines = Path(dic).read_text(encoding="utf-8").splitlines(keepends=True)
        spelled = [spelling(line.split(" ", 1)[0]) for line in lines]
        prob = {w: model.prob([w]) for w in set(spelled)}
        keep = set(sorted(prob, key=lambda w: (-prob[w], w))[:WORDS_VOCABULARY])
        with atomic_output(out, force=True) as tmp:
            tmp.write_text("".join(line for line, w in zip(lines, spelled) if w in keep), encoding="utf-8")
    return str(out)

_DECODERS: dict[str, object] = {}
_DECODER_LOCK = threading.Lock()


def _decoder(kind: str):  # type: ignore[no-untyped-def]
    """One pocketsphinx decoder per kind ("align", "phones") per process: loading the acoustic
    model costs about as much as aligning a few seconds of speech, so it is done once."""
    from pocketsphinx import Decoder

    dec = _DECODERS.get(kind)
    if dec is None:
        hmm, dic, phone_lm = _model()
        if kind == "align":
            dec = Decoder(hmm=hmm, dict=dic, lm=None, bestpath=False, loglevel="FATAL")
        elif kind == "words":
            lm = str(Path(phone_lm).with_name("en-us.lm.bin"))
            dec = Decoder(hmm=hmm, dict=_word_dict(dic, lm), lm=lm, loglevel="FATAL", **WORDS_SEARCH)
        else:
            # beams 1e-8: as accurate as 1e-20 on the tuning sets, about twice as fast
            dec = Decoder(hmm=hmm, allphone=phone_lm, lm=None, loglevel="FATAL", backtrace=True, beam=1e-8, pbeam=1e-8, lw=1.0)
        _DECODERS[kind] = dec
    return dec


def align_phones(x16: ArrayLike, text: str) -> Phones:
    """Forced alignment of ``text`` to 16 kHz mono audio: ARPAbet phones with times (ms)."""
    words = _words(text)
    if not words:
        raise InputError("the transcript has no words", found=repr(text))
    with _DECODER_LOCK:
        return _align(_decoder("align"), x16, words, text)


def _align(dec, x16: ArrayLike, words: list[str], text: str) -> Phones:  # type: ignore[no-untyped-def]
    for w in sorted(set(words)):
        if dec.lookup_word(w) is None:
            from .espeak import text_to_arpabet

            phones = [p for p in text_to_arpabet(w) if p != "SIL"]
            if phones:
                dec.add_word(w, " ".join(phones), False)
    known = [w for w in words if dec.lookup_word(w) is not None]
    if not known:
        raise InputError("no word of the transcript has a pronunciation", found=repr(text))
    data = _pcm16(np.asarray(x16, dtype=np.float64))
    # (the live cepstral mean is kept from the previous utterance here: reset, it fails more alignments)
    dec.set_align_text(" ".join(known))
    for attempt in range(2):  # a failed word pass is retried once, from this utterance's own cepstral mean
        dec.start_utt()
        dec.process_raw(data, full_utt=True)
        dec.end_utt()
        try:
            dec.set_alignment()
            break
        except RuntimeError:
            if attempt:
                raise InputError("pocketsphinx could not align the transcript to the audio") from None
    dec.start_utt()
    dec.process_raw(data, full_utt=True)
    dec.end_utt()
    names, s, e = [], [], []
    al = dec.get_alignment()
    if al is None:
        raise InputError("pocketsphinx could not align the transcript to the audio")
    for word in al:
        for ph in word:
            names.append(ph.name)
            s.append(ph.start * FRAME_MS)
            e.append((ph.start + ph.duration) * FRAME_MS)
    return Phones(names, np.array(s, np.float64), np.array(e, np.float64))


def _decode(kind: str, pcm: bytes):  # type: ignore[no-untyped-def]
    """One utterance of 16 kHz 16-bit PCM through the ``kind`` decoder; returns it (held under the lock by the caller)."""
    dec = _decoder(kind)
    dec.reinit_feat()  # live CMN would otherwise carry over from the previous utterance (order-dependent results)
    dec.start_utt()
    dec.process_raw(pcm, full_utt=True)
    dec.end_utt()
    return dec


def recognize_phones(x16: ArrayLike) -> Phones:
    """Phone recognition without a transcript (pocketsphinx ``allphone``)."""
    with _DECODER_LOCK:
        segs = list(_decode("phones", _pcm16(np.asarray(x16, dtype=np.float64))).seg())
    names, s, e = [], [], []
    for seg in segs:
        names.append(seg.word)
        s.append(seg.start_frame * FRAME_MS)
        e.append((seg.end_frame + 1) * FRAME_MS)
    return Phones(names, np.array(s, np.float64), np.array(e, np.float64))


#: The hybrid's representative phone of each Rhubarb class (A..H, X) where the recognised phone shows another.
CLASS_PHONE = ("M", "T", "AE", "AA", "AO", "OW", "F", "L", "SIL")
#: Hybrid decoding: weight of the recognised phone's class (log units) and the switch penalty.
#: (Chosen on espeak sentences/voices and the CD's speech1-2, none of which the tests or benchmark use.)
HYBRID_PHONE_WEIGHT = 3.0
HYBRID_SWITCH = 2.0
_NAME_OF_CODE = {codes[0]: name for name, codes in ARPABET_TO_CODE.items() if len(codes) == 1 and not name.startswith("+") and name != "SP"}


def _frame_codes(ph: Phones, n: int) -> NDArray[np.int64]:
    """The demo code of each 10 ms frame (silence outside the phones)."""
    out = np.zeros(n, np.int64)
    for nm, a, b in zip(ph.names, ph.start, ph.end):
        cs = arpabet_codes(nm)
        cut = np.linspace(a, b, len(cs) + 1) / FRAME_MS
        for k, c in enumerate(cs):
            out[int(cut[k]): int(cut[k + 1])] = c
    return out


def recognize_visemes(x16: ArrayLike, phone_weight: float = HYBRID_PHONE_WEIGHT, switch: float = HYBRID_SWITCH) -> Phones:
    """Audio-only lip sync, the hybrid: phone recognition and the viseme-class model decoded together.

    Per 10 ms frame the score of class ``c`` is the model's log posterior plus ``phone_weight``
    where the recognised phone shows ``c``; the best path pays
    ``switch`` at every class change. Frames keep the recognised phone when its class is the
    path's, else take :data:`CLASS_PHONE`.
    """
    from .visemenet import class_log_posteriors, viterbi_classes

    x = np.asarray(x16, dtype=np.float64)
    ph = recognize_phones(x)
    score = class_log_posteriors(x).astype(np.float64)
    n = len(score)
    codes = _frame_codes(ph, n)
    score[np.arange(n), RHUBARB_OF_CODE[codes]] += phone_weight
    path = viterbi_classes(score, switch)
    rep = np.array([arpabet_codes(p)[0] for p in CLASS_PHONE])
    codes = np.where(RHUBARB_OF_CODE[codes] == path, codes, rep[path])
    cut = np.flatnonzero(np.diff(codes)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [n]])
    keep = codes[starts] != 0
    names = [_NAME_OF_CODE[int(c)] for c in codes[starts][keep]]
    return Phones(names, starts[keep] * float(FRAME_MS), ends[keep] * float(FRAME_MS))


def _decode_words_pcm(pcm: bytes):  # type: ignore[no-untyped-def]
    """Recognised words of 16 kHz 16-bit PCM (fillers included) with their phones: the hypothesis
    aligned phone by phone in a second pass over the same utterance (its cepstral mean kept), as a
    :data:`kinema.face.wordsplit.Words` list; the phones are empty where it cannot be aligned."""
    with _DECODER_LOCK:
        dec = _decode("words", pcm)
        words = [(s.word, s.start_frame, s.end_frame, []) for s in dec.seg()]
        try:
            dec.set_alignment()
            dec.start_utt()
            dec.process_raw(pcm, full_utt=True)
            dec.end_utt()
            al = dec.get_alignment()
            if al is not None:
                return [(e.name, e.start, e.start + e.duration - 1, [(ph.name, ph.start, ph.duration) for ph in e]) for e in al]
        except RuntimeError:
            pass
        finally:
            dec.activate_search()  # back to the language model, whatever failed
        return words


def _recognized_words(x16: ArrayLike):  # type: ignore[no-untyped-def]
    from .wordsplit import recognize

    return recognize(_pcm16(np.asarray(x16, dtype=np.float64)), _decode_words_pcm)


def recognize_words(x16: ArrayLike) -> str:
    """Word recognition with the bundled US-English language model (the hypothesis text); audio over
    a few seconds in two overlapping halves on two cores (:mod:`kinema.face.wordsplit`)."""
    from .wordsplit import text_of

    return text_of(_recognized_words(x16))


def recognize_word_phones(x16: ArrayLike) -> Phones | None:
    """Audio-only lip sync by words: the recognised words' phones (each half aligned where it was
    recognised); the recognised text aligned again as a whole where a half could not be aligned;
    None when no word was recognised."""
    from .wordsplit import is_filler, text_of

    words = _recognized_words(x16)
    text = text_of(words)
    if not _words(text):
        return None
    if any(not ph and not is_filler(w) for w, _, _, ph in words):
        return align_phones(x16, text)
    names, s, e = [], [], []
    for _, _, _, ph in words:
        for name, a, n in ph:
            names.append(name)
            s.append(a * FRAME_MS)
            e.append((a + n) * FRAME_MS)
    return Phones(names, np.array(s, np.float64), np.array(e, np.float64))


def code_ipa(codes: ArrayLike) -> NDArray[np.uint32]:
    """Table 11.2's IPA value of each demo code (silence: LISET's 0x005F)."""
    tab = np.array([0x5F] + [IPA_BY_NAME[n] for n in DEMO_CODES[1:]], np.uint32)
    return tab[np.asarray(codes, dtype=np.int64)]


def phones_to_sequence(ph: Phones, duration_ms: float, name: str = "PSEQ") -> PhonemeSequence:
    """Demo codes with integer ms times: contiguous keys from 0 to the end of the audio (gaps and
    the edges are silence), diphthongs split in halves, neighbours with the same code merged."""
    codes: list[int] = []
    start: list[float] = []
    end: list[float] = []
    for n, a, b in zip(ph.names, ph.start, ph.end):
        cs = arpabet_codes(n)
        cut = np.linspace(a, b, len(cs) + 1)
        for k, c in enumerate(cs):
            codes.append(c)
            start.append(cut[k])
            end.append(cut[k + 1])
    out_c: list[int] = []
    out_s: list[int] = []
    out_e: list[int] = []
    t = 0
    total = int(round(duration_ms))
    for c, a, b in zip(codes, start, end):
        a_i, b_i = int(round(a)), int(round(b))
        if b_i <= t:
            continue
        a_i = max(a_i, t)
        if a_i > t:  # a gap: silence
            out_c.append(0)
            out_s.append(t)
            out_e.append(a_i)
        out_c.append(c)
        out_s.append(a_i)
        out_e.append(b_i)
        t = b_i
    if t < total:
        out_c.append(0)
        out_s.append(t)
        out_e.append(total)
    # merge equal neighbours (e.g. SIL SIL)
    mc, ms, me = [], [], []
    for c, a, b in zip(out_c, out_s, out_e):
        if mc and mc[-1] == c and ms[-1] < me[-1] and c == 0:
            me[-1] = b
        else:
            mc.append(c)
            ms.append(a)
            me.append(b)
    if not mc:
        mc, ms, me = [0], [0], [max(total, 1)]
    return PhonemeSequence(mc, ms, me, name=name, ipa=code_ipa(mc))


METHODS = ("hybrid", "phones", "words")


def lipsync(audio: str | PathLike[str], text: str | None = None, name: str = "PSEQ", *, method: str = "hybrid") -> tuple[PhonemeSequence, Phones]:
    """The phoneme sequence of an audio file and the raw phones.

    With ``text``: forced alignment to it. Without: ``method="hybrid"`` (default) fuses phone
    recognition with the viseme-class model (:func:`recognize_visemes`); ``"phones"`` is the
    phone recognition alone; ``"words"`` recognises words with the bundled language model and
    aligns those (the best on natural recordings). Measured in bench/RESULTS.md.
    """
    if method not in METHODS:
        raise InputError(f"unknown lip sync method {method!r}", expected="'hybrid', 'phones' or 'words'")
    x, rate = load_audio(audio)
    if len(x) == 0:
        raise FormatError("the audio is empty", path=Path(audio))
    x16 = resample(x, rate)
    ph: Phones | None = None
    if text and text.strip():
        ph = align_phones(x16, text)
    elif method == "words":
        ph = recognize_word_phones(x16)  # None: nothing recognised, phones below
    if ph is None:
        ph = recognize_visemes(x16) if method == "hybrid" else recognize_phones(x16)
    return phones_to_sequence(ph, 1000.0 * len(x) / rate, name), ph


# -- measures ---------------------------------------------------------------------------------


def class_timeline(seq: PhonemeSequence, t_ms: ArrayLike, classes: ArrayLike = RHUBARB_OF_CODE) -> NDArray[np.int64]:
    """The viseme class (default Rhubarb A..X index) of the key holding each time (gaps: silence)."""
    from .track import PhonemeTrack

    code = PhonemeTrack(seq).code_at(np.asarray(t_ms, dtype=np.float64))
    tab = np.asarray(classes, dtype=np.int64)
    return tab[np.clip(code, 0, len(tab) - 1)]


def viseme_agreement(a: PhonemeSequence, b: PhonemeSequence, frame_ms: float = 1000.0 / 30.0, classes: ArrayLike = RHUBARB_OF_CODE,
                     until_ms: float | None = None) -> float:
    """Fraction of video frames (default 30 fps, frame centres) on which both show the same class."""
    end = until_ms if until_ms is not None else max(a.length_ms, b.length_ms)
    t = np.arange(frame_ms / 2, end, frame_ms)
    if len(t) == 0:
        return 1.0
    return float(np.mean(class_timeline(a, t, classes) == class_timeline(b, t, classes)))


def boundary_errors(reference: ArrayLike, predicted: ArrayLike) -> NDArray[np.float64]:
    """For each reference boundary (ms), the distance to the nearest predicted one."""
    ref = np.asarray(reference, dtype=np.float64)
    pred = np.sort(np.asarray(predicted, dtype=np.float64))
    if len(pred) == 0:
        return np.full(len(ref), np.inf)
    i = np.clip(np.searchsorted(pred, ref), 1, len(pred) - 1) if len(pred) > 1 else np.zeros(len(ref), int)
    lo = np.abs(ref - pred[np.maximum(i - 1, 0)])
    hi = np.abs(ref - pred[i])
    return np.minimum(lo, hi)

