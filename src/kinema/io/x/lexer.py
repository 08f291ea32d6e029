"""Tokeniser for text .X files: one compiled pass over the bytes.

The scanner (numba) classifies every byte once and emits the parallel arrays of
:class:`~kinema.io.x.tokens.Tokens`; numbers are converted on the way (exactly, by the
Clinger fast path: a mantissa of at most 15 digits times an exact power of ten; anything longer
is left to Python's ``float``). The common form ``-?digits[.digits]`` of at most 15 digits,
ended by whitespace, a separator or a bracket, takes a lean path first (a third of the scan
time); everything else the general one. Lexical rules (spec ch01-03 §3.2, with Wine's and
Assimp's leniency):

- whitespace is any byte <= 0x20; comments run from ``//`` or ``#`` to the end of the line;
- ``{ } [ ] ( )`` are tokens, ``;`` and ``,`` are separators recorded on the previous token;
- ``"..."`` is a string (no escapes, may span lines); ``<...>`` a GUID (spaces inside allowed);
- any other run of bytes is a *word*: an integer (``-?[0-9]+``), a float (digits with ``.``
  and/or an exponent, or the MSVC forms ``1.#QNAN0``/``-1.#IND00``/``1.#INF00``), ``...``, or a
  name (letters, digits, ``_``, ``-``, ``.`` and any other non-special byte, leading digit allowed).
"""

from __future__ import annotations

from os import PathLike

import numpy as np
from numba import njit

from .tokens import (
    CBRACE,
    CBRACKET,
    CPAREN,
    ELLIPSIS,
    FLOAT,
    FLOAT_SLOW,
    GUID,
    INT,
    NAME,
    OBRACE,
    OBRACKET,
    OPAREN,
    SEPARATOR,
    STRING,
    Tokens,
    located_error,
)

__all__ = ["tokenize_text"]

_POW10 = np.array([10.0**i for i in range(23)])

# byte classes inside words: 1 word byte, 2 '/', 0 ends a word
_LUT = np.ones(256, np.uint8)
_LUT[:33] = 0
for _c in b";,{}[]()\"<>#":
    _LUT[_c] = 0
_LUT[ord("/")] = 2

# error codes returned by the scanner
_E_STRING, _E_GUID, _E_CHAR = 1, 2, 3


@njit(cache=True, nogil=True)
def _scan(buf, pos0, pow10, lut, kind, sep, start, length, num):  # pragma: no cover - compiled
    """``kind`` ... ``num``: the caller's arrays, ``len(buf) - pos0 + 2`` long (room for every token)."""
    n = buf.shape[0]
    nt = 0
    i = pos0
    err = 0
    err_pos = 0
    while i < n:
        c = buf[i]
        if c <= 32:
            i += 1
            continue
        if c == 59 or c == 44:  # ';' ','  (same separator rule as binary.py's; kept inline: a helper
            # call here makes the whole scan 4x slower, even with numba inline='always')
            if nt == 0:
                kind[0] = SEPARATOR
                sep[0] = 0
                start[0] = i
                length[0] = 1
                num[0] = 0.0
                nt = 1
            s = sep[nt - 1]
            if c == 59:
                sep[nt - 1] = 3 if s >= 2 else 1
            else:
                sep[nt - 1] = 3 if s >= 2 else 2
            i += 1
            continue
        if c == 35 or (c == 47 and i + 1 < n and buf[i + 1] == 47):  # '#' or '//'
            while i < n and buf[i] != 10 and buf[i] != 13:
                i += 1
            continue
        k = 0
        if c == 123:
            k = OBRACE
        elif c == 125:
            k = CBRACE
        elif c == 91:
            k = OBRACKET
        elif c == 93:
            k = CBRACKET
        elif c == 40:
            k = OPAREN
        elif c == 41:
            k = CPAREN
        if k != 0:
            kind[nt] = k
            sep[nt] = 0
            start[nt] = i
            length[nt] = 1
            num[nt] = 0.0
            nt += 1
            i += 1
            continue
        if c == 34:  # '"'
            j = i + 1
            while j < n and buf[j] != 34:
                j += 1
            if j >= n:
                err = _E_STRING
                err_pos = i
                break
            kind[nt] = STRING
            sep[nt] = 0
            start[nt] = i + 1
            length[nt] = j - i - 1
            num[nt] = 0.0
            nt += 1
            i = j + 1
            continue
        if c == 60:  # '<'
            j = i + 1
            while j < n and j - i < 80 and buf[j] != 62:
                j += 1
            if j >= n or buf[j] != 62:
                err = _E_GUID
                err_pos = i
                break
            kind[nt] = GUID
            sep[nt] = 0
            start[nt] = i + 1
            length[nt] = j - i - 1
            num[nt] = 0.0
            nt += 1
            i = j + 1
            continue
        if c == 62:  # stray '>'
            err = _E_CHAR
            err_pos = i
            break
        # fast path: [-]digits[.digits] of at most 15 digits in all, ended by whitespace, ';',
        # ',' or a bracket -- nearly every number in a real file; anything else takes the
        # general scan below (same result, just slower)
        p = i
        fneg = c == 45
        if fneg:
            p += 1
        m = np.int64(0)
        q = p
        dot = -1  # index of the '.', if any
        while q < n:
            dg = np.int64(buf[q]) - 48
            if 0 <= dg <= 9:
                m = m * 10 + dg
            elif dg == -2 and dot < 0:  # '.'
                dot = q
            else:
                break
            q += 1
        isf = dot >= 0
        nint = (dot if isf else q) - p
        nfr = q - dot - 1 if isf else 0
        if 0 < nint + nfr <= 15 and q < n and lut[buf[q]] == 0 and buf[q] != 35:
            start[nt] = i
            length[nt] = q - i
            sep[nt] = 0
            if isf:
                v = float(m) / pow10[nfr]
                kind[nt] = FLOAT
                if m == 0:
                    v = 0.0
                num[nt] = -v if fneg else v
            else:
                kind[nt] = INT
                num[nt] = -float(m) if fneg else float(m)
            nt += 1
            i = q
            continue
        # a word: a number is parsed while scanning; the word runs on (as a name) if a byte
        # that cannot be part of a number comes before the end of the word
        p = i
        neg = False
        if buf[p] == 45 or buf[p] == 43:
            neg = buf[p] == 45
            p += 1
        mant = 0
        sig = 0  # significant digits accumulated
        drop = 0  # integer digits beyond what the mantissa holds
        nd = 0
        while p < n and 48 <= buf[p] <= 57:
            dg = buf[p] - 48
            if sig < 18:
                if mant != 0 or dg != 0:
                    mant = mant * 10 + dg
                    sig += 1
            else:
                drop += 1
            nd += 1
            p += 1
        isfloat = False
        frac = 0
        nf = 0
        if p < n and buf[p] == 46:  # '.'
            isfloat = True
            p += 1
            while p < n and 48 <= buf[p] <= 57:
                dg = buf[p] - 48
                if sig < 18:
                    if mant != 0 or dg != 0:
                        mant = mant * 10 + dg
                        sig += 1
                    frac += 1
                nf += 1
                p += 1
        exp = 0
        expok = True
        if (nd + nf) > 0 and p < n and (buf[p] == 101 or buf[p] == 69):  # e/E
            isfloat = True
            q = p + 1
            eneg = False
            if q < n and (buf[q] == 45 or buf[q] == 43):
                eneg = buf[q] == 45
                q += 1
            ne = 0
            while q < n and 48 <= buf[q] <= 57:
                if exp < 100000:
                    exp = exp * 10 + (buf[q] - 48)
                ne += 1
                q += 1
            if ne == 0:
                expok = False
            if eneg:
                exp = -exp
            p = q
        # the word ends at the next byte of another class (whitespace, punctuation, '#', '//')
        j = p if p > i else i + 1
        while j < n:
            cl = lut[buf[j]]
            if cl == 1:
                j += 1
            elif cl == 2 and not (j + 1 < n and buf[j + 1] == 47):
                j += 1
            else:
                break
        special = 0
        if (nd + nf) > 0 and expok and p == j and j < n and buf[j] == 35 and buf[j - 1] == 46:
            # MSVC's 1.#QNAN0 / -1.#IND00 / 1.#INF00
            q = j + 1
            while q < n and ((48 <= buf[q] <= 57) or (65 <= buf[q] <= 90) or (97 <= buf[q] <= 122)):
                q += 1
            if q > j + 3 and buf[j + 1] == 73 and buf[j + 2] == 78 and buf[j + 3] == 70:
                special = 2  # INF
            else:
                special = 1  # NaN
            j = q
            p = q
        start[nt] = i
        length[nt] = j - i
        sep[nt] = 0
        if (nd + nf) > 0 and expok and p == j:
            if special == 1:
                kind[nt] = FLOAT
                num[nt] = np.nan
            elif special == 2:
                kind[nt] = FLOAT
                num[nt] = -np.inf if neg else np.inf
            elif not isfloat:
                kind[nt] = INT
                if drop > 0:
                    num[nt] = np.inf
                else:
                    num[nt] = -float(mant) if neg else float(mant)
            else:
                e10 = exp - frac + drop
                if mant == 0:
                    kind[nt] = FLOAT
                    num[nt] = -0.0 if neg else 0.0
                elif sig <= 15 and -22 <= e10 <= 22:
                    v = float(mant)
                    if e10 >= 0:
                        v = v * pow10[e10]
                    else:
                        v = v / pow10[-e10]
                    kind[nt] = FLOAT
                    num[nt] = -v if neg else v
                else:
                    kind[nt] = FLOAT_SLOW
                    num[nt] = 0.0
        elif j - i == 3 and buf[i] == 46 and buf[i + 1] == 46 and buf[i + 2] == 46:
            kind[nt] = ELLIPSIS
            num[nt] = 0.0
        else:
            kind[nt] = NAME
            num[nt] = 0.0
        nt += 1
        i = j
    return kind[:nt], sep[:nt], start[:nt], length[:nt], num[:nt], err, err_pos


def tokenize_text(data: bytes, path: str | PathLike[str] | None = None, *, start: int = 16, compressed: bool = False) -> Tokens:
    """Tokens of a text .X payload (``data`` is the whole file; scanning starts after the header)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    cap = max(len(data) - start, 0) + 2
    # allocated here, not in the compiled scan: NumPy asks for huge pages for big arrays (far
    # fewer page faults; only the part the tokens fill is ever touched)
    arrays = (np.empty(cap, np.uint8), np.empty(cap, np.uint8), np.empty(cap, np.int64), np.empty(cap, np.int32), np.empty(cap, np.float64))
    kind, sep, st, ln, num, err, err_pos = _scan(buf, start, _POW10, _LUT, *arrays)
    if err:
        msg, exp = {
            _E_STRING: ("unterminated string", "a closing '\"'"),
            _E_GUID: ("unterminated GUID", "'>' after <XXXXXXXX-XXXX-XXXX-XXXX-XXXXXXXXXXXX"),
            _E_CHAR: ("unexpected character '>'", None),
        }[err]
        raise located_error(data, int(err_pos), msg, path=path, binary=False, compressed=compressed, expected=exp)
    slow = np.flatnonzero(kind == FLOAT_SLOW)
    if len(slow):
        num = num.copy()
        kind = kind.copy()
        for t in slow:
            s = int(st[t])
            num[t] = float(data[s : s + int(ln[t])])
            kind[t] = FLOAT
    return Tokens(kind, sep, st, ln, num, data, False, path, compressed)
