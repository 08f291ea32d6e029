"""Every valid .X file of the corpus and the book's CD loads; every invalid one is rejected."""

import os
from pathlib import Path

import numpy as np
import pytest

import kinema
from kinema.errors import InputError, XFileError
from kinema.io import x
from tests.conftest import SHARED

CORPUS = SHARED / "corpus" / "x"
CD = SHARED / "book" / "cd"

#: negative files (relative to corpus/x) and what rejects them
NEGATIVE = {
    "assimp/invalid/empty.x": "too short",
    "assimp/models/OV_GetNextToken": "inflates to the wrong size",
    "assimp/models/malformed_skinweights_oob.x": "vertex index 1000000 out of range",
}
#: files that need templates their program registers (read() rejects them, kinema.load skips the objects)
NEEDS_REGISTRATION = {"dxsdk/Direct3D/StateManager/Media/scene.x": "FrameMeshName"}


def _x_files(root: Path) -> list[Path]:
    if not root.is_dir():
        return []
    out = []
    for dirpath, _, names in os.walk(root):
        for n in names:
            p = Path(dirpath) / n
            if p.suffix.lower() == ".x" or (p.suffix == "" and p.stat().st_size and p.read_bytes()[:4] == b"xof "):
                out.append(p)
            elif p.name == "empty.x":
                out.append(p)
    return sorted(out)


CORPUS_FILES = [p for p in _x_files(CORPUS) if "wine" not in p.parts]
CD_FILES = _x_files(CD)


def _rel(p: Path) -> str | None:
    return str(p.relative_to(CORPUS)) if CORPUS in p.parents else None


VALID = [p for p in CORPUS_FILES + CD_FILES if _rel(p) not in NEGATIVE]


def _id(p: Path) -> str:
    return str(p.relative_to(SHARED))


def test_corpus_present():
    if not CORPUS.is_dir() or not CD.is_dir():
        pytest.skip("needs ../shared (corpus and book CD)")
    assert len(CD_FILES) >= 30 and len(CORPUS_FILES) >= 25


@pytest.mark.parametrize("path", VALID, ids=_id)
def test_valid_files_load(path):
    scene = kinema.load(path)
    assert scene.format in ("txt", "bin", "tzip", "bzip")
    rel = _rel(path)
    if rel in NEEDS_REGISTRATION:
        with pytest.raises(XFileError, match=NEEDS_REGISTRATION[rel]):
            x.read(path)
        assert any(NEEDS_REGISTRATION[rel] in w for w in scene.extras["warnings"])
    else:
        xf = x.read(path)
        assert xf.format == scene.format and xf.float_size == scene.float_size
    for m in scene.meshes:
        assert m.n_vertices > 0 or m.n_faces == 0


@pytest.mark.parametrize("rel, match", sorted(NEGATIVE.items()))
def test_negative_files_rejected(rel, match):
    path = CORPUS / rel
    if not path.exists():
        pytest.skip(f"needs {path}")
    with pytest.raises(InputError, match=match):
        try:
            kinema.load(path)
        except InputError as e:
            if "unrecognised" in str(e):  # the empty file: the .X reader itself says why
                x.read(path)
            raise


def test_scene_x_with_its_templates_registered():
    path = CORPUS / "dxsdk/Direct3D/StateManager/Media/scene.x"
    if not path.exists():
        pytest.skip("needs the corpus")
    reg = x.TemplateRegistry.standard()
    reg.register("""xof 0303txt 0032
    template FrameMeshName { <11111111-2222-3333-4444-555555555555> DWORD RenderPass; STRING FileName; }
    template FrameCamera { <11111111-2222-3333-4444-555555555556> FLOAT RotationScaler; FLOAT MoveScaler; }""")
    scene = kinema.load(path, templates=reg, skip_unknown=False)
    assert len(scene.frames) == 214 and len(scene.extras["FrameMeshName"]) == 213
    assert scene.extras["FrameMeshName"][0].values == {"RenderPass": 0, "FileName": "skybox01.x"}


def test_three_encodings_of_the_test_cube_agree():
    files = [CORPUS / f"assimp/models/test_cube_{k}.x" for k in ("text", "binary", "compressed")]
    if not all(f.exists() for f in files):
        pytest.skip("needs the corpus")
    t, b, c = (x.read(f) for f in files)
    assert (t.format, b.format, c.format) == ("txt", "bin", "bzip")
    assert b.equals(c)  # the same binary stream, compressed
    assert t.equals(b, atol=1e-6)
    st, sb = kinema.load(files[0]), kinema.load(files[1])
    np.testing.assert_allclose(st.meshes[0].positions, sb.meshes[0].positions, atol=1e-6)
    assert st.meshes[0].skin.bone_names == sb.meshes[0].skin.bone_names == ["Cube"]


def test_header_sniffing_not_extension():
    path = CORPUS / "assimp/models/TestFormatDetection"
    if not path.exists():
        pytest.skip("needs the corpus")
    assert kinema.load(path).meshes[0].n_vertices == kinema.load(CORPUS / "assimp/models/test.x").meshes[0].n_vertices


def test_texture_lookup_case_insensitive_and_spelling(tmp_path):
    (tmp_path / "Tex").mkdir()
    (tmp_path / "Tex" / "Skin.BMP").write_bytes(b"BM")
    src = b"""xof 0303txt 0032
Mesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;;
 MeshMaterialList { 1; 1; 0;; Material { 1;1;1;1;; 0; 0;0;0;; 0;0;0;; TextureFileName { "tex\\\\skin.bmp"; } } } }
"""
    f = tmp_path / "m.x"
    f.write_bytes(src)
    (m,) = kinema.load(f).meshes
    assert m.materials[0].texture == "tex\\\\skin.bmp"
    assert m.materials[0].texture_path == tmp_path / "Tex" / "Skin.BMP"


def test_tiny_variants_and_chap06_sets():
    f = CD / "Chap06" / "Data" / "tiny.x"
    if not f.exists():
        pytest.skip("needs the book CD")
    scene = kinema.load(f)
    assert [s.name for s in scene.animation_sets] == ["body", "right_arm", "left_arm", "right_leg", "left_leg"]
    assert [len(s.animations) for s in scene.animation_sets] == [13, 12, 12, 5, 5]
    body = scene.animation_set("body")
    assert all(scene.frames.find(a.target) is not None for a in body.animations)
    assert "warnings" not in scene.extras
