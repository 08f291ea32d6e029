"""espeak-ng through its C library (ctypes): speech with its own phoneme timings, and text -> phonemes.

The espeak-ng CLI's ``--pho`` needs an MBROLA voice (absent here), so timings come from the
library's synthesis callback: with ``espeakINITIALIZE_PHONEME_EVENTS`` every phoneme arrives as
an event (type 7) carrying its start in ms (``audio_position``) and its mnemonic
(espeak's ASCII phoneme names: ``aI``, ``T``, ``@``, ``tS`` ...), beside the audio samples.
:data:`ESPEAK_TO_ARPABET` maps those mnemonics onto ARPAbet (hence onto the book's codes).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["available", "synthesize", "Speech", "ESPEAK_TO_ARPABET", "espeak_arpabet", "text_to_arpabet"]

_LOCK = threading.Lock()
_LIB: ctypes.CDLL | None = None
_RATE = 0

#: espeak-ng English mnemonics -> ARPAbet phones (diphthongs and r-coloured vowels as two).
ESPEAK_TO_ARPABET: dict[str, tuple[str, ...]] = {
    "a": ("AE",), "aa": ("AE",), "a#": ("AX",), "A:": ("AA",), "A@": ("AA", "R"), "A": ("AA",), "0": ("AA",),
    "aI": ("AY",), "aI@": ("AY", "AX"), "aI3": ("AY", "ER"), "aU": ("AW",), "aU@": ("AW", "AX"),
    "E": ("EH",), "e": ("EH",), "e@": ("EH", "R"), "eI": ("EY",), "3:": ("ER",), "3": ("ER",), "@": ("AX",),
    "@2": ("AX",), "@5": ("AX",), "@L": ("AX", "L"), "@r": ("ER",), "i": ("IY",), "i:": ("IY",), "I": ("IH",),
    "I2": ("IH",), "I#": ("IH",), "i@": ("IH", "AX"), "i@3": ("IH", "ER"), "IR": ("ER",), "O:": ("AO",), "O": ("AO",),
    "O@": ("AO", "R"), "o@": ("AO", "R"), "OI": ("OY",), "oU": ("OW",), "o": ("OW",), "U": ("UH",), "u:": ("UW",),
    "U@": ("UH", "AX"), "V": ("AH",), "VR": ("ER",), "u": ("UW",),
    "p": ("P",), "b": ("B",), "t": ("T",), "d": ("D",), "k": ("K",), "g": ("G",), "f": ("F",), "v": ("V",),
    "T": ("TH",), "D": ("DH",), "s": ("S",), "z": ("Z",), "S": ("SH",), "Z": ("ZH",), "h": ("HH",), "m": ("M",),
    "n": ("N",), "N": ("NG",), "l": ("L",), "r": ("R",), "w": ("W",), "j": ("Y",), "tS": ("CH",), "dZ": ("JH",),
    "t#": ("T",), "d#": ("D",), "?": ("T",), "l/": ("L",), "r-": ("R",), "n-": ("N",), "m-": ("M",), "z#": ("Z",),
    "_": ("SIL",), "_:": ("SIL",), "_!": ("SIL",), "_^_": ("SIL",), "": ("SIL",),
}


def espeak_arpabet(mnemonic: str) -> tuple[str, ...]:
    """ARPAbet phones for an espeak mnemonic (stress marks and unknown suffixes stripped)."""
    m = mnemonic.strip().lstrip("'\",%=")
    while m and m not in ESPEAK_TO_ARPABET:
        m = m[:-1]
    return ESPEAK_TO_ARPABET.get(m, ("SIL",))


class _ID(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint), ("text_position", ctypes.c_int),
                ("length", ctypes.c_int), ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _ID)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))


def _lib() -> ctypes.CDLL:
    global _LIB, _RATE
    if _LIB is None:
        name = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
        try:
            lib = ctypes.CDLL(name)
        except OSError:
            raise InputError("espeak-ng's library (libespeak-ng.so.1) is not installed", expected="apt-get install espeak-ng") from None
        rate = lib.espeak_Initialize(2, 0, None, 1)  # synchronous, phoneme events
        if rate <= 0:
            raise InputError("espeak-ng failed to initialise (no espeak-ng-data?)")
        lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p]
        lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
        lib.espeak_TextToPhonemes.restype = ctypes.c_char_p
        lib.espeak_TextToPhonemes.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, ctypes.c_int]
        _LIB, _RATE = lib, rate
    return _LIB


def available() -> bool:
    try:
        _lib()
        return True
    except InputError:
        return False


@dataclass
class Speech:
    """Synthesised speech: ``samples`` (int16 mono at ``rate``) and its phoneme events
    (``times`` ms, espeak ``mnemonics``), plus word starts (``word_times`` ms)."""

    samples: NDArray[np.int16]
    rate: int
    times: NDArray[np.float64]
    mnemonics: list[str]
    word_times: NDArray[np.float64]

    @property
    def duration_ms(self) -> float:
        return 1000.0 * len(self.samples) / self.rate

    def arpabet(self) -> tuple[list[str], NDArray[np.float64], NDArray[np.float64]]:
        """The events as ARPAbet phones with ``(start, end)`` ms: a phone ends where the next event
        starts; two-phone mnemonics split their span in half."""
        ends = np.append(self.times[1:], self.duration_ms)
        phones: list[str] = []
        s: list[float] = []
        e: list[float] = []
        for m, a, b in zip(self.mnemonics, self.times, ends):
            ps = espeak_arpabet(m)
            cut = np.linspace(a, b, len(ps) + 1)
            for k, p in enumerate(ps):
                phones.append(p)
                s.append(float(cut[k]))
                e.append(float(cut[k + 1]))
        return phones, np.array(s), np.array(e)


def synthesize(text: str, voice: str = "en-us", rate_wpm: int | None = None) -> Speech:
    """Speak ``text`` with espeak-ng (``rate_wpm`` words per minute, default 175); returns the audio
    with its phoneme timings."""
    lib = _lib()
    chunks: list[np.ndarray] = []
    events: list[tuple[int, str]] = []
    words: list[int] = []

    def cb(wav, n, ev):  # type: ignore[no-untyped-def]
        if n > 0:
            chunks.append(np.ctypeslib.as_array(wav, (n,)).copy())
        i = 0
        while ev[i].type != 0:
            e = ev[i]
            if e.type == 7:
                events.append((e.audio_position, e.id.string.decode("ascii", "replace")))
            elif e.type == 1:
                words.append(e.audio_position)
            i += 1
        return 0

    c = _CALLBACK(cb)
    data = text.encode("utf-8") + b"\0"
    with _LOCK:
        if lib.espeak_SetVoiceByName(voice.encode()) != 0:
            raise InputError(f"espeak-ng has no voice {voice!r}")
        lib.espeak_SetParameter(1, int(rate_wpm or 175), 0)  # espeakRATE (175 wpm: espeak's default)
        lib.espeak_SetSynthCallback(c)
        lib.espeak_Synth(data, len(data), 0, 0, 0, 0x1, None, None)  # espeakCHARS_UTF8
        lib.espeak_Synchronize()
    samples = np.concatenate(chunks).astype(np.int16) if chunks else np.zeros(0, np.int16)
    times = np.array([t for t, _ in events], np.float64)
    return Speech(samples, _RATE, times, [m for _, m in events], np.array(words, np.float64))


def text_to_arpabet(word: str, voice: str = "en-us") -> list[str]:
    """espeak-ng's phonemes for ``word`` as ARPAbet (for words a pronouncing dictionary lacks)."""
    lib = _lib()
    buf = ctypes.c_char_p(word.encode("utf-8"))
    ptr = ctypes.cast(buf, ctypes.c_void_p)
    out: list[str] = []
    with _LOCK:
        lib.espeak_SetVoiceByName(voice.encode())
        pp = ctypes.pointer(ptr)
        while pp.contents.value:
            res = lib.espeak_TextToPhonemes(pp, 1, ord(" ") << 8)  # ASCII phoneme names, space-separated
            if not res:
                break
            for tok in res.decode("ascii", "replace").replace("_", " ").split():
                out.extend(p for p in espeak_arpabet(tok) if p != "SIL")
    return out
