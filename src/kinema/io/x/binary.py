"""Tokeniser for binary .X files (Appendix B): little-endian 16-bit token codes.

Produces the same :class:`~kinema.io.x.tokens.Tokens` as the text lexer: ``NAME``/``STRING``
(DWORD count + bytes), ``INTEGER`` (DWORD), ``GUID`` (16 bytes), ``INTEGER_LIST``/``FLOAT_LIST``
(DWORD count + values, floats 4 or 8 bytes per the header), punctuation, ``;``/``,`` recorded as
separators of the previous token, keywords as ``KEYWORD`` tokens. List elements are expanded to
one token each, followed by a virtual ``,`` (Wine's rule). Every count is checked against the
bytes left before anything is allocated from it; at most one token per 2 bytes of input exists,
so memory stays proportional to the file. A trailing single byte (no whole token) is ignored,
as D3DX does.
"""

from __future__ import annotations

from os import PathLike

import numpy as np
from numba import njit

from .tokens import CBRACE, CBRACKET, CPAREN, DOT, FLOAT, GUID, INT, KEYWORD, NAME, OBRACE, OBRACKET, OPAREN, SEPARATOR, STRING, Tokens, located_error

__all__ = ["tokenize_binary"]

_E_TRUNC, _E_CODE = 1, 2


@njit(cache=True, nogil=True)
def _u16(buf, i):  # pragma: no cover - compiled
    return np.int64(buf[i]) | (np.int64(buf[i + 1]) << 8)


@njit(cache=True, nogil=True)
def _u32(buf, i):  # pragma: no cover - compiled
    return np.int64(buf[i]) | (np.int64(buf[i + 1]) << 8) | (np.int64(buf[i + 2]) << 16) | (np.int64(buf[i + 3]) << 24)


@njit(cache=True, nogil=True)
def _scan(buf, pos0, fsize):  # pragma: no cover - compiled
    n = buf.shape[0]
    tmp = np.zeros(8, np.uint8)
    t32 = tmp.view(np.float32)
    t64 = tmp.view(np.float64)
    cap = (n - pos0) // 2 + 2
    kind = np.empty(cap, np.uint8)
    sep = np.empty(cap, np.uint8)
    start = np.empty(cap, np.int64)
    length = np.empty(cap, np.int32)
    num = np.empty(cap, np.float64)
    nt = 0
    i = pos0
    err = 0
    err_pos = 0
    while i + 2 <= n:
        code = _u16(buf, i)
        tok = i
        i += 2
        if code == 1 or code == 2:  # NAME / STRING
            if i + 4 > n:
                err = _E_TRUNC
                err_pos = tok
                break
            cnt = _u32(buf, i)
            i += 4
            if cnt > n - i:
                err = _E_TRUNC
                err_pos = tok
                break
            kind[nt] = NAME if code == 1 else STRING
            sep[nt] = 0
            start[nt] = i
            length[nt] = cnt
            num[nt] = 0.0
            nt += 1
            i += cnt
        elif code == 3:  # INTEGER
            if i + 4 > n:
                err = _E_TRUNC
                err_pos = tok
                break
            kind[nt] = INT
            sep[nt] = 0
            start[nt] = i
            length[nt] = 4
            num[nt] = float(_u32(buf, i))
            nt += 1
            i += 4
        elif code == 5:  # GUID
            if i + 16 > n:
                err = _E_TRUNC
                err_pos = tok
                break
            kind[nt] = GUID
            sep[nt] = 0
            start[nt] = i
            length[nt] = 16
            num[nt] = 0.0
            nt += 1
            i += 16
        elif code == 6 or code == 7:  # INTEGER_LIST / FLOAT_LIST
            if i + 4 > n:
                err = _E_TRUNC
                err_pos = tok
                break
            cnt = _u32(buf, i)
            i += 4
            es = 4 if code == 6 else fsize
            if cnt > (n - i) // es:
                err = _E_TRUNC
                err_pos = tok
                break
            for e in range(cnt):
                p = i + e * es
                if code == 6:
                    kind[nt] = INT
                    num[nt] = float(_u32(buf, p))
                else:
                    kind[nt] = FLOAT
                    for b in range(es):
                        tmp[b] = buf[p + b]
                    num[nt] = t32[0] if es == 4 else t64[0]
                sep[nt] = 2  # virtual comma
                start[nt] = p
                length[nt] = es
                nt += 1
            i += cnt * es
        elif code == 19 or code == 20:  # ',' ';'
            if nt == 0:
                kind[0] = SEPARATOR
                sep[0] = 0
                start[0] = tok
                length[0] = 2
                num[0] = 0.0
                nt = 1
            s = sep[nt - 1]
            if code == 20:
                sep[nt - 1] = 3 if s >= 2 else 1
            else:
                sep[nt - 1] = 3 if s >= 2 else 2
        elif 10 <= code <= 18:
            if code == 10:
                k = OBRACE
            elif code == 11:
                k = CBRACE
            elif code == 12:
                k = OPAREN
            elif code == 13:
                k = CPAREN
            elif code == 14:
                k = OBRACKET
            elif code == 15:
                k = CBRACKET
            elif code == 18:
                k = DOT
            else:  # '<' '>' (16, 17) never appear outside GUIDs
                err = _E_CODE
                err_pos = tok
                break
            kind[nt] = k
            sep[nt] = 0
            start[nt] = tok
            length[nt] = 2
            num[nt] = 0.0
            nt += 1
        elif code == 31 or (40 <= code <= 52):
            kind[nt] = KEYWORD
            sep[nt] = 0
            start[nt] = tok
            length[nt] = 2
            num[nt] = float(code)
            nt += 1
        else:
            err = _E_CODE
            err_pos = tok
            break
    return kind[:nt], sep[:nt], start[:nt], length[:nt], num[:nt], err, err_pos


def tokenize_binary(data: bytes, float_size: int, path: str | PathLike[str] | None = None, *, start: int = 16, compressed: bool = False) -> Tokens:
    """Tokens of a binary .X payload (``data`` is the whole file; scanning starts after the header)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    kind, sep, st, ln, num, err, err_pos = _scan(buf, start, 4 if float_size == 32 else 8)
    if err:
        msg = "truncated token (its count runs past the end of the data)" if err == _E_TRUNC else "unknown binary token code"
        found = None
        if err == _E_CODE:
            found = f"code {data[err_pos] | (data[err_pos + 1] << 8)}"
        raise located_error(data, int(err_pos), msg, path=path, binary=True, compressed=compressed, found=found)
    return Tokens(kind, sep, st, ln, num, data, True, path, compressed)
