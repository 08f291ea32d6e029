"""Mutation fuzz of every reader but .X: MilkShape .ms3d, Quake 2 .md2, glTF (.glb, .gltf), LISET
.lwv, ConvLWV .ipa remap tables, sound files (the WAVE decoding lip sync uses), Rhubarb JSON and
video textures (:class:`kinema.render.videodecode.VideoDecoder`).

The same engine as the .X fuzz (:func:`tests.fuzz.mutate.mutate`: byte flips, inserted and deleted
runs, truncation, duplicated slices, 4-byte counts) plus ``value`` (an edge integer or float32 --
0, 0xFFFF, 2^31, NaN, inf, FLT_MAX ... -- over 1, 2 or 4 aligned bytes: counts, offsets and floats
of these binary formats) and, for glTF, mutations of the JSON document itself (``jset`` a value to an
edge value, ``jswap`` it for another value of the same document, ``jdel`` a key), after which a
.glb is repacked with consistent chunk lengths, so the mutations reach the accessors and indices
rather than only the JSON parser.

Seeds (:func:`seeds`) are real files from ../shared (the corpus's .ms3d and .md2, the CD's .lwv
and Phoneme.ipa) cut down where they are large (an .lwv keeps its marks, not its whole audio), and
small files made at run time with kinema's own writers (glTF exports of corpus and CD models, a
hand-built two-frame .md2, a WAVE written by :func:`kinema.audio.write_wav`, Rhubarb JSON mouth
cues written by :meth:`kinema.io.rhubarb.MouthCues.to_json`, six-frame videos encoded with PyAV).

The property (:func:`check`): loading a mutated file -- through ``kinema.load`` and the reader's
own entry point -- raises nothing but :class:`~kinema.errors.InputError` (which names the file),
or gives a scene whose data is finite and whose indices are in range (:func:`validate_scene`);
an .lwv that reads converts to a PhonemeSequence that writes and reads back equal; a sound that
decodes has finite samples.
"""

from __future__ import annotations

import json
import math
import struct
import tempfile
from pathlib import Path

import numpy as np

from kinema.errors import InputError
from tests.fuzz.mutate import TOKENS, mutate

#: mutation ops of the binary formats (mutate.py's, plus ``value``); glTF adds the JSON ops
OPS = ("flip", "insert", "token", "delete", "truncate", "duplicate", "count", "value", "value")
JSON_OPS = ("jset", "jset", "jswap", "jdel")
GLTF_OPS = OPS + JSON_OPS  # glTF and Rhubarb JSON

BINARY_TOKENS = [b"\x00", b"\xff", b"\x00" * 4, b"\xff" * 4, b"\x00\x00\xc0\x7f", b"\x00\x00\x80\x7f", b"\xff\xff\x7f\x7f",
                 b"\x00" * 32, b"\xff" * 32, b"LIST", b"WPMK", b"PMRK", b"WMRK", b"LCID", b"data", b"fmt ", b"0x", b"+"]

#: values ``jset`` writes into a glTF document
JSON_VALUES = [-1, 0, 1, 2, 3, 4, 7, 2**31, 2**53, 1e308, -1e308, 0.5, -0.0, float("nan"), float("inf"), "", "x", None, True,
               [], {}, [0], [0, 0, 0], [1e308] * 4, "data:,", "data:application/octet-stream;base64,@@@", "../../../etc/passwd",
               "/etc/passwd", "SCALAR", "VEC3", "MAT4", 5126, 5125, 5123, 5121, 5120, 5122, 5124, 1e-45, "CUBICSPLINE", "STEP",
               "weights", "rotation", "translation", "scale", {"count": 1, "indices": {"bufferView": 0, "componentType": 5125},
                                                               "values": {"bufferView": 0}}]

SHARED_SEEDS = {
    "ms3d": ["corpus/ms3d/h3dview/bones.ms3d", "corpus/ms3d/assimp/twospheres_withmats.ms3d", "corpus/ms3d/h3dview/human.ms3d"],
    "md2": ["corpus/md2/irrlicht/gun.md2", "corpus/md2/assimp/malformed_zero_numvertices.md2"],
    "lwv": ["book/cd/Chap11/Data/speech1.lwv", "book/cd/Chap11/Data/speech2.lwv"],
    "ipa": ["book/cd/Chap11/Data/Phoneme.ipa"],
}
#: models exported to glTF as seeds (skin + animation, two materials, a CD mesh)
GLTF_SOURCES = ["corpus/ms3d/h3dview/bones.ms3d", "corpus/ms3d/assimp/twospheres_withmats.ms3d", "book/cd/Chap08/Data/Dolphin1.x"]
SUFFIX = {"ms3d": ".ms3d", "md2": ".md2", "glb": ".glb", "gltf": ".gltf", "lwv": ".lwv", "ipa": ".ipa", "wav": ".wav", "rhubarb": ".json", "video": ".mp4"}
KEEP = {"ms3d": 10, "md2": 4, "glb": 4, "gltf": 0, "lwv": 4, "ipa": 0, "wav": 4, "rhubarb": 0, "video": 0}
FORMATS = tuple(SUFFIX)


# -- hand-built seeds --------------------------------------------------------------------------


def build_md2(frames=(("stand01", 0.0), ("stand02", 1.0)), skin: str = "skin.pcx") -> bytes:
    """A tetrahedron .md2 with one frame per ``(name, offset)``: 4 vertices, 4 texture coordinates,
    4 triangles, one skin (struct, independent of kinema's reader)."""
    nv, nst, nt, nf = 4, 4, 4, len(frames)
    fs = 40 + 4 * nv
    ofs_skins = 68
    ofs_st = ofs_skins + 64
    ofs_tris = ofs_st + 4 * nst
    ofs_frames = ofs_tris + 12 * nt
    ofs_end = ofs_frames + fs * nf
    head = struct.pack("<4s16i", b"IDP2", 8, 64, 64, fs, 1, nv, nst, nt, 0, nf, ofs_skins, ofs_st, ofs_tris, ofs_frames, ofs_end, ofs_end)
    body = skin.encode().ljust(64, b"\0")
    body += struct.pack("<8h", 0, 0, 63, 0, 0, 63, 63, 63)
    for tri in ((0, 1, 2), (0, 3, 1), (1, 3, 2), (2, 3, 0)):
        body += struct.pack("<6H", *tri, *tri)
    for name, off in frames:
        body += struct.pack("<6f", 0.1, 0.1, 0.1, off, 0.0, 0.0) + name.encode().ljust(16, b"\0")
        for v in ((0, 0, 0), (255, 0, 0), (0, 255, 0), (0, 0, 255)):
            body += bytes(v) + b"\x00"
    return head + body


def chunk(cid: bytes, body: bytes) -> bytes:
    return cid + struct.pack("<I", len(body)) + body + (b"\0" if len(body) & 1 else b"")


def build_lwv(samples: bytes = bytes(64), words=((0, 32, "hi"),), phonemes=((0, 16, "0x0068"), (16, 32, "0x0069")),
              rate: int = 16000, lcid: int | None = 0x409, riff_size: int | None = None) -> bytes:
    """A LISET .lwv by hand: RIFF WAVE (16-bit mono PCM) + ``LIST 'WPMK'`` after the form."""
    fmt = struct.pack("<HHIIHH", 1, 1, rate, 2 * rate, 2, 16)
    form = b"WAVE" + chunk(b"fmt ", fmt) + chunk(b"data", samples)
    riff = b"RIFF" + struct.pack("<I", len(form) if riff_size is None else riff_size) + form

    def marks(kind: bytes, ms) -> bytes:
        out = kind
        for s, e, label in ms:
            lb = label.encode("latin-1") + b"\0"
            out += struct.pack("<QQI", s, e, len(lb)) + lb
        return chunk(b"LIST", out)

    lists = (chunk(b"LIST", b"LCID" + struct.pack("<I", lcid)) if lcid is not None else b"") + marks(b"WMRK", words) + marks(b"PMRK", phonemes)
    return riff + chunk(b"LIST", b"WPMK" + lists)


def compact_lwv(data: bytes, keep_samples: int = 128) -> bytes:
    """A real .lwv with its audio cut to ``keep_samples`` bytes and its marks (labels, order and
    relative places kept) scaled into it, so the mutations land on the structure, not on samples."""
    from kinema.io.lwv import parse_lwv

    lwv = parse_lwv(data)
    total = max(2 * len(lwv.samples), 1)

    def scaled(m):  # type: ignore[no-untyped-def]
        return [(int(s) * keep_samples // total, int(e) * keep_samples // total, lbl) for s, e, lbl in zip(m.start, m.end, m.labels)]

    return build_lwv(lwv.samples.astype("<i2").tobytes()[:keep_samples], scaled(lwv.words), scaled(lwv.phonemes), lwv.sample_rate, lwv.lcid)


def _gltf_seeds(shared: Path, work: Path) -> dict[str, list[bytes]]:
    """.glb and .gltf (buffers as data URIs) exports of corpus and CD models and of the hand-built .md2."""
    import pygltflib

    import kinema
    from kinema.scene.to_gltf import save_gltf

    scenes = []
    for rel in GLTF_SOURCES:
        if (shared / rel).exists():
            scenes.append(kinema.load(shared / rel))
    md2 = work / "seed_tetra.md2"
    md2.write_bytes(build_md2())
    scenes.append(kinema.load(md2))  # morph targets and a morph animation
    out: dict[str, list[bytes]] = {"glb": [], "gltf": []}
    for i, sc in enumerate(scenes):
        glb = work / f"seed{i}.glb"
        save_gltf(sc, glb, force=True)
        out["glb"].append(glb.read_bytes())
        g = pygltflib.GLTF2().load(str(glb))
        g.convert_buffers(pygltflib.BufferFormat.DATAURI)
        out["gltf"].append(g.gltf_to_json().encode())
    return out


def seeds(shared: Path, fmt: str, work: Path | None = None) -> list[bytes]:
    """The seed inputs of ``fmt`` (real files from ``shared`` where present, plus generated ones)."""
    work = Path(work or tempfile.mkdtemp(prefix="kinema-fuzz-seeds-"))
    work.mkdir(parents=True, exist_ok=True)
    real = [(shared / rel).read_bytes() for rel in SHARED_SEEDS.get(fmt, []) if (shared / rel).exists()]
    if fmt == "ms3d":
        return real
    if fmt == "md2":
        return real + [build_md2(), build_md2(frames=(("run1", 0.0), ("run2", 0.5), ("jump", 1.0)))]
    if fmt == "lwv":
        return [compact_lwv(d) for d in real] + [build_lwv()]
    if fmt == "ipa":
        from kinema.io.lwv import RemapTable

        out = real[:]
        out += [RemapTable(np.frombuffer(d, "<u4").astype(np.uint32)).to_json().encode() for d in real]
        out += [b'{"0x025b": 10, "0x0259": 3}']
        return out
    if fmt == "wav":
        from kinema.audio import tone, write_wav

        p = work / "seed.wav"
        write_wav(p, tone(440.0, 0.02, 8000, 1))
        q = work / "seed2.wav"
        write_wav(q, tone(220.0, 0.01, 16000, 2))
        return [p.read_bytes(), q.read_bytes()] + [compact_lwv(d, 256) for d in real_lwv(shared)]
    if fmt in ("glb", "gltf"):
        return _gltf_seeds(shared, work)[fmt]
    if fmt == "video":
        return [make_video(codec, container) for codec, container in (("mpeg4", "mp4"), ("libx264", "mp4"), ("libvpx", "webm"))]
    if fmt == "rhubarb":
        from kinema.io.rhubarb import from_keys

        cues = from_keys(np.array([0, 120, 300, 480]), np.array([120, 300, 480, 700]), np.array([8, 0, 3, 8]), "speech.wav")
        return [cues.to_json().encode(), json.dumps(json.loads(cues.to_json())).encode()]
    raise ValueError(f"unknown fuzz format {fmt!r}")


def make_video(codec: str = "mpeg4", container: str = "mp4", frames: int = 6, size: int = 16) -> bytes:
    """A tiny video (``frames`` grey levels, ``size`` pixels square, 10 fps) encoded with PyAV."""
    import io

    import av

    buf = io.BytesIO()
    with av.open(buf, "w", format=container) as out:
        st = out.add_stream(codec, rate=10)
        st.width = st.height = size
        st.pix_fmt = "yuv420p"
        for i in range(frames):
            for packet in st.encode(av.VideoFrame.from_ndarray(np.full((size, size, 3), 40 * i, np.uint8), format="rgb24")):
                out.mux(packet)
        for packet in st.encode():
            out.mux(packet)
    return buf.getvalue()


def real_lwv(shared: Path) -> list[bytes]:
    return [(shared / rel).read_bytes() for rel in SHARED_SEEDS["lwv"] if (shared / rel).exists()]


# -- mutations ---------------------------------------------------------------------------------


def _json_slots(doc) -> list[tuple[object, object]]:  # type: ignore[no-untyped-def]
    """Every (container, key) of a JSON tree, depth-first."""
    out: list[tuple[object, object]] = []
    stack = [doc]
    while stack:
        c = stack.pop()
        items = c.items() if isinstance(c, dict) else enumerate(c) if isinstance(c, list) else ()
        for k, v in items:
            out.append((c, k))
            if isinstance(v, (dict, list)):
                stack.append(v)
    return out


def _mutate_json(doc, op: str, where: float, payload: bytes):  # type: ignore[no-untyped-def]
    slots = _json_slots(doc)
    if not slots:
        return doc
    c, k = slots[min(int(where * len(slots)), len(slots) - 1)]
    b = payload[0] if payload else 0
    if op == "jset":
        c[k] = json.loads(json.dumps(JSON_VALUES[b % len(JSON_VALUES)]))  # type: ignore[index]
    elif op == "jswap":
        oc, ok = slots[(b * 7919 + (payload[1] if len(payload) > 1 else 0)) % len(slots)]
        c[k] = json.loads(json.dumps(oc[ok]))  # type: ignore[index]
    elif op == "jdel":
        del c[k]  # type: ignore[attr-defined]
    return doc


def _glb_split(data: bytes) -> tuple[object, bytes] | None:
    if len(data) < 20 or data[:4] != b"glTF":
        return None
    (jlen,) = struct.unpack_from("<I", data, 12)
    try:
        doc = json.loads(data[20 : 20 + jlen])
    except ValueError:
        return None
    rest = data[20 + jlen :]
    blob = b""
    if len(rest) >= 8:
        (blen,) = struct.unpack_from("<I", rest, 0)
        blob = rest[8 : 8 + blen]
    return doc, blob


def _glb_join(doc, blob: bytes) -> bytes:  # type: ignore[no-untyped-def]
    j = json.dumps(doc).encode()
    j += b" " * (-len(j) % 4)
    out = struct.pack("<I4s", len(j), b"JSON") + j
    if blob:
        blob += b"\0" * (-len(blob) % 4)
        out += struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return b"glTF" + struct.pack("<II", 2, 12 + len(out)) + out


def mutate_format(fmt: str, data: bytes, mutations: list[tuple[str, float, bytes]]) -> bytes:
    """``data`` (a seed of ``fmt``) with ``mutations`` applied in order."""
    tokens = TOKENS + BINARY_TOKENS
    for m in mutations:
        if m[0] in JSON_OPS:
            if fmt in ("gltf", "rhubarb"):
                try:
                    doc = json.loads(data)
                except ValueError:
                    continue
                data = json.dumps(_mutate_json(doc, *m)).encode()
            elif fmt == "glb":
                split = _glb_split(data)
                if split is not None:
                    data = _glb_join(_mutate_json(split[0], *m), split[1])
        else:
            data = mutate(data, [m], keep=KEEP[fmt], tokens=tokens)
    return data


# -- the property --------------------------------------------------------------------------------


def _finite(a, what: str) -> None:  # type: ignore[no-untyped-def]
    if a is None:
        return
    arr = np.asarray(a, dtype=np.float64)
    if arr.size and not np.all(np.isfinite(arr)):
        raise AssertionError(f"silent garbage: {what} has non-finite values")


def _in_range(a, lo: int, hi: int, what: str) -> None:  # type: ignore[no-untyped-def]
    arr = np.asarray(a)
    if arr.size and (int(arr.min()) < lo or int(arr.max()) >= hi):
        raise AssertionError(f"silent garbage: {what} outside {lo}..{hi - 1} ({int(arr.min())}..{int(arr.max())})")


def validate_scene(scene) -> None:  # type: ignore[no-untyped-def]
    """Finite data and in-range indices everywhere a renderer or animator will look."""
    f = scene.frames
    n = len(f)
    _finite(f.local, "frame transforms")
    for i, p in enumerate(np.asarray(f.parents).tolist()):
        if not -1 <= p < i:
            raise AssertionError(f"silent garbage: frame {i} has parent {p}")
    for m in scene.meshes:
        nv = m.n_vertices
        _finite(m.positions, f"mesh {m.name!r} positions")
        _finite(m.normals, f"mesh {m.name!r} normals")
        _finite(m.uvs, f"mesh {m.name!r} uvs")
        _finite(m.colors, f"mesh {m.name!r} colours")
        _finite(m.morph_deltas, f"mesh {m.name!r} morph deltas")
        _finite(m.morph_normal_deltas, f"mesh {m.name!r} morph normal deltas")
        _in_range(m.face_indices, 0, nv, f"mesh {m.name!r} face indices")
        if m.materials:
            _in_range(m.face_materials, 0, len(m.materials), f"mesh {m.name!r} face materials")
        for k, mat in enumerate(m.materials):
            for attr in ("diffuse", "specular", "emissive", "power"):
                _finite(getattr(mat, attr, None), f"mesh {m.name!r} material {k} {attr}")
        if m.frame is not None and not 0 <= m.frame < n:
            raise AssertionError(f"silent garbage: mesh {m.name!r} on frame {m.frame} of {n}")
        tri = m.triangles
        _in_range(tri, 0, max(nv, 1), f"mesh {m.name!r} triangles")
        if m.skin is not None:
            sk = m.skin
            _in_range(sk.vertex, 0, max(nv, 1), f"mesh {m.name!r} skin vertices")
            _in_range(sk.bone, 0, max(sk.n_bones, 1), f"mesh {m.name!r} skin bones")
            _finite(sk.weight, f"mesh {m.name!r} skin weights")
            _finite(sk.offsets, f"mesh {m.name!r} bone offsets")
            sk.packed(nv)
        if nv:
            m.render_arrays()
    for s in scene.animation_sets:
        for a in s.animations:
            for ch, tr in a.tracks().items():
                _finite(tr.times, f"animation {a.target!r} {ch} key times")
                _finite(tr.values, f"animation {a.target!r} {ch} key values")
    for ms in scene.morph_sets:
        if not 0 <= ms.mesh < len(scene.meshes):
            raise AssertionError(f"silent garbage: morph set {ms.name!r} on mesh {ms.mesh}")
        _finite(ms.times, f"morph set {ms.name!r} key times")
        _in_range(ms.targets, -1, max(scene.meshes[ms.mesh].n_morph_targets, 0), f"morph set {ms.name!r} targets")
    lo, hi = scene.bounds()
    _finite([lo, hi], "scene bounds")


def _clear(err: InputError, path: Path) -> None:
    """A documented error names the file it is about."""
    if err.path is None or Path(err.path).name != path.name:
        raise AssertionError(f"error does not name the file: {err!r}")


def check(fmt: str, data: bytes, work: Path) -> str:
    """Apply the property to one input of ``fmt``; returns "rejected" or "read"; raises on a bug."""
    path = work / f"fuzz{SUFFIX[fmt]}"
    path.write_bytes(data)
    try:
        if fmt in ("ms3d", "md2", "glb", "gltf"):
            return _check_model(fmt, data, path)
        if fmt == "lwv":
            return _check_lwv(data, path)
        if fmt == "ipa":
            from kinema.io.lwv import read_ipa

            tab = read_ipa(path)
            _in_range(tab.table, 0, 2**32, "remap table")
            tab([0, 0x25B, 5000])
            return "read"
        if fmt == "wav":
            from kinema.audio import load_sound

            snd = load_sound(path, channels=1)
            _finite(snd.samples, "decoded samples")
            if snd.rate <= 0 or snd.samples.ndim != 2 or snd.samples.shape[1] != 1:
                raise AssertionError(f"silent garbage: sound of rate {snd.rate}, shape {snd.samples.shape}")
            return "read"
        if fmt == "video":
            return _check_video(path)
        if fmt == "rhubarb":
            from kinema.io.rhubarb import read_rhubarb_json

            cues = read_rhubarb_json(path)
            _finite([cues.start, cues.end], "cue times")
            if len(cues) and (np.any(cues.end < cues.start) or np.any(np.diff(cues.start) < 0)):
                raise AssertionError("silent garbage: cues end before they start or go back in time")
            cues.shape_at(np.array([0.0, 0.5, 10.0]))
            cues.to_tsv()
            return "read"
    except InputError as e:
        _clear(e, path)
        return "rejected"
    raise ValueError(f"unknown fuzz format {fmt!r}")


def _check_model(fmt: str, data: bytes, path: Path) -> str:
    import kinema

    if fmt == "ms3d":
        from kinema.io.ms3d import parse_ms3d

        try:
            parse_ms3d(data, path)
        except InputError as e:
            _clear(e, path)
    elif fmt == "md2":
        from kinema.io.md2 import parse_md2

        try:
            parse_md2(data, path)
        except InputError as e:
            _clear(e, path)
    scene = kinema.load(path)
    validate_scene(scene)
    if fmt in ("glb", "gltf"):
        for w in scene.extras.get("warnings", []):
            str(w)
    return "read"


def _check_lwv(data: bytes, path: Path) -> str:
    from kinema.io.lwv import RemapTable, lwv_to_sequence, parse_lwv, read_lwv
    from kinema.io.phonemes import read_sequence, write_convlwv

    try:
        parse_lwv(data, path)
    except InputError as e:
        _clear(e, path)
    lwv = read_lwv(path)
    if not (lwv.sample_rate > 0 and lwv.avg_bytes_per_sec > 0 and lwv.channels > 0):
        raise AssertionError("silent garbage: a zero rate or channel count")
    lwv.transcript()
    for table in (RemapTable.identity(), RemapTable.cleared()):
        seq = lwv_to_sequence(lwv, table)
        back = read_sequence(write_convlwv(seq))
        if not seq.equals(back):
            raise AssertionError("PhonemeSequence of a fuzzed .lwv changed when written and read back")
    if not math.isfinite(lwv.duration):
        raise AssertionError("silent garbage: non-finite duration")
    return "read"


def _check_video(path: Path) -> str:
    """A video texture's decoder: opens (or InputError), every frame asked for has the declared
    size, damage is reported in ``error``, and nothing escapes its decoding thread."""
    import threading

    from kinema.render.videodecode import VideoDecoder

    escaped: list[BaseException] = []
    old = threading.excepthook
    threading.excepthook = lambda a: escaped.append(a.exc_value)  # type: ignore[assignment]
    try:
        try:
            dec = VideoDecoder(path, loop=False, ahead=2)
        except InputError:
            if escaped:
                raise AssertionError(f"exception escaped the decoding thread: {escaped[0]!r}") from escaped[0]
            raise
        try:
            info = dec.info
            if not (info.width > 0 and info.height > 0 and info.frames >= 1 and math.isfinite(info.fps) and info.fps > 0):
                raise AssertionError(f"silent garbage: video info {info}")
            for k in range(min(dec.frames, 12)):
                fr = dec.get(k, wait=True, timeout=2.0)
                if fr is not None and fr.format == "rgba" and fr.image.shape != (info.height, info.width, 4):
                    raise AssertionError(f"frame {k} is {fr.image.shape}, the video says {info.width}x{info.height}")
        finally:
            dec.close()
        if escaped:
            raise AssertionError(f"exception escaped the decoding thread: {escaped[0]!r}") from escaped[0]
    finally:
        threading.excepthook = old
    return "read"
