"""MSZIP inflated in one compiled pass (io/x/inflate.py): the bytes of mszip's chunk-by-chunk Python
loop, with ISA-L and with zlib, and on damaged files the loop's own errors (the compiled pass
refuses the file, the loop says where it is bad)."""

import struct
import zlib

import numpy as np
import pytest

from kinema.errors import XFileError
from kinema.io.x import inflate, mszip


def _payload(n: int, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    words = [b"%d.%06d;" % (int(v), int(v * 1e6) % 1000000) for v in rng.random(n) * 100]
    return b" Header { 1; 2; 3; }\n" + b"".join(words)


def _python_loop(monkeypatch, data: bytes):
    """mszip.decompress without the compiled pass: the reference."""
    with monkeypatch.context() as m:
        m.setattr(inflate, "decompress", lambda data, total: None)
        try:
            return mszip.decompress(data)
        except XFileError as e:
            return e


def _outcome(data: bytes):
    try:
        return mszip.decompress(data)
    except XFileError as e:
        return e


@pytest.mark.parametrize("inflater", ["isal", "zlib"])
def test_compiled_pass_equals_python_loop(monkeypatch, inflater):
    assert inflate._inflater() is not None  # python-isal is a dependency and passes the self-test
    if inflater == "zlib":
        monkeypatch.setattr(inflate, "_inflater", lambda: None)
    assert inflate.inflater_state()[0] == (1 if inflater == "isal" else 0)
    for n, seed in ((30000, 1), (3000, 2), (1, 3)):  # ~300 KB (back references across chunks), ~30 KB, one tiny chunk
        data = mszip.compress(b"xof 0303bzip0032" + _payload(n, seed))
        total = struct.unpack_from("<I", data, 16)[0]
        fast = inflate.decompress(data, total)
        ref = _python_loop(monkeypatch, data)
        assert type(fast) is bytes and fast == ref and len(fast) == total
        assert mszip.decompress(data) == ref


def test_a_whole_last_chunk_keeps_the_bytes_terminated():
    """The last chunk's spare byte of room lands on the bytes object's terminating NUL, which is
    written back: the result is an ordinary bytes object (its C string still ends)."""
    plain = b"xof 0303bzip0032" + bytes(range(256)) * 256  # exactly 2 chunks of 32 KiB
    data = mszip.compress(plain)
    out = inflate.decompress(data, len(plain))
    assert out == plain
    import ctypes

    addr = ctypes.cast(ctypes.c_char_p(out), ctypes.c_void_p).value
    assert ctypes.c_uint8.from_address(addr + len(out)).value == 0


@pytest.mark.parametrize("inflater", ["isal", "zlib"])
def test_damaged_files_refused_then_explained(monkeypatch, inflater):
    """Random damage (bytes flipped in chunk headers and deflate data, truncation, sizes changed):
    the compiled pass refuses exactly what the Python loop rejects, and mszip.decompress then
    gives the loop's error; what the loop accepts, the compiled pass inflates to the same bytes."""
    if inflater == "zlib":
        monkeypatch.setattr(inflate, "_inflater", lambda: None)
    good = mszip.compress(b"xof 0303bzip0032" + _payload(12000, 4))
    heads, pos = [], 20
    while pos + 6 <= len(good):
        heads.append(pos)
        pos += 4 + struct.unpack_from("<H", good, pos + 2)[0]
    assert len(heads) >= 4
    rng = np.random.default_rng(11)
    kinds = {"ok": 0, "error": 0}
    for i in range(150):
        bad = bytearray(good)
        how = i % 4
        if how == 0:  # flip bytes somewhere after the size field
            for _ in range(int(rng.integers(1, 4))):
                bad[int(rng.integers(20, len(bad)))] ^= int(rng.integers(1, 256))
        elif how == 1:  # truncate
            bad = bad[: int(rng.integers(20, len(bad)))]
        elif how == 2:  # a chunk's declared sizes
            pos = heads[int(rng.integers(0, len(heads)))]
            bad[pos + int(rng.integers(0, 4))] ^= int(rng.integers(1, 256))
        else:  # the declared total
            struct.pack_into("<I", bad, 16, max(17, struct.unpack_from("<I", bad, 16)[0] + int(rng.integers(-40000, 40000))))
        bad = bytes(bad)
        ref = _python_loop(monkeypatch, bad)
        got = _outcome(bad)
        total = struct.unpack_from("<I", bad, 16)[0] if len(bad) >= 20 else 0
        fast = inflate.decompress(bad, total) if 16 < total <= mszip.MAX_DECOMPRESSED else None
        if isinstance(ref, XFileError):
            kinds["error"] += 1
            assert fast is None or len(fast) != total  # (never accepted where the loop says no)
            assert isinstance(got, XFileError) and str(got) == str(ref)
        else:
            kinds["ok"] += 1
            assert got == ref and (fast is None or fast == ref)
    assert kinds["error"] > 50  # (the damage reached the checks)


def test_no_zlib_means_the_python_loop(monkeypatch):
    data = mszip.compress(b"xof 0303bzip0032" + _payload(3000, 5))
    monkeypatch.setattr(inflate, "_ZLIB", None)
    assert inflate.inflater_state() is None and inflate.decompress(data, struct.unpack_from("<I", data, 16)[0]) is None
    assert mszip.decompress(data)[16:] == _payload(3000, 5)


def test_zlib_stream_compressed_with_a_dictionary_chain():
    """Chunks compressed by zlib itself with the previous chunk as dictionary (as D3DX writes them),
    inflated by the compiled pass."""
    payload = _payload(20000, 6)
    head = b"xof 0303bzip0032"
    parts, history = [head, struct.pack("<I", 16 + len(payload))], b""
    for i in range(0, len(payload), mszip.CHUNK):
        chunk = payload[i : i + mszip.CHUNK]
        c = zlib.compressobj(9, zlib.DEFLATED, -15, zdict=history) if history else zlib.compressobj(9, zlib.DEFLATED, -15)
        body = c.compress(chunk) + c.flush()
        parts.append(struct.pack("<HH", len(chunk), len(body) + 2) + b"CK" + body)
        history = chunk
    data = b"".join(parts)
    assert inflate.decompress(data, 16 + len(payload)) == head + payload
