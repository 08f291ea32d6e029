"""read(write(x)) == x: every loadable corpus/CD file, in every encoding, floats to the file's precision."""

import numpy as np
import pytest

import kinema
from kinema.io import x
from kinema.io.x.writer import format_floats
from kinema.scene.to_x import save_x
from tests.x.test_corpus import CD, VALID, _id

FORMATS = ("txt", "bin", "tzip", "bzip")


@pytest.mark.parametrize("path", VALID, ids=_id)
def test_roundtrip_every_encoding(path):
    xf = x.read(path, skip_unknown=True)
    for fmt in FORMATS:
        data = x.write(xf, None, format=fmt, float_size=xf.float_size)
        back = x.read(data)
        assert (back.format, back.float_size, back.version) == (fmt, xf.float_size, xf.version)
        assert back.declared_templates[: len(xf.declared_templates)] == xf.declared_templates
        assert xf.equals(back), f"{fmt} round trip differs"


@pytest.mark.parametrize("rel", ["Chap08/Data/Sky.x", "Chap02/Data/route.x"])
def test_roundtrip_across_float_sizes(rel):
    path = CD / rel
    if not path.exists():
        pytest.skip("needs the book CD")
    xf = x.read(path)
    other = 32 if xf.float_size == 64 else 64
    back = x.read(x.write(xf, None, format="bin", float_size=other))
    assert back.float_size == other
    if other == 64:
        assert xf.equals(back)  # widening is exact
    else:
        assert xf.equals(back, rtol=1e-6, atol=1e-12)  # narrowing keeps float32 precision
        assert back.objects[0].values == x.read(x.write(back, format="txt", float_size=32)).objects[0].values


def test_float_formatting_is_exact():
    rng = np.random.default_rng(1)
    v32 = np.concatenate([rng.standard_normal(2000) * 10.0 ** rng.integers(-12, 12, 2000), [0.0, -0.0, 1e-38, 3.4e38, 0.1, 1 / 3]]).astype(np.float32)
    s = format_floats(v32, 32)
    assert not any("e" in t.lower() for t in s)  # D3DX reads no exponents: write none
    back = x.read(x.write([x.XObject(x.TemplateRegistry.standard()["FloatKeys"], None, {"nValues": len(v32), "values": v32})])).objects[0]["values"]
    np.testing.assert_array_equal(back, v32)
    assert np.signbit(back[2001])
    v64 = rng.standard_normal(500) * 10.0 ** rng.integers(-200, 200, 500)
    t = x.TemplateRegistry.standard()
    t.register("template D { <01234567-89ab-cdef-0123-456789abcdef> DWORD n; array DOUBLE v[n]; }")
    o = x.XObject(t["D"], None, {"n": len(v64), "v": v64})
    np.testing.assert_array_equal(x.read(x.write([o]), templates=t).objects[0]["v"], v64)
    assert format_floats(np.array([np.nan, np.inf, -np.inf]), 32) == ["1.#QNAN0", "1.#INF00", "-1.#INF00"]
    k = x.read(b"xof 0303txt 0032 FloatKeys { 3; 1.#QNAN0, 1.#INF00, -1.#IND00; }").objects[0]["values"]
    assert np.isnan(k[0]) and k[1] == np.inf and np.isnan(k[2])


def test_hand_built_objects_with_custom_templates():
    reg = x.TemplateRegistry.standard()
    reg.register("""template Path { <F8569BED-53B6-4923-AF0B-59A09271D556>
      DWORD Type; Vector Start; Vector Point1; Vector Point2; Vector End; }
    template Route { <18AA1C92-16AB-47A3-B002-6178F9D2D12F> DWORD NumPaths; array Path Paths[NumPaths]; }""")
    paths = [
        {"Type": 0, "Start": {"x": -50.0, "y": 0.0, "z": 0.0}, "Point1": {"x": 0.0, "y": 0.0, "z": 0.0},
         "Point2": {"x": 0.0, "y": 0.0, "z": 0.0}, "End": {"x": -50.0, "y": 0.0, "z": 25.0}},
        {"Type": 1, "Start": (-50, 0, 25), "Point1": (0, 0, 50), "Point2": (50, 0, 0), "End": (25, 0, -50)},
    ]
    route = x.XObject(reg["Route"], "MyRoute", {"NumPaths": 2, "Paths": paths})
    for fmt in FORMATS:
        back = x.read(x.write([route], format=fmt, templates=reg))
        assert back.declared_templates == ["Path", "Route"]  # dependencies first; Vector is standard
        (r,) = back.objects
        assert r.name == "MyRoute" and r["NumPaths"] == 2
        np.testing.assert_array_equal(r["Paths"]["End"].numeric(), [[-50, 0, 25], [25, 0, -50]])
        assert r["Paths"][1]["Type"] == 1 and r["Paths"][0]["Start"] == {"x": -50.0, "y": 0.0, "z": 0.0}


def test_references_names_and_strings_survive():
    src = b"""xof 0303txt 0032
Material Red { 1;0;0;1;; 10; 0;0;0;; 0;0;0;; TextureFilename { "tex\\\\red;1.bmp"; } }
Frame F { Mesh M { 1; 0;0;0;; 1; 1;0;; MeshMaterialList { 1; 1; 0;; { Red } } } }
Frame G { { M } }
"""
    xf = x.read(src)
    for fmt in FORMATS:
        back = x.read(x.write(xf, format=fmt))
        assert back.equals(xf)
        ref = back.objects[2].children[0]
        assert ref.name == "M" and ref.target is back.find("M")
        assert back.find("Red").first("TextureFilename")["filename"] == "tex\\\\red;1.bmp"


def test_writer_refuses_unwritable_values():
    reg = x.TemplateRegistry.standard()
    with pytest.raises(x.XFileError, match="name"):
        x.write([x.XObject(reg["Frame"], "two words")])
    with pytest.raises(x.XFileError, match="read back as a number"):
        x.write([x.XObject(reg["Frame"], "42")])
    with pytest.raises(x.XFileError, match="cannot contain"):
        x.write([x.XObject(reg["TextureFilename"], None, {"filename": 'a"b'})])
    with pytest.raises(x.XFileError, match="count"):
        x.write([x.XObject(reg["FloatKeys"], None, {"nValues": 3, "values": [1.0, 2.0]})])


def test_save_x_scene_roundtrip(tmp_path):
    f = CD / "Chap06" / "Data" / "tiny.x"
    if not f.exists():
        pytest.skip("needs the book CD")
    scene = kinema.load(f)
    for fmt in ("txt", "bzip"):
        out = tmp_path / f"t_{fmt}.x"
        save_x(scene, out, fmt)
        s2 = kinema.load(out)
        assert s2.frames.names == scene.frames.names and list(s2.frames.parents) == list(scene.frames.parents)
        np.testing.assert_array_equal(s2.frames.local, scene.frames.local)
        m, m2 = scene.meshes[0], s2.meshes[0]
        np.testing.assert_array_equal(m2.positions, m.positions)
        np.testing.assert_array_equal(m2.face_indices, m.face_indices)
        np.testing.assert_array_equal(m2.face_normal_indices, m.face_normal_indices)
        assert m2.skin.bone_names == m.skin.bone_names and m2.skin.max_weights_per_vertex == 2 and m2.skin.max_weights_per_face == 4
        np.testing.assert_array_equal(m2.skin.weight, m.skin.weight)
        assert [s.name for s in s2.animation_sets] == [s.name for s in scene.animation_sets]
        for a, b in zip(scene.animation_sets[0].animations, s2.animation_sets[0].animations):
            assert a.target == b.target
            np.testing.assert_array_equal(a.matrix.values, b.matrix.values)


def test_save_x_rotation_keys_and_builtin_character():
    c = kinema.assets.character()
    data = save_x(c, None, "bin", 64)
    xf = x.read(data)
    assert xf.format == "bin" and xf.float_size == 64 and "AnimTicksPerSecond" in xf.declared_templates
    from kinema.scene.from_x import scene_from_xfile

    s2 = scene_from_xfile(xf)
    assert s2.ticks_per_second == c.ticks_per_second == 4800
    for a, b in zip(c.animation_sets[0].animations, s2.animation_sets[0].animations):
        np.testing.assert_allclose(b.rotation.values, a.rotation.values, atol=1e-12)
        np.testing.assert_array_equal(b.rotation.times, a.rotation.times)
    # the same keys read with the other convention are the conjugates
    s3 = scene_from_xfile(xf, rotation_keys="book")
    q, q3 = s2.animation_sets[0].animations[1].rotation.values, s3.animation_sets[0].animations[1].rotation.values
    np.testing.assert_allclose(q3[:, :3], -q[:, :3], atol=1e-12)
    np.testing.assert_allclose(q3[:, 3], q[:, 3], atol=1e-12)
    np.testing.assert_allclose(s2.meshes[0].positions, c.meshes[0].positions, atol=1e-12)


def test_struct_array_from_dicts_writes_and_reads():
    reg = x.TemplateRegistry.standard()
    rows = [{"index": 0, "indexColor": {"red": 1.0, "green": 0.0, "blue": 0.0, "alpha": 1.0}},
            {"index": 2, "indexColor": {"red": 0.0, "green": 0.5, "blue": 1.0, "alpha": 0.25}}]
    sa = x.StructArray.from_dicts(reg["IndexedColor"], rows)
    assert len(sa) == 2 and sa[1]["index"] == 2 and sa[1]["indexColor"]["green"] == 0.5
    o = x.XObject(reg["MeshVertexColors"], None, {"nVertexColors": 2, "vertexColors": sa})
    for fmt in FORMATS:
        back = x.read(x.write([o], format=fmt)).objects[0]
        assert back["vertexColors"].to_list() == rows
