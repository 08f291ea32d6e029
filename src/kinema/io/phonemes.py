"""The book's ``PhonemeSequence`` (.X, chapter 11): read from any .X encoding, write as ConvLWV did.

A sequence is three parallel ``uint32`` arrays -- ``codes`` (the ``PhonemeIndex``: an IPA Unicode
value, or the remapped mesh index), ``start`` and ``end`` (milliseconds) -- plus its name and, per
key, the original IPA code that ConvLWV writes as a trailing ``// 0x025b`` comment.

:func:`write_convlwv` reproduces the CD's ``speech1.x`` / ``speech2.x`` byte for byte (CRLF, the
converter's banner comment, the Header object, both template declarations with their
``DEFINE_GUID`` comments). :func:`read_sequences` reads every ``PhonemeSequence`` of a file through
:mod:`kinema.io.x` (text, binary or compressed), checking the template's GUID.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import FormatError

__all__ = ["PhonemeSequence", "PHONEME_GUID", "PHONEME_SEQUENCE_GUID", "read_sequences", "read_sequence", "write_convlwv", "convlwv_text"]

PHONEME_GUID = uuid.UUID("12B0FB22-4F25-4adb-BA00-E5B9C18A839D")
PHONEME_SEQUENCE_GUID = uuid.UUID("918DEE50-657C-48b0-94A5-15EC23E63BC9")

U32 = NDArray[np.uint32]

# The CD converter's file preamble, exactly (its lines end in CRLF in the file).
_PREAMBLE = """xof 0303txt 0032

// Exported with .LWV to .X Converter v1.0 (c) 2002-03 by Jim Adams

Header
{
  1;
  0;
  1;
}

// DEFINE_GUID(Phoneme, 0x12b0fb22, 0x4f25, 0x4adb, 0xba, 0x0, 0xe5, 0xb9, 0xc1, 0x8a, 0x83, 0x9d)
template Phoneme
{
  <12B0FB22-4F25-4adb-BA00-E5B9C18A839D>
  DWORD PhonemeIndex;
  DWORD StartTime;
  DWORD EndTime;
}

// DEFINE_GUID(PhonemeSequence, 0x918dee50, 0x657c, 0x48b0, 0x94, 0xa5, 0x15, 0xec, 0x23, 0xe6, 0x3b, 0xc9);
template PhonemeSequence
{
  <918DEE50-657C-48b0-94A5-15EC23E63BC9>
  DWORD NumPhonemes;
  array Phoneme Phonemes[NumPhonemes];
}

"""


def _u32(a: ArrayLike, what: str) -> U32:
    arr = np.asarray(a)
    if arr.ndim != 1:
        raise FormatError(f"phoneme {what} must be a 1-D array, got shape {arr.shape}")
    if arr.size and (not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 0xFFFFFFFF):
        raise FormatError(f"phoneme {what} must be DWORDs (0..2^32-1)")
    return arr.astype(np.uint32)


@dataclass(eq=False)
class PhonemeSequence:
    """One ``PhonemeSequence``: per key a code and its ``[start, end]`` in ms (both inclusive, book rule).

    ``ipa`` holds, per key, the IPA code the key came from (ConvLWV's comment; ``None`` when unknown).
    """

    codes: U32
    start: U32
    end: U32
    name: str = "PSEQ"
    ipa: U32 | None = None
    source: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.codes = _u32(self.codes, "codes")
        self.start = _u32(self.start, "start times")
        self.end = _u32(self.end, "end times")
        if not (len(self.codes) == len(self.start) == len(self.end)):
            raise FormatError(f"phoneme sequence {self.name!r}: {len(self.codes)} codes, {len(self.start)} starts, {len(self.end)} ends")
        if self.ipa is not None:
            self.ipa = _u32(self.ipa, "IPA codes")
            if len(self.ipa) != len(self.codes):
                raise FormatError(f"phoneme sequence {self.name!r}: {len(self.ipa)} IPA comments for {len(self.codes)} keys")

    def __len__(self) -> int:
        return len(self.codes)

    @property
    def length_ms(self) -> int:
        """The book's ``m_Length``: the last key's EndTime + 1 (0 when empty)."""
        return int(self.end[-1]) + 1 if len(self.end) else 0

    def remapped(self, table: ArrayLike) -> "PhonemeSequence":
        """Codes sent through a lookup table (``table[code]``; codes past its end become 0); IPA kept."""
        tab = np.asarray(table, dtype=np.int64)
        c = self.codes.astype(np.int64)
        inside = c < len(tab)
        out = np.zeros(len(c), np.int64)
        out[inside] = tab[c[inside]]
        return PhonemeSequence(out, self.start, self.end, self.name, self.ipa if self.ipa is not None else self.codes.copy())

    def equals(self, other: "PhonemeSequence") -> bool:
        """Same name-independent keys (code, start, end) in the same order."""
        return bool(
            len(self) == len(other)
            and np.array_equal(self.codes, other.codes)
            and np.array_equal(self.start, other.start)
            and np.array_equal(self.end, other.end)
        )


def convlwv_text(seq: PhonemeSequence) -> str:
    """The .X text ConvLWV writes for ``seq`` (``\\n`` line ends; :func:`write_convlwv` writes CRLF)."""
    lines = [_PREAMBLE.rstrip("\n") + "\n", f"PhonemeSequence {seq.name} {{", f"  {len(seq)};"]
    n = len(seq)
    for i in range(n):
        sep = ";;" if i == n - 1 else ";,"
        line = f"  {int(seq.codes[i])}; {int(seq.start[i])}; {int(seq.end[i])}{sep}"
        if seq.ipa is not None:
            line += f"  // 0x{int(seq.ipa[i]):04x}"
        lines.append(line)
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_convlwv(seq: PhonemeSequence, path: str | PathLike[str] | None = None) -> bytes:
    """Write ``seq`` as the CD's ConvLWV did (CRLF line ends); returns the bytes, writes ``path`` if given.

    Callers that write user-visible files go through :func:`kinema.outputs.atomic_output` and
    pass its temporary path here.
    """
    data = convlwv_text(seq).replace("\n", "\r\n").encode("ascii")
    if path is not None:
        Path(path).write_bytes(data)
    return data


def _from_object(obj, source: Path | None) -> PhonemeSequence:  # type: ignore[no-untyped-def]
    if obj.guid != PHONEME_SEQUENCE_GUID:
        raise FormatError(
            f"template PhonemeSequence has GUID {obj.guid}", path=source, expected=str(PHONEME_SEQUENCE_GUID).upper()
        )
    keys = obj["Phonemes"]
    try:
        arr = keys.numeric().reshape(-1, 3) if len(keys) else np.zeros((0, 3), np.uint32)
    except (AttributeError, ValueError) as exc:
        raise FormatError(f"PhonemeSequence {obj.name!r}: Phonemes must be (PhonemeIndex, StartTime, EndTime) triples", path=source) from exc
    return PhonemeSequence(arr[:, 0], arr[:, 1], arr[:, 2], name=obj.name or "", source=source)


def read_sequences(src: str | PathLike[str] | bytes) -> list[PhonemeSequence]:
    """Every ``PhonemeSequence`` in an .X file (any encoding), in file order, nested ones included."""
    from . import x

    path = None if isinstance(src, (bytes, bytearray)) else Path(src)
    xf = x.read(src)
    out = [_from_object(o, path) for o, _parent, _depth, is_ref in xf.walk() if not is_ref and o.template_name == "PhonemeSequence"]
    return out


def read_sequence(src: str | PathLike[str] | bytes, name: str | None = None) -> PhonemeSequence:
    """One sequence: the one called ``name`` (case-insensitive), else the *last* one (the book's
    ``cXPhonemeParser`` frees and re-reads on each, keeping the last)."""
    seqs = read_sequences(src)
    where = None if isinstance(src, (bytes, bytearray)) else Path(src)
    if not seqs:
        raise FormatError("no PhonemeSequence object in the file", path=where, expected="a PhonemeSequence (book ch. 11)")
    if name is None:
        return seqs[-1]
    for s in seqs:
        if s.name.lower() == name.lower():
            return s
    raise FormatError(f"no PhonemeSequence called {name!r}", path=where, found=", ".join(repr(s.name) for s in seqs))
