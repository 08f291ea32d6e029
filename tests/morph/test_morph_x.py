"""MorphAnimationSet in .X: both template layouts, key meshes as targets, errors, round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import kinema
from kinema.errors import InputError
from kinema.morph import MorphAnimator, update
from kinema.scene.to_x import save_x
from conftest import shared_path

BOOK_TEMPLATE = """template MorphAnimationKey { <2746B58A-B375-4cc3-8D23-7D094D3C7C67> DWORD Time; STRING MeshName; }
template MorphAnimationSet { <0892DE81-915A-4f34-B503-F7C397CB9E06> DWORD NumKeys; array MorphAnimationKey Keys[NumKeys]; }
"""
LOOP_TEMPLATE = """template MorphAnimationKey { <2746B58A-B375-4cc3-8D23-7D094D3C7C67> DWORD Time; STRING MeshName; }
template MorphAnimationSet { <0892DE81-915A-4f34-B503-F7C397CB9E06> DWORD Loop; DWORD NumKeys; array MorphAnimationKey Keys[NumKeys]; }
"""


def _mesh(name: str, dx: float, n: int = 3) -> str:
    verts = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0)][:n]
    vs = ",\n".join(f"{x + dx * i:.6f};{y * (1 + dx):.6f};{dx:.6f};" for i, (x, y, z) in enumerate(verts))
    return f"Mesh {name} {{ {n}; {vs};; 1; 3;0,1,2;;\n MeshNormals {{ 1; 0.0;0.0;-1.0;; 1; 3;0,0,0;; }} }}\n"


def _file(tmp: Path, template: str, loop: bool, extra_mesh: str = "", key3: str = "MyMesh3") -> Path:
    body = "xof 0303txt 0032\n" + template + _mesh("MyMesh1", 0.0) + _mesh("MyMesh2", 0.5) + _mesh("MyMesh3", 1.0) + extra_mesh
    lp = "1;" if loop else ""
    body += f'MorphAnimationSet MyAnimation1 {{ {lp} 2; 0; "MyMesh1";, 500; "MyMesh2";; }}\n'
    body += f'MorphAnimationSet MyAnimation2 {{ {lp} 4; 0; "MyMesh1";, 500; "MyMesh2";, 1000; "{key3}";, 1500; "MyMesh2";; }}\n'
    p = tmp / ("loop.x" if loop else "book.x")
    p.write_text(body)
    return p


@pytest.mark.parametrize("layout", ["book", "meshconv"])
def test_both_layouts(tmp_path: Path, layout: str) -> None:
    # §4.17: the template the file declares decides the layout (MeshConv adds DWORD Loop, same GUID)
    p = _file(tmp_path, BOOK_TEMPLATE if layout == "book" else LOOP_TEMPLATE, layout == "meshconv")
    s = kinema.load(p)
    assert [m.name for m in s.meshes] == ["MyMesh1"]  # the key meshes folded into the base
    base = s.meshes[0]
    assert base.morph_names == ["MyMesh2", "MyMesh3"]
    assert [ms.name for ms in s.morph_sets] == ["MyAnimation1", "MyAnimation2"]
    assert s.morph_sets[1].loop is (True if layout == "meshconv" else None)
    assert s.morph_sets[0].length == 500
    # MyMesh2 vertex 1 = (1.5, 0, .5), base (1, 0, 0)
    np.testing.assert_allclose(base.morph_deltas[0, 1], [0.5, 0.0, 0.5], atol=1e-6)
    assert update(s.morph_sets, "MyAnimation2", 700) == ("MyMesh2", "MyMesh3", pytest.approx(0.4))
    # morphing at t = 0.7 s is lerp(MyMesh2, MyMesh3, 0.4)
    m = MorphAnimator(s)
    p2 = base.positions + base.morph_deltas[0]
    p3 = base.positions + base.morph_deltas[1]
    got, _ = m.morph(0, m.weights(0.7, "MyAnimation2")[0])
    np.testing.assert_allclose(got, 0.6 * p2 + 0.4 * p3, atol=1e-6)


def test_missing_key_mesh_warns(tmp_path: Path) -> None:
    # §4.18: a key naming no mesh gets no mesh; the loader warns and that key shows the base
    p = _file(tmp_path, BOOK_TEMPLATE, False, key3="NoSuchMesh")
    s = kinema.load(p)
    assert any("NoSuchMesh" in w for w in s.extras["warnings"])
    ms = s.morph_sets[1]
    assert ms.targets.tolist() == [-1, 0, -2, 0]
    assert update(s.morph_sets, "MyAnimation2", 700) == ("MyMesh2", "NoSuchMesh", pytest.approx(0.4))


def test_vertex_count_mismatch_names_both(tmp_path: Path) -> None:
    body = "xof 0303txt 0032\n" + BOOK_TEMPLATE + _mesh("Base", 0.0, 3) + _mesh("Big", 0.5, 4)
    body += 'MorphAnimationSet S { 2; 0; "Base";, 500; "Big";; }\n'
    p = tmp_path / "bad.x"
    p.write_text(body)
    with pytest.raises(InputError) as e:
        kinema.load(p)
    msg = str(e.value)
    assert "'Big' has 4 vertices" in msg and "'Base' has 3" in msg and "bad.x" in msg


@pytest.mark.parametrize("fmt", ["txt", "bin", "tzip", "bzip"])
def test_round_trip_all_encodings(tmp_path: Path, fmt: str) -> None:
    s = kinema.load(_file(tmp_path, LOOP_TEMPLATE, True))
    out = tmp_path / f"rt-{fmt}.x"
    save_x(s, out, fmt)
    s2 = kinema.load(out)
    assert s2.format == fmt
    a, b = s.meshes[0], s2.meshes[0]
    assert b.morph_names == a.morph_names
    np.testing.assert_allclose(b.morph_deltas, a.morph_deltas, atol=1e-6)
    for x, y in zip(s.morph_sets, s2.morph_sets):
        assert x.name == y.name and x.times.tolist() == y.times.tolist() and x.targets.tolist() == y.targets.tolist()
        assert x.key_names == y.key_names


@pytest.mark.shared
def test_cd_dancer() -> None:
    s = kinema.load(shared_path("book", "cd", "Chap09", "Data", "dummy.x"))
    assert len(s.meshes) == 1 and s.meshes[0].name == "Figure1"
    m = s.meshes[0]
    assert m.n_morph_targets == 3 and m.n_vertices == 16134
    (dance,) = s.morph_sets
    assert dance.name == "Dance" and dance.n_keys == 7 and dance.length == 3000
    assert dance.key_names == ["Figure1", "Figure2", "Figure3", "Figure4", "Figure3", "Figure2", "Figure1"]
    # t = 1.25 s: Figure3 -> Figure4 at s = 0.5
    assert update(s.morph_sets, "Dance", 1250) == ("Figure3", "Figure4", 0.5)


def test_base_is_first_mesh_in_file_order(tmp_path: Path) -> None:
    # a set that starts on a later mesh still morphs the group's first mesh in file order (B, not C),
    # a mesh no set names (A) stays a mesh of its own, and a save keeps all that
    body = "xof 0303txt 0032\n" + BOOK_TEMPLATE + _mesh("A", 0.0) + _mesh("B", 0.5) + _mesh("C", 1.0)
    body += 'MorphAnimationSet S { 3; 0; "C";, 100; "B";, 200; "C";; }\n'
    p = tmp_path / "late.x"
    p.write_text(body)
    s = kinema.load(p)
    assert [m.name for m in s.meshes] == ["A", "B"] and s.meshes[1].morph_names == ["C"]
    assert s.morph_sets[0].mesh == 1 and s.morph_sets[0].targets.tolist() == [0, -1, 0]
    save_x(s, tmp_path / "late2.x")
    s2 = kinema.load(tmp_path / "late2.x")
    assert [m.name for m in s2.meshes] == ["A", "B"] and s2.morph_sets[0].targets.tolist() == [0, -1, 0]
