"""Bad input: every problem is one XFileError with a location and what was expected; nothing hangs or crashes."""

import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from kinema.errors import XFileError
from kinema.io import x
from kinema.io.x import mszip
from kinema.scene.from_x import scene_from_xfile
from tests.conftest import shared_path

TXT = b"xof 0303txt 0032\n"
BIN = b"xof 0303bin 0032"


def _bin(*parts: bytes) -> bytes:
    return BIN + b"".join(parts)


def tok(code: int) -> bytes:
    return struct.pack("<H", code)


def name(s: str) -> bytes:
    return struct.pack("<HI", 1, len(s)) + s.encode()


def ints(*v: int) -> bytes:
    return struct.pack("<HI", 6, len(v)) + struct.pack(f"<{len(v)}I", *v)


def floats(*v: float) -> bytes:
    return struct.pack("<HI", 7, len(v)) + struct.pack(f"<{len(v)}f", *v)


def err(data: bytes, **kw) -> XFileError:
    with pytest.raises(XFileError) as ei:
        x.read(data, **kw)
    return ei.value


def test_text_errors_carry_line_and_column():
    e = err(TXT + b"Frame F {\n  FrameTransformMatrix {\n    1,0,0,0, 0,1,0,0 0,0,1,0, 0,0,0,1;;\n  }\n}\n")
    assert (e.line, e.column) == (4, 20) and e.expected == "';' or ','" and e.path is None
    e = err(TXT + b'TextureFilename { "unterminated; }')
    assert e.line == 2 and "unterminated string" in str(e)
    e = err(TXT + b"template T { <1234> DWORD a; }")
    assert "GUID" in str(e) and e.line == 2


def test_binary_errors_carry_offsets():
    short = _bin(name("Header"), tok(10), ints(1, 2), tok(11))  # a member missing
    e = err(short)
    assert e.offset == 16 + 12 + 2 + 14 and e.line is None and "flags" in str(e) and e.found == "'}'"
    e = err(_bin(name("Header"), tok(10), tok(99)))
    assert "unknown binary token" in str(e) and e.offset == 16 + 12 + 2
    # errors inside integer/float lists name the element's own bytes (Tokens.runs, not start[])
    e = err(_bin(name("Header"), tok(10), ints(1, 2), tok(20), ints(3), tok(11)))  # ';' after a list
    assert e.offset == 16 + 12 + 2 + 6 + 4 and "minor" in str(e)  # the second element's 4 bytes
    vec = _bin(name("Mesh"), tok(10), ints(2), floats(0, 0, 0, 1, 0, 0), tok(19), tok(20), ints(1, 3, 0, 1, 9), tok(11))
    e = err(vec)  # ',;' after the vertex list: a bad separator on its last element (float 6 of 6)
    assert e.offset == 16 + 10 + 2 + 10 + 6 + 5 * 4 and "bad separator" in str(e)


def test_truncated_files_everywhere():
    """Cut real files (text, binary, compressed) at many points: either a valid prefix or an XFileError."""
    for rel in ("assimp/models/test_cube_text.x", "assimp/models/test_cube_binary.x", "assimp/models/test_cube_compressed.x"):
        data = shared_path("corpus", "x", *rel.split("/")).read_bytes()
        for cut in list(range(0, 40)) + list(range(40, len(data), max(1, len(data) // 150))):
            try:
                x.read(data[:cut])
            except XFileError as e:
                assert str(e)
            # anything else propagates and fails the test


def test_wrong_counts():
    e = err(TXT + b"Mesh { 3; 0;0;0;, 1;0;0;; 0; }")
    assert "vertices" in str(e)
    e = err(TXT + b"Mesh { 4294967295; 0;0;0;; 0; }")  # a count that claims far more data than the file holds
    assert "claims 4294967295" in str(e) and e.found == "the end of the data"
    e = err(TXT + b"FloatKeys { 2; 1, 2, 3; }")
    assert "more values than its template" in str(e)
    e = err(_bin(name("FloatKeys"), tok(10), ints(1000000), floats(1.0), tok(11)))
    assert "claims 1000000" in str(e)
    e = err(_bin(name("Mesh"), tok(10), struct.pack("<HI", 7, 0x7FFFFFFF)))  # a list longer than the file
    assert "truncated token" in str(e)
    e = err(_bin(name("Frame"), struct.pack("<HI", 1, 0xFFFFFFF0)))
    assert "truncated token" in str(e)


def test_bad_values_and_tokens():
    assert "expected an integer (WORD)" in str(err(TXT + b"Header { 1; 2.5; 3; }"))
    assert "out of range" in str(err(TXT + b"Header { 70000; 0; 0; }"))  # WORD
    assert "out of range" in str(err(TXT + b"Header { -1; 0; 0; }"))
    assert "out of range" in str(err(TXT + b"Header { 99999999999999999999999; 0; 0; }"))
    assert "unexpected character" in str(err(TXT + b"Header > { }"))
    assert "unexpected token" in str(err(TXT + b"{ }"))
    assert "missing '{'" in str(err(TXT + b"Header x y"))
    assert "unknown member type 'Nope'" in str(err(TXT + b"template T { <11111111-1111-1111-1111-111111111111> Nope n; }"))
    assert "not an earlier integer member" in str(err(TXT + b"template T { <11111111-1111-1111-1111-111111111111> array DWORD a[n]; DWORD n; }"))


def test_missing_reference():
    e = err(TXT + b"Frame F {\n AnimationSet { }\n { Missing }\n}")
    assert "undefined object 'Missing'" in str(e) and e.line == 4


def test_deep_nesting_is_an_error_not_a_recursion_error():
    deep = TXT + b"Frame { " * 5000 + b"}" * 5000
    e = err(deep)
    assert "nested deeper" in str(e)
    ok = TXT + b"Frame { " * 200 + b"}" * 200
    assert len(scene_from_xfile(x.read(ok)).frames) == 200
    chain = b"".join(b"template T%d { <11111111-1111-1111-1111-%012d> T%d a; }\n" % (i + 1, i + 1, i) for i in range(100))
    src = TXT + b"template T0 { <11111111-1111-1111-1111-000000000000> DWORD v; }\n" + chain + b"T100 { 1; }"
    assert "nested too deeply" in str(err(src))


def _mszip(payload: bytes, *, declared: int | None = None, usize: int | None = None, fmt: bytes = b"tzip") -> bytes:
    c = zlib.compressobj(6, zlib.DEFLATED, -15)
    body = c.compress(payload) + c.flush()
    head = b"xof 0303" + fmt + b"0032"
    total = 16 + len(payload) if declared is None else declared
    return head + struct.pack("<I", total) + struct.pack("<HH", len(payload) if usize is None else usize, len(body) + 2) + b"CK" + body


def test_compressed_overrun_and_bombs():
    good = _mszip(b" Header { 1; 2; 3; }")
    assert x.read(good).objects[0].values == {"major": 1, "minor": 2, "flags": 3}
    assert "wrong size" in str(err(_mszip(b" Header { 1; 2; 3; }", usize=5, declared=16 + 5)))  # inflates past its declared size
    assert "wrong size" in str(err(_mszip(b" Header { 1; 2; 3; }", usize=30, declared=16 + 30)))  # inflates short
    assert "file ends inside chunk" in str(err(_mszip(b" Header { 1; 2; 3; }", declared=16 + 25)))
    assert "overruns" in str(err(_mszip(b" Header { 1; 2; 3; }", declared=16 + 10)))
    bomb = _mszip(b" " * 32768, declared=1 << 31)  # claims 2 GiB
    assert "too large" in str(err(bomb))
    # a real bomb: each 32 KiB chunk of zeros compresses to ~40 bytes; the declared size caps the work
    zeros = b"\0" * 32768
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    chunk = c.compress(zeros) + c.flush()
    n = 200
    data = b"xof 0303bzip0032" + struct.pack("<I", 16 + n * 32768) + (struct.pack("<HH", 32768, len(chunk) + 2) + b"CK" + chunk) * n
    assert len(data) < 20000
    with pytest.raises(XFileError, match="too large"):
        mszip.decompress(data, max_size=1 << 20)
    bad_sig = bytearray(good)
    bad_sig[24:26] = b"XX"
    assert "no 'CK' signature" in str(err(bytes(bad_sig)))
    corrupt = bytearray(good)
    corrupt[26:30] = b"\xff\xff\xff\xff"
    assert "MSZIP" in str(err(bytes(corrupt)))


def test_scene_level_errors_are_located():
    src = TXT + b"Frame F {\n Mesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,7;; }\n}"
    with pytest.raises(XFileError, match="face vertex index 7 out of range") as ei:
        scene_from_xfile(x.read(src))
    assert ei.value.line == 3  # the Mesh's line
    with pytest.raises(XFileError, match="unknown key type 9"):
        scene_from_xfile(x.read(TXT + b"AnimationSet { Animation { AnimationKey { 9; 1; 0; 1; 1;;; } } }"))
    with pytest.raises(XFileError, match="redefines the standard template Vector"):
        scene_from_xfile(x.read(TXT + b"template Vector { <3D82AB5E-62DA-11CF-AB39-0020AF71E433> FLOAT x; FLOAT y; }"))


def test_cli_prints_one_line_and_exits_2(tmp_path):
    bad = tmp_path / "bad.x"
    bad.write_bytes(TXT + b"Frame F { FrameTransformMatrix { 1,2; } }")
    for args in (["info", str(bad)], ["info", "--json", str(bad)], ["convert", str(bad), str(tmp_path / "o.x")]):
        r = subprocess.run([sys.executable, "-m", "kinema", *args], capture_output=True, text=True)
        assert r.returncode == 2, r.stderr
        assert r.stdout == "", r.stdout
        assert r.stderr.count("\n") == 1 and r.stderr.startswith(f"kinema {args[0]}: error: "), r.stderr
        col = len(b"Frame F { FrameTransformMatrix { ") + 1  # where the 2-value matrix starts, line 2
        assert f"bad.x:2:{col}:" in r.stderr and "16 values" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr


def test_memory_stays_bounded_for_huge_claims():
    # 1 MB of '{' is a million tokens at most; counts are checked before arrays are built
    import tracemalloc

    data = TXT + b"Mesh { 4000000000; " + b"1," * 100 + b"}"
    tracemalloc.start()
    try:
        e = err(data)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "claims" in str(e)
    assert peak < 16 * 2**20, f"parsing a {len(data)}-byte file peaked at {peak / 2**20:.0f} MiB"  # 4e9 vectors would be 96 GB


def test_regressions_found_by_fuzzing():
    # a MeshMaterialList claiming 2**32-1 materials must not create that many defaults
    src = TXT + b"Mesh { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;; MeshMaterialList { 4294967295; 1; 0;; } }"
    sc = scene_from_xfile(x.read(src))
    assert len(sc.meshes[0].materials) == 1 and "declares 4294967295 materials" in sc.extras["warnings"][0]
    # counts multiplying past 64 bits inside an array of structs
    tmpl = (TXT + b"template T { <11111111-1111-1111-1111-111111111111> DWORD n; array DWORD v[n][65536]; }\n"
            b"template U { <11111111-1111-1111-1111-111111111112> DWORD m; array T ts[m]; }\n")
    assert "claims more values" in str(err(tmpl + b"U { 1; 4294967295; 1; }"))
    # a binary name with a NUL byte reads, but cannot be written as text (it would not read back)
    xf = x.read(_bin(name("Frame"), struct.pack("<HI", 1, 3) + b"a\x00b", tok(10), tok(11)))
    assert xf.objects[0].name == "a\x00b"
    with pytest.raises(XFileError, match="cannot write object name"):
        x.write(xf)
    assert x.read(x.write(xf, format="bin")).objects[0].name == "a\x00b"


def test_unusable_texture_names_are_warnings():
    long_name = "x" * 5000 + ".bmp"
    for tex in (long_name, "a\x00b.bmp", "../" * 50 + "c.bmp"):
        src = TXT + b'Mesh { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;; MeshMaterialList { 1; 1; 0;; Material { 1;1;1;1;; 0; 0;0;0;; 0;0;0;; TextureFilename { "' + tex.encode() + b'"; } } } }'
        sc = scene_from_xfile(x.read(src))
        assert sc.meshes[0].materials[0].texture_path is None and "not found" in sc.extras["warnings"][0]


@pytest.mark.parametrize("lib", ["isal", "zlib"])
def test_mszip_both_inflate_backends(monkeypatch, lib):
    """ISA-L (the default) and zlib (the fallback) give the same bytes and the same errors, on a
    file of many chunks that each refer back into the previous one (compressed here with zlib)."""
    if lib == "zlib":
        monkeypatch.setattr(mszip, "_inflate_lib", zlib)
        monkeypatch.setattr(mszip, "_ERRORS", (zlib.error,))
    rng = np.random.default_rng(1)
    words = [b"%d.%06d;" % (int(v), int(v * 1e6) % 1000000) for v in rng.random(30000) * 100]
    payload = b" Header { 1; 2; 3; }\n" + b"".join(words)  # ~300 KB, 10 chunks of 32 KiB, back references
    data = mszip.compress(b"xof 0303tzip0032" + payload)
    out = mszip.decompress(data)
    assert out[16:] == payload and out[:16] == b"xof 0303tzip0032"
    assert "wrong size" in str(err(_mszip(b" Header { 1; 2; 3; }", usize=5, declared=16 + 5)))
    corrupt = bytearray(data)
    corrupt[30:34] = b"\xff\xff\xff\xff"
    with pytest.raises(XFileError, match="MSZIP: chunk 0"):
        mszip.decompress(bytes(corrupt))
