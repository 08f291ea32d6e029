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


@njit(cache=True, nogil=True, inline="always")
def _pick4(r, a0, a1, a2, a3):  # pragma: no cover - compiled
    return a0 if r == 0 else (a1 if r == 1 else (a2 if r == 2 else a3))


@njit(cache=True, nogil=True)
def _expand(code, es, i, m, nt, kind, sep, num, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7):  # pragma: no cover - compiled
    """``m`` elements of an integer (``code`` 6) or float list from byte ``i`` as tokens ``nt..nt+m``."""
    # views indexed from 0 (no negative-index wraparound: the loops below vectorise)
    kv, sv, nv = kind[nt : nt + m], sep[nt : nt + m], num[nt : nt + m]
    if code == 6:
        av = _pick4(i % 4, u0, u1, u2, u3)[i // 4 : i // 4 + m]
        for e in range(m):
            nv[e] = float(av[e])
            kv[e] = INT
            sv[e] = 2  # virtual comma
    elif es == 4:
        fv = _pick4(i % 4, f0, f1, f2, f3)[i // 4 : i // 4 + m]
        for e in range(m):
            nv[e] = fv[e]
            kv[e] = FLOAT
            sv[e] = 2
    else:
        r = i % 8
        dv = (_pick4(r, d0, d1, d2, d3) if r < 4 else _pick4(r - 4, d4, d5, d6, d7))[i // 8 : i // 8 + m]
        for e in range(m):
            nv[e] = dv[e]
            kv[e] = FLOAT
            sv[e] = 2


@njit(cache=True, nogil=True)
def _scan(buf, pos0, limit, end, fsize, kind, sep, num, runs, start, length, nt0, nr0, lst, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7):  # pragma: no cover - compiled
    """Scan ``buf[pos0:limit]`` (the data ends at ``end``), appending tokens after the first
    ``nt0`` and list rows after ``nr0``; returns ``(nt, nr, resume, err, err_pos)``.

    ``limit < end`` (:mod:`.stream`: the bytes after ``limit`` are still being inflated): the
    scan stops before the first token that has not fully arrived, or inside a list after its
    elements that have (``lst``: ``[elements left, list code]``, 0 left when none is open), and
    ``resume`` is where the next call starts. A token running past ``end`` is an error either way.
    ``u*``/``f*``/``d*``: uint32/float32/float64 views of ``buf`` starting at byte offsets 0..7.
    ``start``/``length`` come zeroed from the caller (lazily mapped pages): list elements do not
    write them (see :attr:`Tokens.runs`), so the pages under long lists are never touched."""
    n = limit
    nr = nr0
    nt = nt0
    i = pos0
    err = 0
    err_pos = 0
    if lst[0] > 0:  # the rest of a list that had not fully arrived
        es = 4 if lst[1] == 6 else fsize
        m = min(lst[0], (n - i) // es)
        _expand(lst[1], es, i, m, nt, kind, sep, num, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7)
        nt += m
        i += m * es
        lst[0] -= m
        if lst[0] > 0:
            return nt, nr, i, 0, 0
    while i + 2 <= n:
        code = _u16(buf, i)
        tok = i
        i += 2
        if code == 1 or code == 2:  # NAME / STRING
            if i + 4 > end:
                err = _E_TRUNC
                err_pos = tok
                break
            if i + 4 > n:
                i = tok
                break
            cnt = _u32(buf, i)
            i += 4
            if cnt > end - i:
                err = _E_TRUNC
                err_pos = tok
                break
            if cnt > n - i:
                i = tok
                break
            kind[nt] = NAME if code == 1 else STRING
            sep[nt] = 0
            start[nt] = i
            length[nt] = cnt
            num[nt] = 0.0
            nt += 1
            i += cnt
        elif code == 3:  # INTEGER
            if i + 4 > end:
                err = _E_TRUNC
                err_pos = tok
                break
            if i + 4 > n:
                i = tok
                break
            kind[nt] = INT
            sep[nt] = 0
            start[nt] = i
            length[nt] = 4
            num[nt] = float(_u32(buf, i))
            nt += 1
            i += 4
        elif code == 5:  # GUID
            if i + 16 > end:
                err = _E_TRUNC
                err_pos = tok
                break
            if i + 16 > n:
                i = tok
                break
            kind[nt] = GUID
            sep[nt] = 0
            start[nt] = i
            length[nt] = 16
            num[nt] = 0.0
            nt += 1
            i += 16
        elif code == 6 or code == 7:  # INTEGER_LIST / FLOAT_LIST
            if i + 4 > end:
                err = _E_TRUNC
                err_pos = tok
                break
            if i + 4 > n:
                i = tok
                break
            cnt = _u32(buf, i)
            i += 4
            es = 4 if code == 6 else fsize
            if cnt > (end - i) // es:
                err = _E_TRUNC
                err_pos = tok
                break
            runs[nr, 0] = nt
            runs[nr, 1] = cnt
            runs[nr, 2] = i
            runs[nr, 3] = es
            nr += 1
            m = min(cnt, (n - i) // es)  # (all of it unless the data is still arriving)
            _expand(code, es, i, m, nt, kind, sep, num, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7)
            nt += m
            i += m * es
            if m < cnt:
                lst[0] = cnt - m
                lst[1] = code
                break
        elif code == 19 or code == 20:  # ',' ';'  (same separator rule as lexer.py's text scan)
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
    return nt, nr, i, err, err_pos


def _view(data: bytes, offset: int, dtype: str) -> np.ndarray:
    size = np.dtype(dtype).itemsize
    count = (len(data) - offset) // size
    if count <= 0:
        return np.zeros(0, dtype)
    return np.frombuffer(data, dtype=dtype, count=count, offset=offset)


def tokenize_binary(data: bytes, float_size: int, path: str | PathLike[str] | None = None, *, start: int = 16, compressed: bool = False) -> Tokens:
    """Tokens of a binary .X payload (``data`` is the whole file; scanning starts after the header)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    views = [_view(data, k, "<u4") for k in range(4)] + [_view(data, k, "<f4") for k in range(4)] + [_view(data, k, "<f8") for k in range(8)]
    cap = max(len(data) - start, 0) // 2 + 2  # at most one token per 2 bytes
    # allocated here, not in the compiled scan: NumPy asks for huge pages for big arrays (far
    # fewer page faults). start/length stay unwritten under lists (Tokens.runs locates those
    # tokens): np.empty, since zeroing them costs ~1.5 ms a 3 MB file where the heap is reused
    kind = np.empty(cap, np.uint8)
    sep = np.empty(cap, np.uint8)
    num = np.empty(cap, np.float64)
    runs = np.empty((max(len(data) - start, 0) // 6 + 1, 4), np.int64)
    st = np.empty(cap, np.int64)
    ln = np.empty(cap, np.int32)
    nt, nr, _, err, err_pos = _scan(buf, start, len(buf), len(buf), 4 if float_size == 32 else 8, kind, sep, num, runs, st, ln, 0, 0, np.zeros(2, np.int64), *views)
    if err:
        msg = "truncated token (its count runs past the end of the data)" if err == _E_TRUNC else "unknown binary token code"
        found = None
        if err == _E_CODE:
            found = f"code {data[err_pos] | (data[err_pos + 1] << 8)}"
        raise located_error(data, int(err_pos), msg, path=path, binary=True, compressed=compressed, found=found)
    return Tokens(kind[:nt], sep[:nt], st[:nt], ln[:nt], num[:nt], data, True, path, compressed, runs=runs[:nr].copy())
