"""Compressed binary .X read on two cores (io/x/stream.py): the same objects, bytes and errors as
the one-core path (MSZIP inflate, then tokenise, then parse), on good and on damaged files."""

import struct

import numpy as np
import pytest

from kinema.errors import XFileError
from kinema.io import x
from kinema.io.x import binary, inflate, mszip, stream
from kinema.io.x.binary import tokenize_binary
from kinema.io.x.values import values_equal


def _mesh_text(nv: int, seed: int = 0) -> bytes:
    """A frame with a mesh (positions, faces, normals, uvs, materials) and an animation, as text."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(nv, 3)).astype(np.float32)
    uv = rng.random((nv, 2)).astype(np.float32)
    nf = nv - 2
    faces = [f"3;{i},{i + 1},{i + 2};" if i % 3 else f"4;{i},{i + 1},{i + 2},{min(i + 3, nv - 1)};" for i in range(nf)]
    vec = lambda a: ",\n".join(";".join(f"{c:.6f}" for c in r) + ";" for r in a) + ";"  # noqa: E731
    keys = ",\n".join(f"{k * 10};4;{1.0 - 0.01 * k:.6f},0.0,{0.01 * k:.6f},0.0;;" for k in range(50)) + ";"
    return (
        "xof 0303txt 0032\n"
        "Frame Root {\n FrameTransformMatrix { 1.0,0.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,0.0,1.0,0.0,0.5,0.25,0.0,1.0;; }\n"
        f" Mesh M {{\n  {nv};\n{vec(v)}\n  {nf};\n" + ",\n".join(faces) + ";\n"
        f"  MeshNormals {{ {nv};\n{vec(v)}\n  {nf};\n" + ",\n".join(faces) + "; }\n"
        f"  MeshTextureCoords {{ {nv};\n{vec(uv)} }}\n"
        f"  MeshMaterialList {{ 2; {nf}; " + ",".join(str(i % 2) for i in range(nf)) + ";\n"
        "   Material Red { 1.0;0.0;0.0;1.0;; 8.0; 1.0;1.0;1.0;; 0.0;0.0;0.0;; TextureFilename { \"red.png\"; } }\n"
        "   Material Blue { 0.0;0.0;1.0;1.0;; 8.0; 1.0;1.0;1.0;; 0.0;0.0;0.0;; } }\n"
        " }\n Frame Child { }\n}\n"
        f"AnimationSet Walk {{ Animation {{ {{Child}} AnimationKey {{ 0; 50;\n{keys} }} }} }}\n"
    ).encode()


@pytest.fixture(scope="module")
def bzip() -> bytes:
    data = x.write(x.read(_mesh_text(6000)), format="bzip")
    assert data[8:12] == b"bzip" and len(data) > 4 * mszip.CHUNK  # several chunks, a list across chunks
    return data


def _one_core(monkeypatch, data: bytes):
    with monkeypatch.context() as m:
        m.setattr(stream, "start", lambda *a, **k: None)
        try:
            return x.read(data)
        except XFileError as e:
            return e


def _streamed(monkeypatch, data: bytes):
    """read() with every compressed binary file streamed; also the Stream it used."""
    used = []
    real = stream.start

    def spy(*a, **k):
        st = real(*a, **k)
        used.append(st)
        return st

    with monkeypatch.context() as m:
        m.setattr(stream, "MIN_COMPRESSED", 0)
        m.setattr(stream.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)  # (also where the run is pinned to one CPU)
        m.setenv("KINEMA_X_STREAM", "1")  # (also when the machine is busy)
        m.setattr(stream, "start", spy)
        try:
            out = x.read(data)
        except XFileError as e:
            out = e
    return out, used


def _same_objects(a, b) -> None:
    assert (a.template.name, a.name, a.offset, a.instance_guid) == (b.template.name, b.name, b.offset, b.instance_guid)
    assert a.values.keys() == b.values.keys()
    for k in a.values:
        va, vb = a.values[k], b.values[k]
        assert values_equal(va, vb), k
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.flags.writeable == vb.flags.writeable
    assert len(a.children) == len(b.children)
    for c, d in zip(a.children, b.children):
        if hasattr(c, "values"):
            _same_objects(c, d)
        else:
            assert (c.name, c.target.name if c.target else None) == (d.name, d.target.name if d.target else None)


@pytest.mark.parametrize("inflater", ["isal", "zlib"])
def test_streamed_read_equals_one_core(bzip, monkeypatch, inflater):
    assert inflate._inflater() is not None  # python-isal is a dependency: its ISA-L passes the layout self-test
    if inflater == "zlib":
        monkeypatch.setattr(inflate, "_inflater", lambda: None)
    ref = _one_core(monkeypatch, bzip)
    got, used = _streamed(monkeypatch, bzip)
    assert len(used) == 1 and used[0] is not None and used[0].final is not None and not used[0].failed  # really streamed
    assert used[0].mode == (1 if inflater == "isal" else 0)
    assert type(got.data) is bytes and got.data == ref.data == mszip.decompress(bzip)
    assert got.warnings == ref.warnings and got.declared_templates == ref.declared_templates
    assert len(got.objects) == len(ref.objects)
    for a, b in zip(got.objects, ref.objects):
        _same_objects(a, b)
    # and the values are the text file's (the mesh went txt -> bzip -> streamed parse)
    txt = x.read(_mesh_text(6000))
    assert np.array_equal(got.objects[0].objects("Mesh")[0]["vertices"].numeric(), txt.objects[0].objects("Mesh")[0]["vertices"].numeric())


def test_incremental_scan_equals_one_shot(bzip):
    """binary._scan resumed at arbitrary byte limits (inside lists, names, GUIDs) makes the tokens of one scan."""
    data = mszip.decompress(bzip)
    ref = tokenize_binary(data, 32)
    buf = np.frombuffer(data, np.uint8)
    cap = (len(data) - 16) // 2 + 2
    kind, sep, num = np.empty(cap, np.uint8), np.empty(cap, np.uint8), np.empty(cap, np.float64)
    start, length = np.zeros(cap, np.int64), np.zeros(cap, np.int32)
    runs = np.empty(((len(data) - 16) // 6 + 1, 4), np.int64)
    views = [binary._view(data, k, "<u4") for k in range(4)] + [binary._view(data, k, "<f4") for k in range(4)] + [binary._view(data, k, "<f8") for k in range(8)]
    lst = np.zeros(2, np.int64)
    rng = np.random.default_rng(1)
    nt = nr = 0
    i = 16
    limit = 16
    while limit < len(data):
        limit = min(len(data), limit + int(rng.integers(1, 3000)))
        nt, nr, i, err, _ = binary._scan(buf, i, limit, len(data), 4, kind, sep, num, runs, start, length, nt, nr, lst, *views)
        assert err == 0
    assert nt == len(ref) and nr == len(ref.runs) and lst[0] == 0
    for a, b in ((kind, ref.kind), (sep, ref.sep), (num, ref.num)):
        assert np.array_equal(a[:nt], b)
    assert np.array_equal(runs[:nr], ref.runs)
    placed = ~_list_elements(ref)  # (a list element's start/length is never written: runs place it)
    assert placed.sum() > 20 and (~placed).sum() > 10000
    assert np.array_equal(start[:nt][placed], ref.start[placed]) and np.array_equal(length[:nt][placed], ref.length[placed])


def _list_elements(tk) -> np.ndarray:
    """Which tokens are elements of a binary integer/float list (from ``runs``)."""
    inside = np.zeros(len(tk) + 1, np.int64)
    np.add.at(inside, tk.runs[:, 0], 1)
    np.add.at(inside, tk.runs[:, 0] + tk.runs[:, 1], -1)
    return np.cumsum(inside[:-1]) > 0


def test_list_elements_located_through_runs(bzip):
    """Every token's place, text and error location come from ``runs`` for list elements: the same
    with their (unwritten) start/length overwritten by garbage as with the true offsets there."""
    data = mszip.decompress(bzip)
    tk = tokenize_binary(data, 32)
    inside = _list_elements(tk)
    ts = np.flatnonzero(inside)[:: max(1, int(inside.sum()) // 3000)]
    truth = np.empty(len(tk), np.int64)
    for first, n, off, size in tk.runs.tolist():
        truth[first : first + n] = off + np.arange(n) * size
    tk.start[inside] = -(1 << 40)
    tk.length[inside] = -7
    for t in ts.tolist():
        assert tk.token_start(t) == truth[t] and tk.token_length(t) == tk.runs[np.searchsorted(tk.runs[:, 0], t, "right") - 1, 3]
        assert tk.offset(t) == truth[t] and tk.raw(t) == data[truth[t] : truth[t] + tk.token_length(t)]
        assert str(tk.error("x", t)) == str(tk.error("x", offset=int(truth[t]), found=tk.show(t)))
    assert x.read(bzip).objects[0].name == "Root"  # (and a read of the file is unchanged: below)


def _chunks(data: bytes) -> list[int]:
    """Byte offsets of the MSZIP chunk headers."""
    pos, out = 20, []
    while pos + 6 <= len(data):
        out.append(pos)
        pos += 4 + struct.unpack_from("<H", data, pos + 2)[0]
    return out


def _damaged(bzip: bytes) -> dict[str, bytes]:
    ch = _chunks(bzip)
    mid = ch[len(ch) // 2]
    flip = bytearray(bzip)
    for k in range(8):
        flip[mid + 40 + k] ^= 0xA5
    sig = bytearray(bzip)
    sig[ch[-1] + 4 : ch[-1] + 6] = b"XX"
    # a bad binary token code in the last chunk: recompress the payload with an unknown code in it
    plain = bytearray(mszip.decompress(bzip))
    last = int(tokenize_binary(bytes(plain), 32).start[-1])  # the final '}' (punctuation: start is the code's offset)
    plain[last : last + 2] = struct.pack("<H", 99)
    return {
        "truncated mid-file": bzip[: mid + 100],
        "corrupt deflate data": bytes(flip),
        "bad chunk signature": bytes(sig),
        "unknown token code": mszip.compress(bytes(plain)),
        "declared size too large": bzip[:16] + struct.pack("<I", struct.unpack_from("<I", bzip, 16)[0] + 5) + bzip[20:],
    }


@pytest.mark.parametrize("inflater", ["isal", "zlib"])
@pytest.mark.parametrize("damage", ["truncated mid-file", "corrupt deflate data", "bad chunk signature", "unknown token code", "declared size too large"])
def test_damaged_file_same_error(bzip, monkeypatch, damage, inflater):
    if inflater == "zlib":
        monkeypatch.setattr(inflate, "_inflater", lambda: None)
    bad = _damaged(bzip)[damage]
    ref = _one_core(monkeypatch, bad)
    got, used = _streamed(monkeypatch, bad)
    assert isinstance(ref, XFileError), damage  # the damage is an error for the one-core reader ...
    assert isinstance(got, XFileError) and str(got) == str(ref)  # ... and the same one when streamed
    assert len(used) == 1 and used[0] is not None and used[0].failed  # (the producer stopped and said so)


def test_one_core_switches(bzip, monkeypatch):
    """KINEMA_X_STREAM=0, a process allowed one CPU, or no idle CPU: no thread; forced: one."""
    monkeypatch.setattr(stream, "MIN_COMPRESSED", 0)
    monkeypatch.setattr(stream.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert stream.start(bzip, 32) is None
    monkeypatch.setattr(stream.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setenv("KINEMA_X_STREAM", "0")
    assert stream.start(bzip, 32) is None
    monkeypatch.delenv("KINEMA_X_STREAM")
    monkeypatch.setattr(stream, "_cpu_idle", lambda ncpu: False)  # auto, every CPU busy: one core
    assert stream.start(bzip, 32) is None
    monkeypatch.setenv("KINEMA_X_STREAM", "1")  # forced
    st = stream.start(bzip, 32)
    assert st is not None and st.wait(1 << 62) == (len(tokenize_binary(mszip.decompress(bzip), 32)), st.final[1])


def test_streamed_64bit_floats(monkeypatch):
    """A bzip file with 64-bit floats (the scan's 8-byte list elements, at every alignment)."""
    data = x.write(x.read(_mesh_text(3000, seed=3)), format="bzip", float_size=64)
    ref = _one_core(monkeypatch, data)
    got, used = _streamed(monkeypatch, data)
    assert used[0] is not None and used[0].final is not None and not used[0].failed
    assert got.float_size == 64 and got.data == ref.data
    for a, b in zip(got.objects, ref.objects):
        _same_objects(a, b)
    assert got.objects[0].objects("Mesh")[0]["vertices"].numeric().dtype == np.float64


def test_cpu_idle_reads_the_running_count(monkeypatch):
    """/proc/loadavg's fourth field: runnable tasks (this one included) / all tasks."""
    import io

    for text, ncpu, idle in ((b"3.1 2.0 1.0 1/151 999\n", 2, True), (b"0.1 0.1 0.1 2/151 999\n", 2, False), (b"0 0 0 3/90 1\n", 4, True)):
        monkeypatch.setattr(stream, "open", lambda *a, _t=text, **k: io.BytesIO(_t), raising=False)
        assert stream._cpu_idle(ncpu) is idle
    monkeypatch.setattr(stream, "open", lambda *a, **k: io.BytesIO(b"garbage"), raising=False)
    assert stream._cpu_idle(2) is True  # unreadable: assume idle
