"""MD2 import (spec ch04-06 §3.3-3.4, T17; ch08-11 §4.19): corpus vs manifest, bad headers, convert round trip."""

from __future__ import annotations

import re
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import kinema
from kinema.errors import FormatError
from kinema.io.md2 import parse_md2, read_md2
from kinema.morph import MorphAnimator
from kinema.scene.from_md2 import group_frames, md2_axes, scene_from_md2
from conftest import need_assimp, shared_path


def _manifest() -> list[tuple[Path, dict]]:
    root = shared_path("corpus", "md2")
    rows = []
    for line in (root / "MANIFEST.md").read_text().splitlines():
        m = re.match(r"\|\s*`([^`]+\.md2)`\s*\|", line)
        if not m:
            continue
        cells = [c.strip() for c in line.split("|")]
        feat = next(c for c in cells if c.startswith("md2 v8") is False and "frames=" in c)
        counts = dict((k, int(v)) for k, v in re.findall(r"(frames|verts|tris|st)=(\d+)", feat))
        anims = re.findall(r"(\w+)\((\d+)\)", feat.split("anims:", 1)[1]) if "anims:" in feat else []
        rows.append((root / m.group(1), {**counts, "anims": [(a, int(n)) for a, n in anims], "negative": "NEGATIVE" in line}))
    return rows


@pytest.mark.shared
def test_corpus_matches_manifest() -> None:
    rows = _manifest()
    assert len(rows) == 4
    for path, want in rows:
        if want["negative"]:
            # zero vertices with a triangle: rejected with the offset of the count
            with pytest.raises(FormatError, match=r"@24: MD2: 1 triangles but no vertices"):
                kinema.load(path)
            continue
        md2 = read_md2(path)
        assert (md2.n_frames, md2.n_vertices, md2.n_triangles, len(md2.st)) == (want["frames"], want["verts"], want["tris"], want["st"]), path
        s = kinema.load(path)
        (mesh,) = s.meshes
        assert mesh.n_morph_targets == want["frames"] - 1 and mesh.n_triangles == want["tris"]
        # every frame-name run is one set with its frames plus the closing key
        assert [(ms.name, ms.n_keys - 1) for ms in s.morph_sets] == want["anims"], path
        assert all(ms.key_names[-1] == ms.key_names[0] for ms in s.morph_sets)
        # the skin: the header's name found next to the file, else an image named like the model
        want_tex = {"dolphin.md2": "dolphin_f.bmp", "faerie.md2": "faerie2.bmp", "gun.md2": "gun.jpg"}[path.name]
        mat = mesh.materials[0]
        assert mat.texture == want_tex and mat.texture_path is not None and mat.texture_path.is_file()
        assert mesh.uvs is not None and 0.0 <= mesh.uvs.min() and mesh.uvs.max() <= 1.0 + 1e-9


@pytest.mark.shared
def test_positions_match_assimp(tmp_path: Path) -> None:
    # assimp (an independent MD2 reader) writes frame 0 as (qx, qz, -qy); kinema's .X axes are (-qy, qz, qx)
    exe = need_assimp()
    src = shared_path("corpus", "md2", "irrlicht", "gun.md2")
    out = tmp_path / "gun.obj"
    subprocess.run([exe, "export", str(src), str(out)], check=True, capture_output=True, timeout=60)
    a = np.array([[float(x) for x in ln.split()[1:4]] for ln in out.read_text().splitlines() if ln.startswith("v ")])
    ours = kinema.load(src).meshes[0].positions
    ref = np.unique(np.round(a[:, [2, 1, 0]], 3), axis=0)
    got = np.unique(np.round(ours, 3), axis=0)
    assert len(ref) == len(got)
    np.testing.assert_allclose(got, ref, atol=2e-3)


def _synthetic(names: list[str], nv: int = 3, ntri: int = 1, **override: int) -> bytes:
    """A hand-built MD2: vertex k of frame f is ``(10 + f + k, 20, 30)`` bytes, scale (.1,.2,.3), translate (1,2,3)."""
    nf = len(names)
    fs = 40 + 4 * nv
    skins = b""
    st = struct.pack("<6h", 0, 0, 64, 0, 0, 32)
    tris = b"".join(struct.pack("<6H", 0, 1, 2, 0, 1, 2) for _ in range(ntri))
    frames = b""
    for f, n in enumerate(names):
        frames += struct.pack("<6f", 0.1, 0.2, 0.3, 1, 2, 3) + n.encode().ljust(16, b"\0")
        frames += b"".join(bytes([10 + f + k, 20, 30, 0]) for k in range(nv))
    ofs_st = 68
    ofs_tris = ofs_st + len(st)
    ofs_frames = ofs_tris + len(tris)
    end = ofs_frames + len(frames)
    h = dict(ident=0x32504449, version=8, skin_width=64, skin_height=32, frame_size=fs, num_skins=0, num_vertices=nv, num_st=3,
             num_tris=ntri, num_glcmds=0, num_frames=nf, ofs_skins=68, ofs_st=ofs_st, ofs_tris=ofs_tris, ofs_frames=ofs_frames,
             ofs_glcmds=end, ofs_end=end)
    h.update(override)
    return struct.pack("<17i", *h.values()) + st + tris + frames


def test_t17_axes_and_sets() -> None:
    # ch04-06 T17: v=(10,20,30), scale (.1,.2,.3), translate (1,2,3) -> X (-6, 12, 2)
    md2 = parse_md2(_synthetic(["run1", "run2", "run3", "stand1"]))
    s = scene_from_md2(md2, None, weld=False)
    np.testing.assert_allclose(s.meshes[0].positions[0], [-6.0, 12.0, 2.0], atol=1e-6)
    assert md2_axes(np.array([1.0, 2.0, 3.0])).tolist() == [-2.0, 3.0, 1.0]
    # §4.19: u = s / skin width, v = t / skin height; 3 vertices per triangle unwelded
    np.testing.assert_allclose(s.meshes[0].uvs, [[0, 0], [1, 0], [0, 1]])
    assert s.meshes[0].n_vertices == 3
    # run1..run3 -> 'run' with 4 keys (0, 100, 200 ms + 300 -> run1), stand1 -> 'stand' (2 keys)
    run, stand = s.morph_sets
    assert run.name == "run" and run.times.tolist() == [0, 100, 200, 300] and run.key_names == ["run1", "run2", "run3", "run1"]
    assert stand.name == "stand" and stand.times.tolist() == [0, 100] and stand.key_names == ["stand1", "stand1"]
    # MeshConv's 200 ms per frame
    assert scene_from_md2(md2, None, fps=5).morph_sets[0].times.tolist() == [0, 200, 400, 600]


def test_grouping_rules() -> None:
    # §4.19: run1..run6 -> run with 7 keys; digits stripped from the end only; runs split when interrupted
    assert group_frames([f"run{i}" for i in range(1, 7)]) == [("run", [0, 1, 2, 3, 4, 5])]
    assert group_frames(["death101", "death102", "death201", "a1", "stand01", "a2"]) == [
        ("death", [0, 1, 2]), ("a", [3]), ("stand", [4]), ("a_2", [5])]


def test_mid_frame_is_average_of_decoded_frames() -> None:
    # decode frames 1 and 2 by hand from the bytes; at t = 0.15 s (between keys 1 and 2 of 'run', 10 fps) -> average
    data = _synthetic(["run1", "run2", "run3"])
    s = scene_from_md2(parse_md2(data), None, weld=False)
    ofs_frames = struct.unpack_from("<17i", data)[14]
    fs = 40 + 12

    def decoded(f: int) -> np.ndarray:
        sc = struct.unpack_from("<3f", data, ofs_frames + f * fs)
        tr = struct.unpack_from("<3f", data, ofs_frames + f * fs + 12)
        vs = [struct.unpack_from("<3B", data, ofs_frames + f * fs + 40 + 4 * k) for k in range(3)]
        q = np.array([[v[i] * sc[i] + tr[i] for i in range(3)] for v in vs])
        return np.stack([-q[:, 1], q[:, 2], q[:, 0]], axis=1)

    m = MorphAnimator(s)
    got, _ = m.morph(0, m.weights(0.15, "run")[0])
    np.testing.assert_allclose(got, (decoded(1) + decoded(2)) / 2, atol=1e-5)


@pytest.mark.parametrize(
    "override, message",
    [
        ({"ident": 0x12345678}, "bad ident"),
        ({"version": 7}, "unsupported version 7"),
        ({"num_vertices": 10**6}, "num_vertices = 1000000 is out of range"),
        ({"num_frames": -1}, "num_frames is negative"),
        ({"ofs_frames": 10**6}, "frames block at 1000000"),
        ({"ofs_end": 10**7}, "past the end"),
        ({"frame_size": 44}, "frame size 44 does not fit 3 vertices"),
        ({"num_vertices": 0, "frame_size": 40}, "1 triangles but no vertices"),
    ],
)
def test_bad_headers(override: dict, message: str) -> None:
    with pytest.raises(FormatError, match=re.escape(message)):
        parse_md2(_synthetic(["a1"], **override))


def test_bad_index_and_truncation() -> None:
    data = bytearray(_synthetic(["a1"]))
    struct.pack_into("<H", data, 68 + 12 + 2, 7)  # triangle 0 corner 2 -> vertex 7 of 3
    with pytest.raises(FormatError, match="triangle 0 uses vertex 7 of 3"):
        parse_md2(bytes(data))
    with pytest.raises(FormatError, match="shorter than the 68-byte header"):
        parse_md2(b"IDP2" + b"\0" * 10)


@pytest.mark.shared
def test_convert_round_trip(tmp_path: Path) -> None:
    from kinema.cli import main

    src = shared_path("corpus", "md2", "assimp-nonbsd", "dolphin.md2")
    out = tmp_path / "dolphin.x"
    assert main(["convert", str(src), str(out)]) == 0
    a, b = kinema.load(src), kinema.load(out)
    assert [m.name for m in b.meshes] == [a.meshes[0].name]
    np.testing.assert_allclose(b.meshes[0].positions, a.meshes[0].positions, atol=1e-5)
    np.testing.assert_allclose(b.meshes[0].morph_deltas, a.meshes[0].morph_deltas, atol=1e-4)
    assert [(x.name, x.times.tolist(), x.key_names) for x in b.morph_sets] == [(x.name, x.times.tolist(), x.key_names) for x in a.morph_sets]
    text = out.read_text()
    assert "MorphAnimationSet glide" in text and "<0892DE81-915A-4F34-B503-F7C397CB9E06>" in text.upper()
    # refuses to overwrite without --force
    assert main(["convert", str(src), str(out)]) != 0


def test_overflowing_frame_scale_is_rejected() -> None:
    """A finite but huge frame scale overflows float32 when decoded: a clear error, no inf vertices, no warning."""
    import warnings

    data = bytearray(_synthetic(["a1"]))
    ofs_frames = struct.unpack_from("<17i", data)[14]
    struct.pack_into("<f", data, ofs_frames, 3.0e38)  # scale.x; 255 * 3e38 overflows float32
    struct.pack_into("<B", data, ofs_frames + 40, 255)  # vertex 0, x = 255
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FormatError, match="frame 0 decodes to non-finite vertex positions"):
            parse_md2(bytes(data))
