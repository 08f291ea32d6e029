"""Compressed binary .X on two cores: MSZIP inflate and binary tokenising in a background thread
while the parser consumes the tokens already made.

MSZIP chunks chain their 32 KiB deflate dictionaries, so inflating is one serial stream; what
can run beside it is everything after it. :func:`start` launches one compiled, GIL-free
producer (:func:`_produce`: each chunk inflated by the ISA-L inside python-isal -- zlib when
that is missing or fails its layout self-test -- called from numba through the functions'
addresses, then :func:`.binary._scan` over the bytes that arrived, resuming inside a list when
one is still arriving) and returns a :class:`Stream`: the parser (``reader._Parser`` with
``stream=``) reads the token arrays as they grow and sleeps on an eventfd (:meth:`Stream.wait`)
only where it needs a token not made yet. The output goes straight into the ``bytes`` object
that becomes ``XFile.data``. Used for MSZIP binary files of at least :data:`MIN_COMPRESSED`
bytes on x86-64 Linux-like systems (``os.eventfd``, libz, x86's store order); elsewhere the
one-core path runs.

Published tokens are final: a token's separator can still change while the next bytes are
scanned, so the producer publishes all tokens but the last until the end. The producer checks
what :func:`.mszip.decompress` checks, but on any problem (a bad chunk, a token error) it only
stops and says so: the reader then parses the file again the one-core way, which raises the
error with its usual message -- errors never depend on this module, and neither do values
(the tokens of a finished stream are those of :func:`.binary.tokenize_binary`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
import struct
import threading

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from . import mszip
from .binary import _scan, _view
from .tokens import Tokens

__all__ = ["Stream", "start", "MIN_COMPRESSED", "StreamFailed"]

#: compressed files smaller than this are read on one core (a thread costs ~0.1 ms)
MIN_COMPRESSED = 64 << 10

_ZSTREAM_WORDS = 14  # sizeof(z_stream) on LP64 is 112 bytes


class StreamFailed(Exception):
    """The producer stopped (corrupt data, a bad token): parse again the one-core way."""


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


def _load_write():  # libc write(2): the producer's wake-up call
    try:
        w = ctypes.CDLL(None).write
    except (OSError, AttributeError):
        return None
    w.argtypes, w.restype = [ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t], ctypes.c_ssize_t
    return w


_WRITE = _load_write() if hasattr(os, "eventfd") else None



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
def _inflate_scan(src, out, outr, total, fsize, kind, sep, num, runs, start, length, prog, mode, strm, strm32, zreset, zsetdict, zinflate,
                  ireset, isetdict, iinflate, wake, fd, tick, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7):  # pragma: no cover - compiled
    """Inflate every MSZIP chunk of ``src`` into ``out[16:total]`` (``total`` > 16) and tokenise
    it as it arrives (``outr``: a read-only view of ``out``, the type
    :func:`.binary.tokenize_binary` scans: one compiled ``_scan``); returns ``(ok, tokens, list
    rows)``. ``prog[:2]``: tokens and list rows published, each publication followed by
    ``write(fd, tick, 8)`` (an eventfd write: the parser sleeps in a read of it). The tokens of
    one chunk are published after the next chunk's inflate call: an opaque call, so every store
    of the scan is done by then. ``mode`` 1: ISA-L (``strm``/``strm32``: its ``inflate_state``
    as int64/uint32 words; ``i*`` its functions' addresses), 0: zlib (``strm``: a ``z_stream``;
    ``z*``); ``wake``: the address of ``write``. Each chunk inflates into a scratch buffer with
    one byte more room than declared (a chunk too long is caught), then goes to ``out``."""
    ns = src.shape[0]
    src_p = src.ctypes.data
    out_p = out.ctypes.data
    strm_p = strm.ctypes.data
    tick_p = tick.ctypes.data
    scratch = np.empty(32769, np.uint8)
    scratch_p = scratch.ctypes.data
    pos = 20
    w = 16
    resume = np.int64(16)  # (np.int64, not literals: _scan keeps the one signature tokenize_binary compiled)
    nt = np.int64(0)
    nr = np.int64(0)
    pub_nt = 0
    pub_nr = 0
    lst = np.zeros(2, np.int64)  # a list still arriving (binary._scan)
    while w < total:
        if pos + 6 > ns:
            return False, nt, nr
        usize = np.int64(src[pos]) | (np.int64(src[pos + 1]) << 8)
        csize = np.int64(src[pos + 2]) | (np.int64(src[pos + 3]) << 8)
        if src[pos + 4] != 67 or src[pos + 5] != 75:  # "CK"
            return False, nt, nr
        if usize == 0 or usize > 32768 or usize > total - w or csize < 2 or pos + 4 + csize > ns:
            return False, nt, nr
        h = w - 16 if w - 16 < 32768 else 32768  # the dictionary: the last 32 KiB of output
        room = usize + 1
        if mode == 1:
            _ccall1(ireset, strm_p)
            if h > 0 and _ccall3(isetdict, strm_p, out_p + (w - h), h) != 0:
                return False, nt, nr
            strm[0] = scratch_p  # next_out
            strm32[2] = room  # avail_out
            strm[2] = src_p + pos + 6  # next_in
            strm32[8] = csize - 2  # avail_in
            ok = _ccall1(iinflate, strm_p) == 0 and room - strm32[2] == usize  # ISAL_DECOMP_OK, the declared size
        else:
            if _ccall1(zreset, strm_p) != 0:
                return False, nt, nr
            if h > 0 and _ccall3(zsetdict, strm_p, out_p + (w - h), h) != 0:
                return False, nt, nr
            strm[0] = src_p + pos + 6  # next_in
            strm[1] = csize - 2  # avail_in
            strm[3] = scratch_p  # next_out
            strm[4] = room  # avail_out
            ret = _ccall2(zinflate, strm_p, 4)  # Z_FINISH
            ok = ret == 1 and room - (strm[4] & 0xFFFFFFFF) == usize  # Z_STREAM_END, the declared size
        if not ok:
            return False, nt, nr
        out[w : w + usize] = scratch[:usize]
        if pub_nt > prog[0]:
            prog[0] = pub_nt  # the previous scan's tokens (stored before the calls above)
            prog[1] = pub_nr
            _ccall3(wake, fd, tick_p, 8)
        w += usize
        pos += 4 + csize
        nt, nr, resume, err, _ = _scan(outr, resume, w, total, fsize, kind, sep, num, runs, start, length, nt, nr, lst,
                                       u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7)
        if err:
            return False, nt, nr
        pub_nt = nt - 1 if nt > 0 else 0  # (the last token's separator may still change)
        pub_nr = nr
    return True, nt, nr


@njit(cache=True, nogil=True)
def _produce(src, out, outr, total, fsize, kind, sep, num, runs, start, length, prog, mode, strm, strm32, zreset, zsetdict, zinflate,
             ireset, isetdict, iinflate, wake, fd, tick, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7):  # pragma: no cover - compiled
    """:func:`_inflate_scan`, then ``prog[2]`` = 1 (done) or 2 (failed) and a last wake-up."""
    ok, nt, nr = _inflate_scan(src, out, outr, total, fsize, kind, sep, num, runs, start, length, prog, mode, strm, strm32, zreset, zsetdict, zinflate,
                               ireset, isetdict, iinflate, wake, fd, tick, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7)
    prog[2] = 1 if ok else 2
    _ccall3(wake, fd, tick.ctypes.data, 8)
    return nt, nr


class Stream:
    """The growing token arrays of one compressed binary file (see the module docstring)."""

    def __init__(self, data: bytes, total: int, float_size: int, path) -> None:
        self.total = total
        # the decompressed file, inflated straight into a new bytes object (no copy at the end):
        # the C API's PyBytes_FromStringAndSize(NULL, n) + fill; nothing else sees it before the
        # producer is done except the parser, which reads only the bytes of published tokens
        self.buf = _new_bytes(None, total)
        out = np.ctypeslib.as_array((ctypes.c_uint8 * total).from_address(_bytes_address(self.buf)))
        out[:16] = np.frombuffer(data, np.uint8, 16)
        cap = (total - 16) // 2 + 2
        self.kind = np.empty(cap, np.uint8)
        self.sep = np.empty(cap, np.uint8)
        self.num = np.empty(cap, np.float64)
        self.runs = np.empty(((total - 16) // 6 + 1, 4), np.int64)
        self.start = np.zeros(cap, np.int64)
        self.length = np.zeros(cap, np.int32)
        self.prog = np.zeros(3, np.int64)
        self.failed = False
        self.final: tuple[int, int] | None = None
        zinit, reset, setdict, inflate, zend, version = _ZLIB  # type: ignore[misc]
        isal = _inflater()
        if isal is not None:  # ISA-L (~1.4x zlib's inflate); zlib's functions are passed along unused
            self.mode = 1
            self._strm = np.zeros(_ISAL_STATE_BYTES // 8, np.int64)
            isal[0](self._strm.ctypes.data)
            ifns = isal[1:]
            self._end = lambda p: None
        else:  # zlib (ISA-L's addresses: never called in this mode)
            self.mode = 0
            self._strm = np.zeros(_ZSTREAM_WORDS, np.int64)
            if zinit(self._strm.ctypes.data, -15, version, 8 * _ZSTREAM_WORDS) != 0:
                raise StreamFailed("inflateInit2 failed")
            ifns = (None, None, None)
            self._end = zend
        views = [_view(self.buf, k, "<u4") for k in range(4)] + [_view(self.buf, k, "<f4") for k in range(4)] + [_view(self.buf, k, "<f8") for k in range(8)]
        src = np.frombuffer(data, np.uint8)
        self._result: list = []
        self._fd = os.eventfd(0, os.EFD_CLOEXEC)
        self._tick = np.ones(1, np.uint64)  # what each wake-up adds to the eventfd's counter
        args = (src, out, np.frombuffer(self.buf, np.uint8), total, 4 if float_size == 32 else 8, self.kind, self.sep, self.num, self.runs, self.start, self.length,
                self.prog, self.mode, self._strm, self._strm.view(np.uint32), *[_address(f) for f in (reset, setdict, inflate, *ifns, _WRITE)],
                self._fd, self._tick, *views)
        self._thread = threading.Thread(target=lambda: self._result.append(_produce(*args)), name="kinema-x-inflate", daemon=True)
        self._thread.start()
        self.tokens = Tokens(self.kind[:0], self.sep[:0], self.start[:0], self.length[:0], self.num[:0], self.buf, True, path, True, runs=self.runs[:0])

    @property
    def done(self) -> bool:
        return self.final is not None

    def _finish(self) -> None:
        self._thread.join()
        self._end(self._strm.ctypes.data)
        os.close(self._fd)
        if self.prog[2] != 1 or not self._result:
            self.failed = True
            raise StreamFailed("the producer stopped")
        self.final = tuple(int(v) for v in self._result[0])  # type: ignore[assignment]

    def wait(self, t: int) -> tuple[int, int]:
        """Block until token ``t`` is published or the stream has ended; ``(tokens, list rows)``
        usable now. Raises :class:`StreamFailed` when the producer stopped."""
        if self.final is not None:
            return self.final
        if self.failed:
            raise StreamFailed("the producer stopped")
        prog = self.prog
        while prog[0] <= t and prog[2] == 0:
            os.eventfd_read(self._fd)  # sleeps (GIL released) until the producer's next wake-up
        if prog[2] != 0:
            self._finish()
            return self.final  # type: ignore[return-value]
        return int(prog[0]), int(prog[1])

    def close(self) -> None:
        """Wait for the producer (after a failed parse) without raising."""
        if self.final is None and not self.failed:
            try:
                self._finish()
            except StreamFailed:
                pass

    def data(self) -> bytes:
        """The decompressed file (once the stream has ended)."""
        assert self.final is not None
        return self.buf


def _cpu_idle(ncpu: int) -> bool:
    """Whether a CPU is free right now: fewer runnable tasks (this thread included) than CPUs,
    from ``/proc/loadavg``'s running count (instantaneous, unlike the load averages); ``True``
    where that file is missing."""
    try:
        with open("/proc/loadavg", "rb") as f:
            running = int(f.read().split()[3].split(b"/")[0])
    except (OSError, ValueError, IndexError):
        return True
    return running < ncpu


def start(data: bytes, float_size: int, path=None) -> Stream | None:
    """A :class:`Stream` over a compressed binary file, or ``None`` -- read on one core -- when
    the file is small, zlib is missing, the header is for the one-core path to judge, the process
    may use one CPU only, or no CPU is idle right now (:func:`_cpu_idle`). ``KINEMA_X_STREAM``
    in the environment: ``0`` never streams, ``1`` streams whether a CPU is idle or not."""
    mode = os.environ.get("KINEMA_X_STREAM", "auto")
    if _ZLIB is None or _WRITE is None or len(data) < max(MIN_COMPRESSED, 20) or mode == "0":
        return None
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None  # the producer publishes tokens without fences: x86's store order (TSO) is what keeps them in order
    ncpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if ncpu < 2:
        return None  # pinned to one CPU: a second thread would only take turns with the parser
    if mode != "1" and not _cpu_idle(ncpu):
        return None  # every CPU busy: the producer would take turns with the parser (measured: slower)
    (total,) = struct.unpack_from("<I", data, 16)
    if total <= 16 or total > min(mszip.MAX_DECOMPRESSED, 16 + mszip.MAX_RATIO * max(len(data) - 20, 1)):
        return None
    try:
        return Stream(data, total, float_size, path)
    except StreamFailed:
        return None
