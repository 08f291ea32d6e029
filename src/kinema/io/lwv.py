"""Microsoft LISET ``.lwv`` files (linguistically enhanced WAVE) and ConvLWV's ``.ipa`` remap tables.

The book calls the .LWV layout "something you don't want to mess around with" and never gives it.
Read from the CD's ``speech1-5.lwv``, it is a RIFF ``WAVE`` file (``fmt `` + ``data``) followed,
*after* the RIFF form (whose size counts only ``fmt `` and ``data``), by::

    LIST 'WPMK'
      LIST 'LCID'  <uint32 locale id>               (0x0409, US English)
      LIST 'WMRK'  word marks      \\  each mark: uint64 start, uint64 end (byte offsets into the
      LIST 'PMRK'  phoneme marks   /   data chunk), uint32 n, n bytes of NUL-padded ASCII label

A word label is the word as typed in LISET's text box; a phoneme label is its IPA code as hex
text, ``"0x0259"``, or two codes joined by ``+`` for diphthongs and long vowels
(``"0x0251+0x026a"``, ``"0x0065+0x0000"``). ``0x005f`` is LISET's silence.

ConvLWV's rule, checked against the CD's ``speech1.x`` and ``speech2.x`` (every key equal):
a mark becomes one ``Phoneme`` whose code is the remap table's entry for the mark's *first* IPA
code, with ``StartTime``/``EndTime`` = byte offset × 1000 // ``nAvgBytesPerSec`` (truncated).

``Phoneme.ipa`` (the CD's database) is 1024 little-endian DWORDs: entry *i* is the code that IPA
value *i* becomes (0 for every value it does not list). kinema also reads and writes the same table
as JSON ``{"0x025b": 10, ...}`` (the spec's suggestion).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError
from .phonemes import PhonemeSequence

__all__ = ["LwvFile", "LwvMarks", "read_lwv", "parse_lwv", "RemapTable", "read_ipa", "lwv_to_sequence", "IPA_TABLE_SIZE", "SILENCE_IPA"]

IPA_TABLE_SIZE = 1024
SILENCE_IPA = 0x005F


@dataclass(eq=False)
class LwvMarks:
    """Marks of one LISET list: byte offsets into the audio data (``uint64``) and their labels."""

    start: NDArray[np.uint64]
    end: NDArray[np.uint64]
    labels: list[str]

    def __len__(self) -> int:
        return len(self.labels)


@dataclass(eq=False)
class LwvFile:
    """What a .lwv holds: the WAVE format and samples, the locale, word marks and phoneme marks."""

    sample_rate: int
    channels: int
    bits: int
    avg_bytes_per_sec: int
    block_align: int
    samples: NDArray[np.int16]
    lcid: int | None
    words: LwvMarks
    phonemes: LwvMarks
    source: Path | None = field(default=None)

    @property
    def duration(self) -> float:
        return len(self.samples) / self.sample_rate if self.sample_rate else 0.0

    def byte_to_ms(self, offsets: NDArray[np.uint64]) -> NDArray[np.int64]:
        """ConvLWV's time rule: ``offset * 1000 // nAvgBytesPerSec`` (integer truncation)."""
        return (np.asarray(offsets, dtype=np.int64) * 1000) // self.avg_bytes_per_sec

    def phoneme_codes(self) -> list[tuple[int, ...]]:
        """Each phoneme mark's IPA codes (one, or two for a ``+`` pair)."""
        return [_codes(lbl, self.source) for lbl in self.phonemes.labels]

    def transcript(self) -> str:
        """The words typed into LISET, joined by spaces."""
        return " ".join(self.words.labels)


def _codes(label: str, path: Path | None) -> tuple[int, ...]:
    try:
        codes = tuple(int(part, 16) for part in label.split("+"))
    except ValueError:
        raise FormatError(f"phoneme mark label {label!r} is not hex IPA codes", path=path, expected="'0x0259' or '0x0251+0x026a'") from None
    if not all(0 <= c <= 0x10FFFF for c in codes):
        raise FormatError(f"phoneme mark label {label!r} is not an IPA (Unicode) code", path=path, expected="codes 0x0000..0x10ffff")
    return codes


def _chunks(data: bytes, start: int, stop: int, path: Path | None) -> list[tuple[bytes, int, int]]:
    """``(id, body offset, body size)`` of the RIFF chunks in ``data[start:stop]``, bounds-checked."""
    out = []
    o = start
    while o + 8 <= stop:
        cid, size = struct.unpack_from("<4sI", data, o)
        body = o + 8
        if body + size > stop:
            raise FormatError(f"RIFF chunk {cid!r} of {size} bytes runs past its container (ends at {stop})", path=path, offset=o)
        out.append((cid, body, size))
        o = body + size + (size & 1)
    if o < stop and stop - o >= 1 and any(data[o:stop]):
        raise FormatError(f"{stop - o} stray bytes after the last RIFF chunk", path=path, offset=o)
    return out


def _marks(data: bytes, o: int, stop: int, path: Path | None, what: str, audio_bytes: int) -> LwvMarks:
    starts, ends, labels = [], [], []
    while o < stop:
        if o + 20 > stop:
            raise FormatError(f"{what} mark truncated: {stop - o} bytes left, a mark needs at least 20", path=path, offset=o)
        s, e, n = struct.unpack_from("<QQI", data, o)
        if o + 20 + n > stop:
            raise FormatError(f"{what} mark label of {n} bytes runs past its list", path=path, offset=o + 16)
        if e < s:
            raise FormatError(f"{what} mark ends (byte {e}) before it starts (byte {s})", path=path, offset=o)
        if e > audio_bytes:
            raise FormatError(f"{what} mark ends at byte {e}, past the {audio_bytes} bytes of audio", path=path, offset=o + 8,
                              expected=f"at most {audio_bytes}")
        raw = data[o + 20 : o + 20 + n].split(b"\0", 1)[0]
        try:
            labels.append(raw.decode("ascii"))
        except UnicodeDecodeError:
            labels.append(raw.decode("latin-1"))
        starts.append(s)
        ends.append(e)
        o += 20 + n
    return LwvMarks(np.array(starts, np.uint64), np.array(ends, np.uint64), labels)


def parse_lwv(data: bytes, path: Path | None = None) -> LwvFile:
    """Parse .lwv bytes; :class:`FormatError` (with the byte offset) on anything malformed."""
    if len(data) < 12 or data[:4] != b"RIFF" or data[8:12] != b"WAVE":
        raise FormatError("not a RIFF WAVE file", path=path, offset=0, expected="'RIFF' .... 'WAVE'", found=repr(data[:12]))
    (riff_size,) = struct.unpack_from("<I", data, 4)
    stop = min(len(data), 8 + riff_size)
    if 8 + riff_size > len(data):
        raise FormatError(f"RIFF size says {riff_size + 8} bytes, the file has {len(data)} (truncated?)", path=path, offset=4)
    fmt = audio = wpmk = None
    # LISET appends its LIST after the RIFF form (the RIFF size covers only fmt + data), so the
    # chunks after the form are read too.
    after = _chunks(data, stop + (stop & 1), len(data), path) if stop + 8 <= len(data) else []
    for cid, body, size in _chunks(data, 12, stop, path) + after:
        if cid == b"fmt ":
            fmt = (body, size)
        elif cid == b"data":
            audio = (body, size)
        elif cid == b"LIST" and size >= 4 and data[body : body + 4] == b"WPMK":
            wpmk = (body + 4, body + size)
    if fmt is None or fmt[1] < 16:
        raise FormatError("no 'fmt ' chunk (or one under 16 bytes)", path=path, expected="a WAVE format chunk")
    tag, channels, rate, avg, align, bits = struct.unpack_from("<HHIIHH", data, fmt[0])
    if tag != 1 or bits != 16:
        raise FormatError(f"audio is format {tag} with {bits} bits per sample", path=path, offset=fmt[0], expected="16-bit PCM (format 1)")
    if avg == 0 or channels == 0 or rate == 0:
        raise FormatError("WAVE format has a zero rate or channel count", path=path, offset=fmt[0])
    if audio is None:
        raise FormatError("no 'data' chunk", path=path, expected="the WAVE samples")
    n = audio[1] // 2
    samples = np.frombuffer(data, dtype="<i2", count=n, offset=audio[0]).astype(np.int16)
    if wpmk is None:
        raise FormatError("no LISET marks (a LIST 'WPMK' chunk): a plain .wav, not an .lwv", path=path, expected="LIST 'WPMK' after the data")
    lcid = None
    words = phonemes = None
    for cid, body, size in _chunks(data, wpmk[0], wpmk[1], path):
        if cid != b"LIST" or size < 4:
            continue
        kind = data[body : body + 4]
        if kind == b"LCID" and size >= 8:
            (lcid,) = struct.unpack_from("<I", data, body + 4)
        elif kind == b"WMRK":
            words = _marks(data, body + 4, body + size, path, "word", audio[1])
        elif kind == b"PMRK":
            phonemes = _marks(data, body + 4, body + size, path, "phoneme", audio[1])
    if phonemes is None:
        raise FormatError("LISET marks have no phoneme list (LIST 'PMRK')", path=path, offset=wpmk[0])
    empty = LwvMarks(np.zeros(0, np.uint64), np.zeros(0, np.uint64), [])
    lwv = LwvFile(rate, channels, bits, avg, align, samples, lcid, words or empty, phonemes, source=path)
    lwv.phoneme_codes()  # validate labels now: a bad label is a clear error before anything is written
    return lwv


def _read(path: str | PathLike[str]) -> tuple[bytes, Path]:
    p = Path(path)
    try:
        return p.read_bytes(), p
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=p) from None


def read_lwv(path: str | PathLike[str]) -> LwvFile:
    data, p = _read(path)
    return parse_lwv(data, p)


@dataclass(eq=False)
class RemapTable:
    """ConvLWV's conversion database: ``table[ipa]`` is the code written for IPA value ``ipa``.

    Default (``identity()``) keeps every code; ``cleared()`` maps every code to 0 (the tool's
    *Clear Database*). Codes past the table's end keep their value in an identity table and become
    0 otherwise (:attr:`past_end_identity`).
    """

    table: NDArray[np.uint32]
    past_end_identity: bool = False

    @classmethod
    def identity(cls, size: int = IPA_TABLE_SIZE) -> "RemapTable":
        return cls(np.arange(size, dtype=np.uint32), past_end_identity=True)

    @classmethod
    def cleared(cls, size: int = IPA_TABLE_SIZE) -> "RemapTable":
        return cls(np.zeros(size, np.uint32))

    def set(self, ipa: int, code: int) -> None:
        """The *Modify Conversion Value* dialog: IPA value ``ipa`` becomes ``code``."""
        if not 0 <= ipa < len(self.table):
            raise FormatError(f"IPA value 0x{ipa:04x} is outside the table (0..0x{len(self.table) - 1:04x})")
        if not 0 <= code <= 0xFFFFFFFF:
            raise FormatError(f"code {code} for IPA value 0x{ipa:04x} is not a DWORD", expected="0..4294967295")
        self.table[ipa] = code

    def __call__(self, codes: NDArray[np.integer] | list[int]) -> NDArray[np.uint32]:
        c = np.asarray(codes, dtype=np.int64)
        out = np.zeros(c.shape, np.int64)
        inside = (c >= 0) & (c < len(self.table))
        out[inside] = self.table[c[inside]]
        if self.past_end_identity:
            out[~inside] = c[~inside]
        return out.astype(np.uint32)

    def to_bytes(self) -> bytes:
        """The CD's ``.ipa`` layout: the table as little-endian DWORDs."""
        return self.table.astype("<u4").tobytes()

    def to_json(self) -> str:
        """Non-zero entries as ``{"0x025b": 10, ...}``."""
        return json.dumps({f"0x{i:04x}": int(v) for i, v in enumerate(self.table) if v}, indent=1)


def read_ipa(path: str | PathLike[str]) -> RemapTable:
    """A remap table from the CD's binary ``.ipa`` (DWORD array) or from JSON (``{"0x025b": 10}``)."""
    data, p = _read(path)
    head = data.lstrip()[:1]
    if head == b"{":
        try:
            obj = json.loads(data.decode("utf-8"))
            tab = RemapTable.cleared()
            for k, v in obj.items():
                tab.set(int(k, 0), int(v))
            return tab
        except (ValueError, TypeError, AttributeError, OverflowError) as exc:
            raise FormatError(f"bad JSON remap table: {exc}", path=p, expected='{"0x025b": 10, ...}') from None
    if len(data) == 0 or len(data) % 4:
        raise FormatError(f"binary .ipa table of {len(data)} bytes", path=p, expected="a whole number of DWORDs (the CD's is 4096 bytes)")
    return RemapTable(np.frombuffer(data, dtype="<u4").astype(np.uint32))


def lwv_to_sequence(lwv: LwvFile, remap: RemapTable | None = None, name: str = "PSEQ") -> PhonemeSequence:
    """ConvLWV's conversion: one key per phoneme mark, code = remap(first IPA code), times in ms."""
    remap = remap or RemapTable.identity()
    first = np.array([c[0] for c in lwv.phoneme_codes()], dtype=np.int64)
    start = lwv.byte_to_ms(lwv.phonemes.start)
    end = lwv.byte_to_ms(lwv.phonemes.end)
    if np.any(end > 0xFFFFFFFF):
        raise FormatError("phoneme mark beyond 2^32 ms", path=lwv.source)
    return PhonemeSequence(remap(first), start, end, name=name, ipa=first)
