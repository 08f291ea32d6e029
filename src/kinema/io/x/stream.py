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
import os
import platform
import struct
import threading

import numpy as np
from numba import njit

from ...cpus import usable_cpus
from . import mszip
from .binary import _scan, _view
from .inflate import _ZLIB, _address, _bytes_address, _ccall3, _new_bytes, inflate_chunk, inflater_state
from .tokens import Tokens

__all__ = ["Stream", "start", "MIN_COMPRESSED", "StreamFailed"]

#: compressed files smaller than this are read on one core (a thread costs ~0.1 ms)
MIN_COMPRESSED = 64 << 10


class StreamFailed(Exception):
    """The producer stopped (corrupt data, a bad token): parse again the one-core way."""


def _load_write():  # libc write(2): the producer's wake-up call
    try:
        w = ctypes.CDLL(None).write
    except (OSError, AttributeError):
        return None
    w.argtypes, w.restype = [ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t], ctypes.c_ssize_t
    return w


_WRITE = _load_write() if hasattr(os, "eventfd") else None


@njit(cache=True, nogil=True)
def _inflate_scan(src, out, outr, total, fsize, kind, sep, num, runs, start, length, prog, mode, strm, strm32, zreset, zsetdict, zinflate,
                  ireset, isetdict, iinflate, wake, fd, tick, u0, u1, u2, u3, f0, f1, f2, f3, d0, d1, d2, d3, d4, d5, d6, d7):  # pragma: no cover - compiled
    """Inflate every MSZIP chunk of ``src`` into ``out[16:total]`` (``total`` > 16) and tokenise
    it as it arrives (``outr``: a read-only view of ``out``, the type
    :func:`.binary.tokenize_binary` scans: one compiled ``_scan``); returns ``(ok, tokens, list
    rows)``. ``prog[:2]``: tokens and list rows published, each publication followed by
    ``write(fd, tick, 8)`` (an eventfd write: the parser sleeps in a read of it). The tokens of
    one chunk are published after the next chunk's inflate call: an opaque call, so every store
    of the scan is done by then. Chunks: :func:`.inflate.inflate_chunk` (``mode``, ``strm*``,
    ``z*``, ``i*``), straight into ``out`` with one byte more room than declared: that byte
    lands past the published tokens' bytes, and after the last chunk on ``out[total]``.
    ``wake``: the address of ``write``."""
    out_p = out.ctypes.data
    tick_p = tick.ctypes.data
    pos = 20
    w = 16
    resume = np.int64(16)  # (np.int64, not literals: _scan keeps the one signature tokenize_binary compiled)
    nt = np.int64(0)
    nr = np.int64(0)
    pub_nt = 0
    pub_nr = 0
    lst = np.zeros(2, np.int64)  # a list still arriving (binary._scan)
    while w < total:
        took = inflate_chunk(src, pos, w, total, out_p, mode, strm, strm32, zreset, zsetdict, zinflate, ireset, isetdict, iinflate)
        if took < 0:
            return False, nt, nr
        usize = np.int64(src[pos]) | (np.int64(src[pos + 1]) << 8)
        if pub_nt > prog[0]:
            prog[0] = pub_nt  # the previous scan's tokens (stored before the calls above)
            prog[1] = pub_nr
            _ccall3(wake, fd, tick_p, 8)
        w += usize
        pos += took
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


def _declared_total(data: bytes) -> int | None:
    """The header's decompressed size when it is one the producer may allocate, else ``None``
    (the one-core path then says what is wrong)."""
    if len(data) < 20:
        return None
    (total,) = struct.unpack_from("<I", data, 16)
    if total <= 16 or total > min(mszip.MAX_DECOMPRESSED, 16 + mszip.MAX_RATIO * max(len(data) - 20, 1)):
        return None
    return total


class Stream:
    """The growing token arrays of one compressed binary file (see the module docstring)."""

    def __init__(self, data: bytes, total: int, float_size: int, path) -> None:
        inf = inflater_state()  # ISA-L's (~1.4x zlib's inflate), else zlib's
        if inf is None:
            raise StreamFailed("no inflater")
        self.mode, self._strm, ifns, zfns, self._end = inf
        self.total = total
        # the decompressed file, inflated straight into a new bytes object (no copy at the end):
        # the C API's PyBytes_FromStringAndSize(NULL, n) + fill; nothing else sees it before the
        # producer is done except the parser, which reads only the bytes of published tokens
        self.buf = _new_bytes(None, total)
        # total + 1 bytes: the last chunk's byte of spare room lands on the terminating NUL that
        # CPython allocates after the bytes (written back in _finish)
        self._out = out = np.ctypeslib.as_array((ctypes.c_uint8 * (total + 1)).from_address(_bytes_address(self.buf)))
        out[:16] = np.frombuffer(data, np.uint8, 16)
        cap = (total - 16) // 2 + 2
        self.kind = np.empty(cap, np.uint8)
        self.sep = np.empty(cap, np.uint8)
        self.num = np.empty(cap, np.float64)
        self.runs = np.empty(((total - 16) // 6 + 1, 4), np.int64)
        self.start = np.empty(cap, np.int64)
        self.length = np.empty(cap, np.int32)
        self.prog = np.zeros(3, np.int64)
        self.failed = False
        self.final: tuple[int, int] | None = None
        views = [_view(self.buf, k, "<u4") for k in range(4)] + [_view(self.buf, k, "<f4") for k in range(4)] + [_view(self.buf, k, "<f8") for k in range(8)]
        src = np.frombuffer(data, np.uint8)
        self._result: list = []
        self._fd = os.eventfd(0, os.EFD_CLOEXEC)
        self._tick = np.ones(1, np.uint64)  # what each wake-up adds to the eventfd's counter
        args = (src, out, np.frombuffer(self.buf, np.uint8), total, 4 if float_size == 32 else 8, self.kind, self.sep, self.num, self.runs, self.start, self.length,
                self.prog, self.mode, self._strm, self._strm.view(np.uint32), *zfns, *ifns, _address(_WRITE), self._fd, self._tick, *views)
        self._thread = threading.Thread(target=lambda: self._result.append(_produce(*args)), name="kinema-x-inflate", daemon=True)
        self._thread.start()
        self.tokens = Tokens(self.kind[:0], self.sep[:0], self.start[:0], self.length[:0], self.num[:0], self.buf, True, path, True, runs=self.runs[:0])

    @property
    def done(self) -> bool:
        return self.final is not None

    def _finish(self) -> None:
        self._thread.join()
        self._out[self.total] = 0
        if self._end is not None:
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
    ncpu = usable_cpus()
    if ncpu < 2:
        return None  # pinned to one CPU: a second thread would only take turns with the parser
    if mode != "1" and not _cpu_idle(ncpu):
        return None  # every CPU busy: the producer would take turns with the parser (measured: slower)
    total = _declared_total(data)
    if total is None:
        return None
    try:
        return Stream(data, total, float_size, path)
    except StreamFailed:
        return None
