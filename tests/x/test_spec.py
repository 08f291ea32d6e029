"""The .X acceptance tests of spec ch01-03 §5 (T3.x) and ch04-06 §5 (T10, T14, T18)."""

import uuid

import numpy as np
import pytest

import kinema

from kinema.errors import XFileError
from kinema.io import x
from kinema.math import mat4
from kinema.scene.from_x import scene_from_xfile

PYRAMID = b"""xof 0302txt 0032

template Header {
  <3D82AB43-62DA-11cf-AB39-0020AF71E433>
  DWORD major;
  DWORD minor;
  DWORD flags;
}

template Frame {
  <3D82AB46-62DA-11cf-AB39-0020AF71E433>
  [FrameTransformMatrix]
  [Mesh]
}

Header {
  1;
  0;
  1;
}

Frame Scene_Root {
  FrameTransformMatrix {
    1.000000, 0.000000, 0.000000, 0.000000,
    0.000000, 1.000000, 0.000000, 0.000000,
    0.000000, 0.000000, 1.000000, 0.000000,
    0.000000, 0.000000, 0.000000, 1.000000;;
  }
  Frame Pyramid_Frame {
    FrameTransformMatrix {
      1.000000, 0.000000, 0.000000, 0.000000,
      0.000000, 1.000000, 0.000000, 0.000000,
      0.000000, 0.000000, 1.000000, 0.000000,
      0.000000, 0.000000, 0.000000, 1.000000;;
    }
    Mesh PyramidMesh {
      5;
      0.00000;10.00000;0.00000;,
      -10.00000;0.00000;10.00000;,
      10.00000;0.00000;10.00000;,
      -10.00000;0.00000;-10.00000;,
      10.00000;0.00000;-10.00000;;
      6;
      3;0,1,2;,
      3;0,2,3;,
      3;0,3,4;,
      3;0,4,1;,
      3;2,1,4;,
      3;2,4,3;;
      MeshMaterialList {
        1;
        6;
        0,0,0,0,0,0;;
        Material Material0 {
          1.000000; 1.000000; 1.000000; 1.000000;;
          0.000000;
          0.050000; 0.050000; 0.050000;;
          0.000000; 0.000000; 0.000000;;
        }
      }
    }
  }
}
"""

CONTACTS = """xof 0303txt 0032
template ContactEntry {
  <4C9D055B-C64D-4bfe-A7D9-981F507E45FF>
  STRING Name;         // The contact's name
  STRING PhoneNumber;  // The contact's phone number
  DWORD Age;           // The contact's age
}
template ClosedTemplate {
  <4C9D055B-C64D-4bfe-A7D9-981F507E45FF>
  DWORD ClosedData;
}
template OpenTemplate {
  <4C9D055B-C64D-4bff-A7D9-981F507E45FF>
  DWORD OpenData;
  [...]
}
template RestrictedTemplate {
  <4C9D055B-C64D-4c00-A7D9-981F507E45FF>
  DWORD RestrictedData;
  [ClosedTemplate]
  [OpenTemplate]
}
"""


def xtext(body: str, header: str = "xof 0303txt 0032\n") -> bytes:
    return (header + body).encode()


# ----- T3.1 header ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "head, version, fmt, fsize",
    [(b"xof 0302txt 0032", (3, 2), "txt", 32), (b"xof 0303txt 0064", (3, 3), "txt", 64),
     (b"xof 0302bin 0032", (3, 2), "bin", 32)],
)
def test_t3_1_header(head, version, fmt, fsize):
    xf = x.read(head)
    assert (xf.version, xf.format, xf.float_size) == (version, fmt, fsize) and xf.objects == []


def test_t3_1_compressed_header_and_bad_headers():
    xf = x.read(x.write([], format="tzip", float_size=32))
    assert xf.format == "tzip"
    for bad, what in [(b"xyz 0302txt 0032", "file type"), (b"xof 0201txt 0032", "version"), (b"xof 0302txt 0016", "float size")]:
        with pytest.raises(XFileError, match=what):
            x.read(bad)


# ----- T3.2 - T3.4 the pyramid sample -----------------------------------------------------------------
def test_t3_2_t3_3_pyramid_enumeration():
    xf = x.read(PYRAMID)
    assert [o.template_name for o in xf.objects] == ["Header", "Frame"]
    assert xf.objects[0].name is None and xf.objects[1].name == "Scene_Root"
    assert xf.objects[0].values == {"major": 1, "minor": 0, "flags": 1}
    trace = [(o.template_name, o.name or "", d, p.name if p is not None else None) for o, p, d, r in xf.walk()]
    assert trace == [
        ("Header", "", 0, None), ("Frame", "Scene_Root", 0, None), ("FrameTransformMatrix", "", 1, "Scene_Root"),
        ("Frame", "Pyramid_Frame", 1, "Scene_Root"), ("FrameTransformMatrix", "", 2, "Pyramid_Frame"),
        ("Mesh", "PyramidMesh", 2, "Pyramid_Frame"), ("MeshMaterialList", "", 3, "PyramidMesh"),
        ("Material", "Material0", 4, None),
    ]
    assert not any(r for *_, r in xf.walk())
    # the file's Frame (restricted to FrameTransformMatrix and Mesh) is violated by its own nested Frame
    assert any("does not allow a Frame child" in w for w in xf.warnings)
    with pytest.raises(XFileError, match="does not allow a Frame child"):
        x.read(PYRAMID, strict=True)


def test_t3_2_file_header_template_wins():
    assert x.read(PYRAMID).templates["Header"].members[0].type == "DWORD"  # the file's definition
    assert x.TemplateRegistry.standard()["Header"].members[0].type == "WORD"  # the SDK's


def test_t3_4_pyramid_values():
    xf = x.read(PYRAMID)
    mesh = xf.find("PyramidMesh")
    assert mesh["nVertices"] == 5 and mesh["nFaces"] == 6
    np.testing.assert_array_equal(mesh["vertices"].numeric()[1], [-10, 0, 10])
    assert mesh["vertices"][1] == {"x": -10.0, "y": 0.0, "z": 10.0}
    assert list(mesh["faces"][5]["faceVertexIndices"]) == [2, 4, 3]
    mml = mesh.first("MeshMaterialList")
    assert mml["nMaterials"] == 1 and list(mml["faceIndexes"]) == [0] * 6
    mat = xf.find("Material0")
    assert mat["faceColor"] == {"red": 1.0, "green": 1.0, "blue": 1.0, "alpha": 1.0} and mat["power"] == 0.0
    np.testing.assert_allclose([mat["specularColor"][k] for k in ("red", "green", "blue")], 0.05, rtol=1e-7)
    ftm = xf.find_all("FrameTransformMatrix")[0]
    np.testing.assert_array_equal(ftm["frameMatrix"]["matrix"].reshape(4, 4), np.eye(4))
    assert ftm["frameMatrix"]["matrix"].dtype == np.float32


def test_t3_10_pyramid_scene_geometry():
    scene = scene_from_xfile(x.read(PYRAMID))
    assert scene.frames.names == ["Scene_Root", "Pyramid_Frame"]
    (m,) = scene.meshes
    p = m.positions
    t = m.triangles
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(n[0], [0, 0.707107, 0.707107], atol=1e-6)
    np.testing.assert_allclose(n[4], [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(n[5], [0, 1, 0], atol=1e-6)
    assert m.materials[0].name == "Material0" and list(m.triangle_materials) == [0] * 6


# ----- T3.5 / T3.6 separators and comments -------------------------------------------------------------
def _vector(body: str):
    return x.read(xtext(f"Vector {{{body}}}")).objects[0].values


def test_t3_5_separator_leniency():
    want = {"x": 1.0, "y": 2.0, "z": 3.0}
    for body in ["1;2;3;", "1,2,3;", "1;2;3;;", "1;;;2;;3;,"]:
        assert _vector(body) == want, body
    a = x.read(xtext("Mesh { 2; 1;2;3;,4;5;6;; 0; }")).objects[0]
    b = x.read(xtext("Mesh { 2; 1,2,3;,4,5,6;; 0; }")).objects[0]
    assert a.equals(b)
    np.testing.assert_array_equal(a["vertices"].numeric(), [[1, 2, 3], [4, 5, 6]])
    # Wine/D3DX reject a missing separator, ',,' and ',;' (the acceptance rule); so does kinema
    for body in ["1 2 3;", "1,,2,3;", "1,;2,3;", "1;2;3"]:
        with pytest.raises(XFileError):
            _vector(body)


def test_t3_6_comments():
    src = "// a comment\nVector { 1; # hash comment\n 2; // between values\n 3; }  # end\n"
    assert x.read(xtext(src)).objects[0].values == {"x": 1.0, "y": 2.0, "z": 3.0}
    m = x.read(xtext("FloatKeys { 3; 1, // one\n 2, # two\n 3; }")).objects[0]
    np.testing.assert_array_equal(m["values"], [1, 2, 3])


def test_exponents_guid_spaces_and_names():
    assert _vector("1e2; -2.5E-1; .5;") == {"x": 100.0, "y": -0.25, "z": 0.5}
    xf = x.read(xtext("template T { < 4C9D055B-C64D-4bfe-A7D9-981F507E45FF > DWORD a; }\nT 3ds-max.obj_1 { 7; }"))
    o = xf.objects[0]
    assert o.name == "3ds-max.obj_1" and o.guid == uuid.UUID("4c9d055b-c64d-4bfe-a7d9-981f507e45ff")
    assert xf.declared_templates == ["T"]


# ----- T3.7 references ------------------------------------------------------------------------------------
REFS = "Frame F1 { Mesh M { 1; 0;0;0;; 0; } } Frame F2 { { M } }"


def test_t3_7_references():
    xf = x.read(xtext(REFS))
    f2 = xf.objects[1]
    (ref,) = f2.children
    assert isinstance(ref, x.XReference) and ref.name == "M" and ref.target is xf.find("M")
    assert ref.guid == xf.find("M").guid
    visits = [(o.name, p.name if p else None, r) for o, p, d, r in xf.walk()]
    assert ("M", "F2", True) in visits and ("M", "F1", False) in visits
    scene = scene_from_xfile(xf)
    assert len(scene.frames) == 2 and [m.frame for m in scene.meshes] == [0, 1]
    with pytest.raises(XFileError, match="undefined object 'Nope'"):
        x.read(xtext("Frame F { { Nope } }"))


def test_reference_scoped_by_type():
    # Chap06's tiny.x: an AnimationSet and a Frame share the name 'body' (Panda3D fails here)
    src = "Frame body { } AnimationSet body { Animation { { body } AnimationKey { 2; 1; 0; 3; 1,2,3;;; } } }"
    xf = x.read(xtext(src))
    ref = xf.objects[1].children[0].children[0]
    assert ref.target.template_name == "Frame"
    scene = scene_from_xfile(xf)
    a = scene.animation_sets[0].animations[0]
    assert a.target == "body" and len(a.position) == 1
    np.testing.assert_array_equal(a.position.values[0], [1, 2, 3])


def test_reference_cycle_is_not_followed_forever():
    xf = x.read(xtext("Frame A { Frame B { } } Frame C { { C } { A } }"), strict=False)
    names = [o.name for o, *_ in xf.walk()]
    assert names.count("C") >= 1 and len(names) < 20


# ----- T3.8 restrictions, T3.9 custom templates, T3.15 GUID dispatch ------------------------------------------
def test_t3_8_restrictions():
    ok = CONTACTS + "RestrictedTemplate R { 1; ClosedTemplate { 2; } OpenTemplate { 3; ContactEntry { \"a\"; \"b\"; 4; } } }"
    xf = x.read(ok.encode(), strict=True)
    assert len(xf.objects[0].children) == 2
    for bad, why in [
        ("RestrictedTemplate R { 1; ContactEntry { \"a\"; \"b\"; 4; } }", "restricted"),
        ("ClosedTemplate C { 1; OpenTemplate { 2; } }", "closed"),
    ]:
        with pytest.raises(XFileError, match=why):
            x.read((CONTACTS + bad).encode(), strict=True)
        assert x.read((CONTACTS + bad).encode()).warnings  # lenient by default
    # both restriction syntaxes declare the same set
    a = x.read(xtext("template A { <11111111-1111-1111-1111-111111111111> [Mesh] [Frame] }")).templates["A"]
    b = x.read(xtext("template A { <11111111-1111-1111-1111-111111111111> [Mesh <3D82AB44-62DA-11cf-AB39-0020AF71E433>, Frame] }")).templates["A"]
    assert [n for n, _ in a.allowed] == [n for n, _ in b.allowed] == ["Mesh", "Frame"]


def test_t3_9_contact_entry():
    xf = x.read((CONTACTS + 'ContactEntry JimsEntry { "Jim Adams"; "(800) 555-1212"; 30; }').encode())
    (o,) = xf.objects
    assert o.values == {"Name": "Jim Adams", "PhoneNumber": "(800) 555-1212", "Age": 30}
    g = o.guid
    assert g == uuid.UUID("4c9d055b-c64d-4bfe-a7d9-981f507e45ff")
    assert g.fields[0] == 0x4C9D055B and g.bytes_le[8:] == bytes([0xA7, 0xD9, 0x98, 0x1F, 0x50, 0x7E, 0x45, 0xFF])
    print_ = f"Name: {o['Name']}\r\nPhone #: {o['PhoneNumber']}\r\nAge: {o['Age']}"
    assert print_ == "Name: Jim Adams\r\nPhone #: (800) 555-1212\r\nAge: 30"
    # GUID collision: ClosedTemplate was registered after ContactEntry with the same GUID
    assert xf.templates[g].name == "ClosedTemplate" and xf.templates["ContactEntry"].guid == g


def test_t3_15_guid_dispatch():
    route_guid = "18AA1C92-16AB-47A3-B002-6178F9D2D12F"
    src = f"template MyRoute {{ <{route_guid}> DWORD NumPaths; }}\nMyRoute r {{ 0; }}"
    o = x.read(xtext(src)).objects[0]
    assert o.template_name == "MyRoute" and o.guid == uuid.UUID(route_guid)


# ----- T3.11 / T3.12 frames ----------------------------------------------------------------------------------------
def test_t3_11_t3_12_depth_example():
    src = "Frame RootFrame { Frame ChildofRoot { Frame ChildofChild { } } Frame SiblingofRootChild { } } Frame RootSibling { } Frame { }"
    xf = x.read(xtext(src))
    assert [d for *_, d, _ in xf.walk()] == [0, 1, 2, 1, 0, 0]
    scene = scene_from_xfile(xf)
    f = scene.frames
    assert f.names == ["RootFrame", "ChildofRoot", "ChildofChild", "SiblingofRootChild", "RootSibling", ""]
    assert list(f.parents) == [-1, 0, 1, 0, -1, -1]
    assert f.tree_text() == "RootFrame\n  ChildofRoot\n    ChildofChild\n  SiblingofRootChild\nRootSibling\nNo Name"
    assert xf.objects[2].name is None


# ----- T3.13 registration ------------------------------------------------------------------------------------------
def test_t3_13_register_templates():
    reg = x.TemplateRegistry.standard()
    added = reg.register("xof 0303txt 0032\ntemplate CustomTemplate { <4c944580-9e9a-11cf-ab43-0120af71e433> DWORD Length; array DWORD Values[Length]; }")
    assert [t.name for t in added] == ["CustomTemplate"]
    o = x.read(xtext("CustomTemplate { 3; 7,8,9; }"), templates=reg).objects[0]
    assert o["Length"] == 3 and list(o["Values"]) == [7, 8, 9] and o["Values"].dtype == np.uint32
    with pytest.raises(XFileError):
        x.read(xtext("CustomTemplate { 3; 7,8; }"), templates=reg)
    with pytest.raises(XFileError, match="unknown template 'CustomTemplate'"):
        x.read(xtext("CustomTemplate { 3; 7,8,9; }"))  # not registered in a fresh registry
    assert "CustomTemplate" not in x.TemplateRegistry.standard()


# ----- T3.14 / T18 skins, T14 parser fixtures --------------------------------------------------------------------------
IDENT = ",".join(["1.0", "0.0", "0.0", "0.0", "0.0", "1.0", "0.0", "0.0", "0.0", "0.0", "1.0", "0.0", "0.0", "0.0", "0.0", "1.0"])
CUBE = "Mesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;; %s }"


def test_t3_14_t18_skin_detection():
    skinned = CUBE % ('XSkinMeshHeader { 2; 3; 1; } SkinWeights { "Bone"; 2; 0,1; 1.0,0.5; ' + IDENT + ";; }")
    (m,) = scene_from_xfile(x.read(xtext(skinned))).meshes
    assert m.is_skinned and m.skin.bone_names == ["Bone"]
    v, w = m.skin.bone_vertices(0)
    assert list(v) == [0, 1] and list(w) == [1.0, 0.5]
    np.testing.assert_array_equal(m.skin.offsets[0], np.eye(4))
    (m,) = scene_from_xfile(x.read(xtext(CUBE % ""))).meshes
    assert not m.is_skinned
    (m,) = scene_from_xfile(x.read(xtext(CUBE % "XSkinMeshHeader { 2; 3; 0; }"))).meshes
    assert not m.is_skinned  # a header without SkinWeights is static


def test_t14_book_fixtures():
    sw = (
        'SkinWeights { "Bip01_R_UpperArm"; 4; 0, 3449, 3429, 1738; 0.605239, 0.605239, 0.605239, 0.979129;'
        " -0.941743, -0.646748,  0.574719, 0.000000, -0.283133, -0.461979, -0.983825, 0.000000,"
        " 0.923060, -1.114919,  0.257891, 0.000000, -65.499557, 30.497688, 12.852692, 1.000000;; }"
    )
    o = x.read(xtext(sw)).objects[0]
    assert o["transformNodeName"] == "Bip01_R_UpperArm" and list(o["vertexIndices"]) == [0, 3449, 3429, 1738]
    np.testing.assert_allclose(o["weights"], [0.605239] * 3 + [0.979129], rtol=1e-7)
    np.testing.assert_allclose(o["matrixOffset"]["matrix"].reshape(4, 4)[3], [-65.499557, 30.497688, 12.852692, 1], rtol=1e-7)
    k = x.read(xtext("AnimationKey { 2; 1; 0; 3; 10, 20, 30;;; }")).objects[0]
    assert k["keys"][0]["time"] == 0 and list(k["keys"][0]["tfkeys"]["values"]) == [10, 20, 30]
    walk = (
        "Frame Bip01 { } Frame Bip01_LeftArm { }"
        f" AnimationSet Walk {{ Animation {{ {{Bip01}} AnimationKey {{ 4; 3; 0;16;{IDENT};;, 1000;16;{IDENT};;, 2000;16;{IDENT};;; }} }}"
        " Animation { {Bip01_LeftArm} AnimationKey { 0; 1; 0; 4; 1.00000, 0.000000, 0.00000, 0.000000;;; }"
        " AnimationKey { 1; 1; 0; %s;;; } AnimationKey { 2; 1; 0; 3; 0.000000, 0.00000, 0.000000;;; } } }"
    )
    good = scene_from_xfile(x.read(xtext(walk % "3; 1.000000, 1.00000, 1.000000")))
    s = good.animation_set("walk")
    assert s.name == "Walk" and s.length == 2000 and s.animations[0].key_counts()["matrix"] == 3
    # the book's printed sample declares 4 values but gives 3: an error, not silent misalignment
    with pytest.raises(XFileError):
        scene_from_xfile(x.read(xtext(walk % "4; 1.000000, 1.00000, 1.000000")))


def test_t10_rotation_key_convention():
    src = (
        "Frame B { FrameTransformMatrix { 0.1,0,0,0, 0,0,0.1,0, 0,-0.1,0,0, 0,0,0,1;; } }"
        " AnimationSet S { Animation { {B} AnimationKey { 0; 1; 0;4;-0.707107,0.707107,0,0;;; }"
        " AnimationKey { 1; 1; 0;3;0.1,0.1,0.1;;; } AnimationKey { 2; 1; 0;3;0,0,0;;; } } }"
    )
    xf = x.read(xtext(src))
    for conv, close in (("conjugate", True), ("book", False)):
        sc = scene_from_xfile(xf, rotation_keys=conv)
        a = sc.animation_sets[0].animations[0]
        m = mat4.scaling(a.scale.values[0]) @ mat4.rotation_quaternion(a.rotation.values[0]) @ mat4.translation(a.position.values[0])
        err = np.abs(m - sc.frames.local[0]).max()
        assert (err < 1e-6) if close else (err > 0.1), (conv, err)


def test_animation_options_and_ticks():
    src = "Frame F { } AnimTicksPerSecond { 4800; } AnimationSet A { Animation { AnimationOptions { 1; 0; } { F } AnimationKey { 2; 2; 0;3;0,0,0;;, 10;3;1,1,1;;; } } }"
    sc = scene_from_xfile(x.read(xtext(src)))
    a = sc.animation_sets[0]
    assert sc.ticks_per_second == 4800 and a.ticks_per_second == 4800
    assert a.animations[0].open_closed == 1 and a.animations[0].position_quality == 0
    sc2 = scene_from_xfile(x.read(xtext("Frame F { } AnimationSet A { Animation { {F} AnimationKey { 3; 1; 5;16;" + IDENT + ";;; } } }")), ticks_per_second=30)
    assert sc2.animation_sets[0].ticks_per_second == 30 and sc2.animation_sets[0].animations[0].key_counts()["matrix"] == 1


def test_unmatched_animation_is_reported_not_bound_to_root():
    src = "Frame Root { } Mesh Lonely { 1; 0;0;0;; 0; } AnimationSet A { Animation { { Lonely } AnimationKey { 2; 1; 0;3;1,2,3;;; } } Animation { AnimationKey { 2; 1; 0;3;1,2,3;;; } } }"
    sc = scene_from_xfile(x.read(xtext(src)))
    targets = [a.target for a in sc.animation_sets[0].animations]
    assert targets == ["Lonely", None]
    warnings = sc.extras["warnings"]
    assert any("'Lonely'" in w for w in warnings) and any("names no frame" in w for w in warnings)


def test_custom_objects_go_to_extras():
    src = CONTACTS + 'Frame F { ContactEntry Nested { "n"; "p"; 1; } } ContactEntry Top { "a"; "b"; 2; }'
    sc = scene_from_xfile(x.read(src.encode()))
    assert [o.name for o in sc.extras["ContactEntry"]] == ["Nested", "Top"]
    assert sc.templates == ["ContactEntry", "ClosedTemplate", "OpenTemplate", "RestrictedTemplate"]


def test_unknown_templates():
    with pytest.raises(XFileError, match="unknown template 'Mystery'"):
        x.read(xtext("Frame F { Mystery { 1; } }"))
    xf = x.read(xtext("Frame F { Mystery { 1; { F } } Frame G { } }"), skip_unknown=True)
    assert [o.name for o, *_ in xf.walk()] == ["F", "G"] and "Mystery" in xf.warnings[0]


def test_packed_data_layout():
    """GetData sizes of spec T3.2/T3.4/T3.13 and the route layout of T2.9."""
    xf = x.read(PYRAMID)
    assert len(xf.objects[0].packed()) == 12  # the file's DWORD Header
    std = x.read(xtext("Header { 1; 0; 1; }")).objects[0]
    assert len(std.packed()) == 8 and std.packed() == bytes([1, 0, 0, 0, 1, 0, 0, 0])
    assert len(xf.find("PyramidMesh").packed()) == 164
    assert len(xf.find("PyramidMesh").first("MeshMaterialList").packed()) == 32
    assert len(xf.find("Material0").packed()) == 44
    assert len(xf.find_all("FrameTransformMatrix")[0].packed()) == 64
    reg = x.TemplateRegistry.standard()
    reg.register("template CustomTemplate { <4c944580-9e9a-11cf-ab43-0120af71e433> DWORD Length; array DWORD Values[Length]; }")
    assert len(x.read(xtext("CustomTemplate { 3; 7,8,9; }"), templates=reg).objects[0].packed()) == 16
    route = x.read(xtext(
        "template Path { <F8569BED-53B6-4923-AF0B-59A09271D556> DWORD Type; Vector Start; Vector Point1; Vector Point2; Vector End; }\n"
        "template Route { <18AA1C92-16AB-47A3-B002-6178F9D2D12F> DWORD NumPaths; array Path Paths[NumPaths]; }\n"
        "Route MyRoute { 3; 0; -50.0;0.0;0.0;, 0.0;0.0;0.0;, 0.0;0.0;0.0;, -50.0;0.0;25.0;;,"
        " 1; -50;0;25;, 0;0;50;, 50;0;0;, 25;0;-50;;, 0; 25;0;-50;, 0;0;0;, 0;0;0;, -50;0;0;;; }"
    )).objects[0]
    data = route.packed()
    assert len(data) == 160 and np.frombuffer(data[:4], "<u4")[0] == 3
    np.testing.assert_array_equal(np.frombuffer(data[8:20], "<f4"), [-50, 0, 0])
    np.testing.assert_array_equal(np.frombuffer(data[44:56], "<f4"), [-50, 0, 25])
    strings: list[str] = []
    c = x.read((CONTACTS + 'ContactEntry J { "Jim Adams"; "(800) 555-1212"; 30; }').encode()).objects[0]
    assert c.packed(strings) == bytes([0, 0, 0, 0, 1, 0, 0, 0, 30, 0, 0, 0]) and strings == ["Jim Adams", "(800) 555-1212"]


def test_polygons_materials_and_referenced_materials():
    src = (
        'Material Red { 1;0;0;1;; 10; 1;1;1;; 0;0;0;; TextureFilename { "red.bmp"; } }\n'
        "Frame F { Mesh M { 6; 0;0;0;, 1;0;0;, 1;1;0;, 0;1;0;, 2;0;0;, 2;1;0;;"
        " 2; 4;0,1,2,3;, 5;1,4,5,2,3;;"
        " MeshMaterialList { 2; 2; 1, 0;; { Red } Material Blue { 0;0;1;1;; 0; 0;0;0;; 0;0;0;; } } } }"
    )
    (m,) = scene_from_xfile(x.read(xtext(src))).meshes
    assert [mt.name for mt in m.materials] == ["Red", "Blue"] and m.materials[0].texture == "red.bmp"
    np.testing.assert_array_equal(m.materials[0].diffuse, [1, 0, 0, 1])
    assert m.n_faces == 2 and m.n_triangles == 2 + 3
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 3]])
    np.testing.assert_array_equal(m.triangle_materials, [1, 1, 0, 0, 0])


def test_normals_with_own_indices_colors_and_duplication():
    src = (
        "Mesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;;"
        " MeshNormals { 2; 0;0;1;, 0;0;-1;; 1; 3;1,0,1;; }"
        " MeshTextureCoords { 3; 0;0;, 1;0;, 0;1;; }"
        " MeshVertexColors { 2; 0;1;0;0;1;;, 2;0;0;1;0.5;;; }"
        " VertexDuplicationIndices { 3; 2; 0, 1, 0; } }"
    )
    (m,) = scene_from_xfile(x.read(xtext(src))).meshes
    np.testing.assert_array_equal(m.normals, [[0, 0, 1], [0, 0, -1]])
    np.testing.assert_array_equal(m.face_normal_indices, [1, 0, 1])
    np.testing.assert_array_equal(m.uvs, [[0, 0], [1, 0], [0, 1]])
    np.testing.assert_array_equal(m.colors, [[1, 0, 0, 1], [1, 1, 1, 1], [0, 0, 1, 0.5]])
    assert list(m.duplication_indices) == [0, 1, 0] and m.n_original_vertices == 2
    ra = m.render_arrays()
    np.testing.assert_array_equal(ra.normals, [[0, 0, -1], [0, 0, 1], [0, 0, -1]])


def test_decldata_normals_and_uvs():
    import struct

    # FLOAT3 NORMAL at 0, FLOAT2 TEXCOORD0 at 12: 20 bytes per vertex
    verts = [((0, 0, 1), (0.25, 0.5)), ((0, 1, 0), (1, 0)), ((1, 0, 0), (0, 1))]
    words = np.frombuffer(b"".join(struct.pack("<3f2f", *n, *uv) for n, uv in verts), "<u4")
    src = (
        "Mesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;; DeclData { 2; 2;0;3;0;, 1;0;5;0;; "
        f"{len(words)}; " + ", ".join(str(int(w)) for w in words) + "; } }"
    )
    (m,) = scene_from_xfile(x.read(xtext(src))).meshes
    np.testing.assert_allclose(m.normals, [v[0] for v in verts])
    np.testing.assert_allclose(m.uvs, [v[1] for v in verts])
    np.testing.assert_array_equal(m.face_normal_indices, [0, 1, 2])


def test_fvfdata_cube_map_coordinates_are_not_uvs():
    from tests.conftest import shared_path

    scene = kinema.load(shared_path("corpus", "x", "dxsdk", "Direct3D", "PostProcess", "alley_skybox.x"))
    (m,) = scene.meshes
    assert m.n_vertices == 24 and m.uvs is None  # FVF 0x10100: one 3-D texture coordinate set
    assert m.materials[0].texture == "Light Probes\\\\uffizi_cross.dds"
    np.testing.assert_array_equal(m.materials[0].specular, [1, 1, 1])
