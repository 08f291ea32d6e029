"""The token stream both .X encodings are turned into, and error locations in it.

Text and binary files are tokenised into the same parallel arrays (one row per token), so one
parser serves both. Separators (``;`` and ``,``) are not tokens of their own: each token records
the run of separators that follows it in :attr:`Tokens.sep`, classified with the Wine/D3DX rule
"after a value: ``;`` or ``,``, then any more ``;``, then at most one ``,``":

- ``SEP_NONE`` (0): no separator follows;
- ``SEP_SEMI`` (1): one or more ``;`` (valid);
- ``SEP_COMMA`` (2): a run ending in ``,`` (``,`` or ``;;,`` -- valid);
- ``SEP_BAD`` (3): anything else (``,,``, ``,;``) -- always an error where a separator is read.

Binary integer/float lists are expanded to one token per element, each followed by a virtual
``,`` (as Wine's d3dxof does: a list needs no separators and a separator after it is an error).
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np

from ...errors import XFileError

__all__ = ["Tokens", "KIND_NAMES", "describe_kind"]

# token kinds
NAME = 1
STRING = 2
INT = 3
FLOAT = 4
GUID = 5
FLOAT_SLOW = 6  # text float the fast scanner left to Python's float() (long mantissa / big exponent)
OBRACE = 10
CBRACE = 11
OPAREN = 12
CPAREN = 13
OBRACKET = 14
CBRACKET = 15
DOT = 18  # binary '.' (three of them make '...')
ELLIPSIS = 19  # text '...'
SEPARATOR = 20  # a separator run with no token before it (start of file)
KEYWORD = 31  # binary keyword token; ``num`` holds its code (31 template, 40.. types, 52 array)

SEP_NONE, SEP_SEMI, SEP_COMMA, SEP_BAD = 0, 1, 2, 3

KIND_NAMES = {
    NAME: "a name",
    STRING: "a string",
    INT: "an integer",
    FLOAT: "a number",
    FLOAT_SLOW: "a number",
    GUID: "a GUID",
    OBRACE: "'{'",
    CBRACE: "'}'",
    OPAREN: "'('",
    CPAREN: "')'",
    OBRACKET: "'['",
    CBRACKET: "']'",
    DOT: "'.'",
    ELLIPSIS: "'...'",
    SEPARATOR: "a separator",
    KEYWORD: "a keyword",
}

#: binary keyword codes (Appendix B) -> the word they stand for
BINARY_KEYWORDS = {
    31: "template",
    40: "WORD",
    41: "DWORD",
    42: "FLOAT",
    43: "DOUBLE",
    44: "CHAR",
    45: "UCHAR",
    46: "SWORD",
    47: "SDWORD",
    48: "VOID",
    49: "STRING",
    50: "UNICODE",
    51: "CSTRING",
    52: "array",
}
KEYWORD_CODES = {v.upper(): k for k, v in BINARY_KEYWORDS.items()}


def describe_kind(kind: int) -> str:
    return KIND_NAMES.get(int(kind), f"token {int(kind)}")


@dataclass(eq=False)
class Tokens:
    """Parallel token arrays over ``data`` (the decompressed payload, header included).

    ``start``/``length`` locate a token's bytes in ``data`` (for names, strings, GUIDs; for a
    binary GUID the 16 raw bytes); ``num`` is the value of numeric tokens (and the keyword code
    of binary ``KEYWORD`` tokens).

    Binary integer/float lists (most of a binary file's tokens) leave ``start``/``length`` of
    their elements unwritten (undefined: writing them cost more than the rest of the scan) and
    record each list in ``runs`` instead (rows ``first token, count, byte offset, element
    size``): :meth:`token_start`/:meth:`token_length` (and everything built on them) read a
    list element's place from there, never from ``start``/``length``.
    """

    kind: np.ndarray
    sep: np.ndarray
    start: np.ndarray
    length: np.ndarray
    num: np.ndarray
    data: bytes
    binary: bool
    path: str | PathLike[str] | None = None
    compressed: bool = False
    runs: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.kind)

    def _run(self, t: int) -> int:
        """Row of :attr:`runs` holding token ``t``, or -1."""
        r = self.runs
        if r is None or not len(r) or t >= len(self.kind):
            return -1
        k = self.kind[t]
        if k != INT and k != FLOAT:  # names, strings, GUIDs, punctuation: never list elements
            return -1
        i = int(np.searchsorted(r[:, 0], t, side="right")) - 1
        return i if i >= 0 and t < r[i, 0] + r[i, 1] else -1

    def token_start(self, t: int) -> int:
        """Byte offset of token ``t`` in :attr:`data`."""
        i = self._run(t)
        if i < 0:
            return int(self.start[t])
        first, _, off, size = (int(v) for v in self.runs[i])  # type: ignore[index]
        return off + (t - first) * size

    def token_length(self, t: int) -> int:
        i = self._run(t)
        return int(self.length[t]) if i < 0 else int(self.runs[i, 3])  # type: ignore[index]

    def text(self, t: int) -> str:
        if self.runs is None or self.kind[t] == NAME or self.kind[t] == STRING:  # the common cases, direct
            s = int(self.start[t])
            return self.data[s : s + int(self.length[t])].decode("utf-8", "surrogateescape")
        s = self.token_start(t)
        return self.data[s : s + self.token_length(t)].decode("utf-8", "surrogateescape")

    def raw(self, t: int) -> bytes:
        s = self.token_start(t)
        return self.data[s : s + self.token_length(t)]

    def word(self, t: int) -> str | None:
        """The word a NAME or KEYWORD token spells (keywords of binary files included)."""
        k = self.kind[t]
        if k == NAME:
            return self.text(t)
        if k == KEYWORD:
            return BINARY_KEYWORDS.get(int(self.num[t]), "?")
        return None

    def show(self, t: int) -> str:
        """A short description of token ``t`` for error messages."""
        if t >= len(self.kind):
            return "the end of the file"
        k = int(self.kind[t])
        if k == NAME:
            return f"name '{self.text(t)[:40]}'"
        if k == STRING:
            return f'string "{self.text(t)[:40]}"'
        if k in (INT, FLOAT, FLOAT_SLOW):
            v = float(self.num[t])
            if k == INT and v == v and abs(v) != float("inf"):
                return f"integer {int(v)}"
            return f"number {self.text(t)[:40] if not self.binary else repr(v)}"
        if k == KEYWORD:
            return f"keyword '{self.word(t)}'"
        return describe_kind(k)

    # ----- error locations -------------------------------------------------------------------
    def offset(self, t: int) -> int:
        if t < len(self.start):
            return self.token_start(t)
        return len(self.data)

    def sep_offset(self, t: int) -> int:
        """Offset just after token ``t`` (where its separators are)."""
        if t >= len(self.start):
            return len(self.data)
        if self.binary:
            return self.token_start(t) + max(self.token_length(t), 1)
        return int(self.start[t]) + int(self.length[t]) + (1 if self.kind[t] in (STRING, GUID) else 0)

    def error(self, message: str, t: int | None = None, *, offset: int | None = None, expected: str | None = None, found: str | None = None) -> XFileError:
        """An :class:`XFileError` located at token ``t`` (or at byte ``offset``)."""
        if offset is None:
            offset = self.offset(t) if t is not None else len(self.data)
            if found is None and t is not None:
                found = self.show(t)
        return located_error(self.data, offset, message, path=self.path, binary=self.binary, compressed=self.compressed, expected=expected, found=found)


def located_error(
    data: bytes,
    offset: int,
    message: str,
    *,
    path: str | PathLike[str] | None,
    binary: bool,
    compressed: bool = False,
    expected: str | None = None,
    found: str | None = None,
) -> XFileError:
    """Line/column for text, byte offset for binary (in the decompressed data when compressed)."""
    if compressed:
        message = f"{message} (in the decompressed data)"
    if binary:
        return XFileError(message, path=path, offset=offset, expected=expected, found=found)
    offset = max(0, min(offset, len(data)))
    line = data.count(b"\n", 0, offset) + 1
    col = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
    return XFileError(message, path=path, line=line, column=col, expected=expected, found=found)
