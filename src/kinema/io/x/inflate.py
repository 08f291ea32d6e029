"""MSZIP chunks inflated by compiled code: ISA-L (the copy inside python-isal) or zlib, called
through their functions' addresses from numba, with one inflater state reset for each chunk.

Python's ``isal_zlib.decompressobj(zdict=...)`` costs ~26 µs a chunk before any byte is
inflated; here one state is reset for each chunk and its dictionary is the output itself (the
CD-size ``wall_with_pillars.x``, 2.9 MB in 88 chunks: 3.3 ms against 5.4-6.0 ms). ISA-L is
used when it passes a self-test of the ``struct inflate_state`` layout assumed here, zlib
otherwise (its ``z_stream`` layout is LP64's). :func:`decompress` is the fast path of
:func:`.mszip.decompress` (which falls back to its Python loop, and its located errors, on any
problem); :mod:`.stream` runs the same inflaters in its background thread.
"""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["decompress", "inflater_state", "inflate_chunk"]

_ZSTREAM_WORDS = 14  # sizeof(z_stream) on LP64 is 112 bytes


def _load_zlib():  # -> (inflateInit2_, inflateReset, inflateSetDictionary, inflate, inflateEnd, version) or None
    name = ctypes.util.find_library("z") or "libz.so.1"
    try:
        lib = ctypes.CDLL(name)
        init = lib.inflateInit2_
        reset, setdict, inflate, end, version = lib.inflateReset, lib.inflateSetDictionary, lib.inflate, lib.inflateEnd, lib.zlibVersion
    except (OSError, AttributeError):
        return None
    init.argtypes, init.restype = [ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_int], ctypes.c_int
    reset.argtypes, reset.restype = [ctypes.c_void_p], ctypes.c_int
    setdict.argtypes, setdict.restype = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint], ctypes.c_int
    inflate.argtypes, inflate.restype = [ctypes.c_void_p, ctypes.c_int], ctypes.c_int
    end.argtypes, end.restype = [ctypes.c_void_p], ctypes.c_int
    version.argtypes, version.restype = [], ctypes.c_char_p
    if ctypes.sizeof(ctypes.c_void_p) != 8 or ctypes.sizeof(ctypes.c_ulong) != 8:
        return None  # the z_stream layout below is LP64's
    return init, reset, setdict, inflate, end, version()


_ZLIB = _load_zlib()

#: bytes reserved for ISA-L's ``struct inflate_state`` (~80 KB in ISA-L 2.3x)
_ISAL_STATE_BYTES = 256 << 10


def _isal_step(fns, st: np.ndarray, dict_: bytes, payload: bytes, room: int) -> tuple[int, bytes]:
    """One chunk through ISA-L from Python (the self-test): ``(return code, output)``. Fields
    used: ``next_out`` (byte 0), ``avail_out`` (8), ``next_in`` (16), ``avail_in`` (32) -- the
    head of ``struct inflate_state``, the same in every ISA-L 2.x."""
    init, reset, setdict, inflate = fns
    reset(st.ctypes.data)
    d = np.frombuffer(dict_, np.uint8) if dict_ else None
    if d is not None and setdict(st.ctypes.data, d.ctypes.data, len(d)) != 0:
        return -100, b""
    src = np.frombuffer(payload, np.uint8)
    out = np.zeros(room, np.uint8)
    s64, s32 = st.view(np.int64), st.view(np.uint32)
    s64[0], s32[2], s64[2], s32[8] = out.ctypes.data, room, src.ctypes.data, len(src)
    ret = inflate(st.ctypes.data)
    return ret, out[: room - int(s32[2])].tobytes()


def _load_isal():  # -> (init, reset, set_dict, inflate) of the ISA-L inside python-isal, or None
    try:
        from isal import isal_zlib

        lib = ctypes.CDLL(isal_zlib.__file__)
        fns = (lib["isal_inflate_init"], lib["isal_inflate_reset"], lib["isal_inflate_set_dict"], lib["isal_inflate"])
    except (ImportError, OSError, AttributeError):
        return None
    fns[0].argtypes, fns[0].restype = [ctypes.c_void_p], None
    fns[1].argtypes, fns[1].restype = [ctypes.c_void_p], None
    fns[2].argtypes, fns[2].restype = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32], ctypes.c_int
    fns[3].argtypes, fns[3].restype = [ctypes.c_void_p], ctypes.c_int
    # self-test of the struct layout assumed above: an MSZIP-like pair of chunks, the second
    # referring back into the first through the dictionary (and a chunk too long: caught)
    import zlib

    rng = np.random.default_rng(7)
    a = bytes(rng.integers(0, 16, 32768, dtype=np.uint8))
    b = a[1000:9000] + bytes(rng.integers(0, 16, 4000, dtype=np.uint8)) + a[20000:30000]
    c = zlib.compressobj(6, zlib.DEFLATED, -15, zdict=a)
    payload = c.compress(b) + c.flush()
    st = np.zeros(_ISAL_STATE_BYTES, np.uint8)
    fns[0](st.ctypes.data)
    ok = _isal_step(fns, st, a, payload, len(b) + 1) == (0, b) and _isal_step(fns, st, a, payload, len(b) - 5)[1] == b[:-5]
    return fns if ok else None


_ISAL = None  # loaded (and self-tested) on first use: _inflater()
_ISAL_TRIED = False


def _inflater():  # -> ISA-L's (init, reset, set_dict, inflate) when it passes its self-test, else None (zlib is used)
    global _ISAL, _ISAL_TRIED
    if not _ISAL_TRIED:
        _ISAL_TRIED = True
        _ISAL = _load_isal()
    return _ISAL


_new_bytes = ctypes.pythonapi.PyBytes_FromStringAndSize
_new_bytes.argtypes, _new_bytes.restype = [ctypes.c_void_p, ctypes.c_ssize_t], ctypes.py_object
_bytes_address = ctypes.pythonapi.PyBytes_AsString
_bytes_address.argtypes, _bytes_address.restype = [ctypes.py_object], ctypes.c_void_p


# ----- calling C through a function address (an int64 argument) -------------------------------
# ctypes function objects as kernel arguments cost ~0.2 ms each in numba's dispatch (typeof in
# Python); addresses are plain integers, and compiled in as arguments they keep the on-disk
# cache valid across processes (ASLR). Every argument is passed as a 64-bit integer and the
# result read as a C int: right for the pointer/int/unsigned parameters of the functions used
# here on the LP64 ABIs (x86-64 SysV, AArch64); a void or ssize_t result is ignored.
def _ccall_codegen(nargs: int):
    i64, i32 = ir.IntType(64), ir.IntType(32)

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(i32, [i64] * nargs)
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.sext(builder.call(fptr, list(args[1:])), i64)

    return codegen


@intrinsic
def _ccall1(typingctx, fn, a):
    return types.int64(types.int64, types.int64), _ccall_codegen(1)


@intrinsic
def _ccall2(typingctx, fn, a, b):
    return types.int64(types.int64, types.int64, types.int64), _ccall_codegen(2)


@intrinsic
def _ccall3(typingctx, fn, a, b, c):
    return types.int64(types.int64, types.int64, types.int64, types.int64), _ccall_codegen(3)


def _address(f) -> int:
    """A ctypes function's address (0 for ``None``: a function the kernel will not call)."""
    return 0 if f is None else int(ctypes.cast(f, ctypes.c_void_p).value)


@njit(cache=True, nogil=True)
def inflate_chunk(src, pos, w, total, out_p, mode, strm, strm32, zreset, zsetdict, zinflate, ireset, isetdict, iinflate):  # pragma: no cover - compiled
    """The MSZIP chunk whose header is at ``src[pos]``, inflated to ``out_p + w`` (the output's
    address and the bytes already there; the chunk's dictionary is the last 32 KiB of them):
    the bytes it took from ``src`` (header included), or -1 when the header or the chunk is bad
    (no ``CK``, sizes out of range or past the ``total`` declared, an inflate error, or another
    size than declared). The output gets one byte more room than declared, so a chunk too long
    is caught: ``out_p`` needs one byte past ``total``. ``mode`` 1: ISA-L (``strm``/``strm32``:
    its ``inflate_state`` as int64/uint32 words; ``i*`` its functions' addresses), 0: zlib
    (``strm``: a ``z_stream``; ``z*``)."""
    ns = src.shape[0]
    if pos + 6 > ns:
        return -1
    usize = np.int64(src[pos]) | (np.int64(src[pos + 1]) << 8)
    csize = np.int64(src[pos + 2]) | (np.int64(src[pos + 3]) << 8)
    if src[pos + 4] != 67 or src[pos + 5] != 75:  # "CK"
        return -1
    if usize == 0 or usize > 32768 or usize > total - w or csize < 2 or pos + 4 + csize > ns:
        return -1
    strm_p = strm.ctypes.data
    h = w - 16 if w - 16 < 32768 else 32768
    room = usize + 1
    if mode == 1:
        _ccall1(ireset, strm_p)
        if h > 0 and _ccall3(isetdict, strm_p, out_p + (w - h), h) != 0:
            return -1
        strm[0] = out_p + w  # next_out
        strm32[2] = room  # avail_out
        strm[2] = src.ctypes.data + pos + 6  # next_in
        strm32[8] = csize - 2  # avail_in
        ok = _ccall1(iinflate, strm_p) == 0 and room - strm32[2] == usize  # ISAL_DECOMP_OK, the declared size
    else:
        if _ccall1(zreset, strm_p) != 0:
            return -1
        if h > 0 and _ccall3(zsetdict, strm_p, out_p + (w - h), h) != 0:
            return -1
        strm[0] = src.ctypes.data + pos + 6  # next_in
        strm[1] = csize - 2  # avail_in
        strm[3] = out_p + w  # next_out
        strm[4] = room  # avail_out
        ok = _ccall2(zinflate, strm_p, 4) == 1 and room - (strm[4] & 0xFFFFFFFF) == usize  # Z_FINISH: Z_STREAM_END, the declared size
    return 4 + csize if ok else -1


@njit(cache=True, nogil=True)
def _inflate_all(src, out, total, mode, strm, strm32, zreset, zsetdict, zinflate, ireset, isetdict, iinflate):  # pragma: no cover - compiled
    """Every MSZIP chunk of ``src`` into ``out[16:total]`` (``out`` has ``total + 1`` bytes):
    ``True`` when each inflated to its declared size and the sizes add up to ``total``."""
    out_p = out.ctypes.data
    pos = 20
    w = 16
    while w < total:
        took = inflate_chunk(src, pos, w, total, out_p, mode, strm, strm32, zreset, zsetdict, zinflate, ireset, isetdict, iinflate)
        if took < 0:
            return False
        w += np.int64(src[pos]) | (np.int64(src[pos + 1]) << 8)
        pos += took
    return True


def inflater_state():
    """``(mode, state, (reset, set_dict, inflate) addresses of ISA-L, (reset, set_dict, inflate)
    addresses of zlib, end)``: a fresh inflater, ISA-L's (``mode`` 1) when it passes its
    self-test, else zlib's (``mode`` 0; ``end(state)`` frees it), or ``None`` without zlib.
    The functions of the mode not chosen are passed along unused."""
    if _ZLIB is None:
        return None
    zinit, reset, setdict, inflate, zend, version = _ZLIB
    zfns = tuple(_address(f) for f in (reset, setdict, inflate))
    isal = _inflater()
    if isal is not None:
        strm = np.zeros(_ISAL_STATE_BYTES // 8, np.int64)
        isal[0](strm.ctypes.data)
        return 1, strm, tuple(_address(f) for f in isal[1:]), zfns, None
    strm = np.zeros(_ZSTREAM_WORDS, np.int64)
    if zinit(strm.ctypes.data, -15, version, 8 * _ZSTREAM_WORDS) != 0:
        return None
    return 0, strm, (0, 0, 0), zfns, zend


def decompress(data: bytes, total: int) -> bytes | None:
    """The decompressed file (``data``'s 16-byte header, then every chunk inflated), ``total``
    bytes as the header declares, or ``None`` when a chunk is bad or no inflater can be called
    (:func:`.mszip.decompress` then runs its own loop and says what is wrong)."""
    if total <= 16 or len(data) < 20:
        return None
    inf = inflater_state()
    if inf is None:
        return None
    mode, strm, ifns, zfns, end = inf
    buf = _new_bytes(None, total)
    # total + 1 bytes: the last chunk's one byte of spare room lands on the bytes object's
    # terminating NUL (allocated by CPython), written back below
    out = np.ctypeslib.as_array((ctypes.c_uint8 * (total + 1)).from_address(_bytes_address(buf)))
    out[:16] = np.frombuffer(data, np.uint8, 16)
    try:
        ok = _inflate_all(np.frombuffer(data, np.uint8), out, total, mode, strm, strm.view(np.uint32), *zfns, *ifns)
    finally:
        out[total] = 0
        if end is not None:
            end(strm.ctypes.data)
    return buf if ok else None
