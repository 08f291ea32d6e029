"""MSZIP, the compression of ``tzip``/``bzip`` .X files.

Layout after the 16-byte header: a DWORD with the decompressed size of the whole file (header
included), then chunks of ``WORD uncompressed size, WORD compressed size, b"CK", raw deflate``.
The compressed size counts the ``CK``. Each chunk inflates to at most 32 KiB and may refer back
into the previous chunk's output (the 32 KiB deflate dictionary is carried over), so each chunk
is inflated with the previous output as ``zdict``. The chunks are inflated in one compiled pass
(:mod:`.inflate`); a file that pass refuses is inflated again here, chunk by chunk, to say where
it is bad.

Decompression is bounded: every chunk must inflate to exactly its declared size, the total to
exactly the header's declared size, and that size may not exceed ``max_size`` -- a zip bomb or a
corrupt chunk is an :class:`~kinema.errors.XFileError`, never a large allocation.
"""

from __future__ import annotations

import struct
import zlib
from os import PathLike

try:  # ISA-L's inflate is ~1.5x zlib's (the same raw-deflate + zdict API); zlib when it is absent
    from isal import isal_zlib as _inflate_lib
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    _inflate_lib = zlib  # type: ignore[assignment]
_ERRORS = (zlib.error, _inflate_lib.error)  # isal's IsalError is not a zlib.error

from ...errors import XFileError
from . import inflate as _compiled

__all__ = ["decompress", "compress", "CHUNK", "MAX_DECOMPRESSED", "MAX_RATIO"]

CHUNK = 32768
#: Largest decompressed .X file accepted (the header's declared size is checked against it).
MAX_DECOMPRESSED = 1 << 30
#: deflate cannot expand more than ~1032x; a declared size beyond this ratio is a lie.
MAX_RATIO = 1100
#: chunks whose worst-case inflated size (1032 x compressed) stays under this are inflated in one
#: unbounded call (faster); larger ones with an output limit of their declared size + 1
_UNBOUNDED_MAX = 16 << 20


def decompress(data: bytes, path: str | PathLike[str] | None = None, max_size: int = MAX_DECOMPRESSED) -> bytes:
    """The decompressed file (its 16-byte header followed by the inflated payload)."""

    def fail(msg: str, off: int, expected: str | None = None, found: str | None = None) -> XFileError:
        return XFileError(f"MSZIP: {msg}", path=path, offset=off, expected=expected, found=found)

    if len(data) < 20:
        raise fail("file ends before the decompressed-size field", len(data), "4 bytes after the header")
    (total,) = struct.unpack_from("<I", data, 16)
    if total < 16:
        raise fail("declared decompressed size is smaller than the header", 16, "at least 16", str(total))
    limit = min(max_size, 16 + MAX_RATIO * max(len(data) - 20, 1))
    if total > limit:
        raise fail("declared decompressed size is too large for the file", 16, f"at most {limit} bytes", f"{total} bytes")
    fast = _compiled.decompress(data, total)  # every chunk in one compiled pass (inflate.py)
    if fast is not None:
        return fast
    # a bad chunk (or no compiled inflater): chunk by chunk, to say which and why
    want = total - 16
    parts = [data[:16]]
    got = 0
    pos = 20
    history = b""
    block = 0
    inflate = _inflate_lib.decompressobj
    while got < want:
        if pos + 6 > len(data):
            raise fail(f"file ends inside chunk {block}'s header", pos, f"{want - got} more decompressed bytes")
        usize, csize = struct.unpack_from("<HH", data, pos)
        if data[pos + 4 : pos + 6] != b"CK":
            raise fail(f"chunk {block} has no 'CK' signature", pos + 4, "'CK'", repr(data[pos + 4 : pos + 6]))
        if usize == 0 or usize > CHUNK:
            raise fail(f"chunk {block} declares {usize} decompressed bytes", pos, f"1..{CHUNK}")
        if usize > want - got:
            raise fail(f"chunk {block} overruns the declared file size", pos, f"at most {want - got} bytes", f"{usize}")
        if csize < 2 or pos + 4 + csize > len(data):
            raise fail(f"chunk {block} is truncated", pos + 2, f"{csize} compressed bytes", f"{len(data) - pos - 4}")
        payload = data[pos + 6 : pos + 4 + csize]
        try:
            d = inflate(-15, zdict=history) if history else inflate(-15)
            chunk = d.decompress(payload) if 1032 * csize <= _UNBOUNDED_MAX else d.decompress(payload, usize + 1)
        except _ERRORS as e:
            raise fail(f"chunk {block} is corrupt ({e})", pos + 6) from None
        if len(chunk) != usize:
            raise fail(f"chunk {block} inflates to the wrong size", pos + 6, f"{usize} bytes", f"{len(chunk)}{'+' if len(chunk) > usize else ''} bytes")
        parts.append(chunk)
        got += usize
        # the next chunk's dictionary: the last 32 KiB of output (one whole chunk needs no copy)
        history = chunk if usize == CHUNK else (history + chunk)[-CHUNK:]
        pos += 4 + csize
        block += 1
    return b"".join(parts)


def compress(data: bytes, level: int = 6) -> bytes:
    """MSZIP-compress a whole file (``data`` starts with its 16-byte header, kept as is)."""
    header, payload = data[:16], data[16:]
    parts = [header, struct.pack("<I", len(data))]
    history = b""
    for i in range(0, len(payload), CHUNK):
        chunk = payload[i : i + CHUNK]
        c = zlib.compressobj(level, zlib.DEFLATED, -15, zdict=history) if history else zlib.compressobj(level, zlib.DEFLATED, -15)
        body = c.compress(chunk) + c.flush(zlib.Z_FINISH)
        parts.append(struct.pack("<HH", len(chunk), len(body) + 2) + b"CK" + body)
        history = (history + chunk)[-CHUNK:]
    return b"".join(parts)
