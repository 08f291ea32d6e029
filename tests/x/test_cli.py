"""``kinema info`` (text and the exact --json shape) and ``kinema convert``."""

import json

import pytest

import kinema
from kinema.cli import main
from tests.conftest import shared_path


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_info_json_shape(capsys):
    f = shared_path("book", "cd", "Chap04", "Data", "tiny.x")
    rc, out, _ = run(capsys, "info", "--json", str(f))
    assert rc == 0
    d = json.loads(out)
    assert {"format", "float_size", "frames", "meshes", "animation_sets", "templates"} <= set(d)
    assert d["format"] == "txt" and d["float_size"] == 32
    assert d["frames"][0] == {"name": "Scene_Root", "parent": -1} and d["frames"][2] == {"name": "", "parent": 1}
    assert len(d["frames"]) == 48 and all(0 <= fr["parent"] < i for i, fr in enumerate(d["frames"]) if i)
    (m,) = d["meshes"]
    assert m == {"name": "", "frame": 2, "vertices": 4432, "faces": 6841, "triangles": 6841, "materials": 1,
                 "bones": m["bones"], "normals": True, "uvs": True, "morph_targets": 0}
    assert len(m["bones"]) == 35 and "Bip01_R_UpperArm" in m["bones"]
    (s,) = d["animation_sets"]
    assert s["name"] == "" and s["ticks_per_second"] is None and len(s["animations"]) == 47
    assert s["animations"][0] == {"frame": "Scene_Root", "keys": {"rotation": 0, "scale": 0, "position": 0, "matrix": 2}}
    assert d["templates"] == ["XSkinMeshHeader", "VertexDuplicationIndices", "SkinWeights"]


def test_info_json_other_encodings(capsys):
    f = shared_path("corpus", "x", "dxsdk", "Media", "PRT Demo", "wall_with_pillars.x")
    d = json.loads(run(capsys, "info", "--json", str(f))[1])
    assert d["format"] == "bzip" and len(d["meshes"]) == 12
    (s,) = d["animation_sets"]
    assert s["name"] == "Default" and s["ticks_per_second"] == 30.0
    f = shared_path("book", "cd", "Chap08", "Data", "Sky.x")
    assert json.loads(run(capsys, "info", "--json", str(f))[1])["float_size"] == 64


def test_info_text(capsys):
    f = shared_path("book", "cd", "Chap04", "Data", "tiny.x")
    rc, out, _ = run(capsys, "info", str(f))
    lines = out.splitlines()
    assert rc == 0 and lines[0] == "tiny.x: txt, 32-bit floats"
    assert lines[1] == "Frames (48):" and lines[2:5] == ["  Scene_Root", "    body", "      No Name"]
    assert "  No Name on No Name: skinned, 35 bones, 4432 vertices, 6841 faces, 6841 triangles, 1 materials (normals, uvs)" in lines
    assert "  No Name: 47 animations, length 4960 ticks, ticks/s not given" in lines


def test_info_errors(capsys, tmp_path):
    rc, out, err = run(capsys, "info", str(tmp_path / "missing.x"))
    assert rc == 2 and out == "" and err.count("\n") == 1 and "no such file" in err
    bad = tmp_path / "bad.x"
    bad.write_bytes(b"xof 0303txt 0032\nFrame { Mesh { 2; 0;0;0;; } }")
    rc, out, err = run(capsys, "info", str(bad))
    assert rc == 2 and err.startswith("kinema info: error: ") and "bad.x:2:" in err and err.count("\n") == 1


def test_convert(capsys, tmp_path):
    f = shared_path("book", "cd", "Chap06", "Data", "tiny.x")
    out = tmp_path / "tiny_bzip.x"
    rc, text, _ = run(capsys, "convert", str(f), str(out), "--format", "bzip", "--float-size", "64")
    assert rc == 0 and "48 frames, 1 meshes, 5 animation sets" in text
    s = kinema.load(out)
    assert (s.format, s.float_size) == ("bzip", 64) and [a.name for a in s.animation_sets] == ["body", "right_arm", "left_arm", "right_leg", "left_leg"]
    rc, _, err = run(capsys, "convert", str(f), str(out))
    assert rc == 2 and "--force" in err
    rc, _, _ = run(capsys, "convert", str(f), str(out), "--force")
    assert rc == 0 and kinema.load(out).format == "txt"
    rc, _, err = run(capsys, "convert", str(f), str(tmp_path / "x.obj"))
    assert rc == 2 and ".x" in err


def test_convert_ms3d(capsys, tmp_path):
    """Any format kinema.load reads converts to .X (the corpus' first MilkShape file)."""
    corpus = shared_path("corpus", "ms3d")
    files = sorted(corpus.rglob("*.ms3d"))
    assert files, f"no .ms3d files under {corpus}"
    src = files[0]
    out = tmp_path / "m.x"
    rc, _, err = run(capsys, "convert", str(src), str(out))
    assert rc == 0, err
    a, b = kinema.load(src), kinema.load(out)
    assert b.frames.names == a.frames.names and [m.n_vertices for m in b.meshes] == [m.n_vertices for m in a.meshes]
