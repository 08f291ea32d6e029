"""MS3D parsing and conversion: T16, MeshConv fixes, bounds checks, the corpus files."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import kinema
from kinema.anim import SceneAnimator
from kinema.errors import FormatError, InputError
from kinema.io.ms3d import parse_ms3d
from kinema.math import mat4
from kinema.scene.from_ms3d import scene_from_ms3d

from conftest import shared_path


def _name(s: str, n: int = 32) -> bytes:
    return s.encode().ljust(n, b"\0")


def build(vertices, triangles, groups=None, materials=(), joints=(), fps=24.0, frames=30, version=4, tail=b"") -> bytes:
    """Write an .ms3d file by hand (struct, independent of kinema's dtypes).

    vertices: [(pos, bone)], triangles: [(idx3, normals3x3, u3, v3, group)],
    groups: [(name, tri_list, material)], joints: [(name, parent, rot, pos, rotkeys, poskeys)].
    """
    out = b"MS3D000000" + struct.pack("<i", version)
    out += struct.pack("<H", len(vertices))
    for pos, bone in vertices:
        out += struct.pack("<B3fbB", 0, *pos, bone, 1)
    out += struct.pack("<H", len(triangles))
    for idx, nrm, u, v, g in triangles:
        out += struct.pack("<H3H9f3f3fBB", 0, *idx, *np.ravel(nrm), *u, *v, 1, g)
    groups = groups if groups is not None else [("g", list(range(len(triangles))), -1 if not materials else 0)]
    out += struct.pack("<H", len(groups))
    for name, tris, mat in groups:
        out += struct.pack("<B", 0) + _name(name) + struct.pack("<H", len(tris)) + struct.pack(f"<{len(tris)}H", *tris) + struct.pack("<b", mat)
    out += struct.pack("<H", len(materials))
    for name, diffuse, tex in materials:
        out += _name(name) + struct.pack("<16f", *(0.2,) * 4, *diffuse, *(0.0,) * 8) + struct.pack("<ffb", 10.0, 1.0, 0) + _name(tex, 128) + _name("", 128)
    out += struct.pack("<ffi", fps, 0.0, frames)
    out += struct.pack("<H", len(joints))
    for name, parent, rot, pos, rk, pk in joints:
        out += struct.pack("<B", 0) + _name(name) + _name(parent) + struct.pack("<6fHH", *rot, *pos, len(rk), len(pk))
        for t, v in rk:
            out += struct.pack("<4f", t, *v)
        for t, v in pk:
            out += struct.pack("<4f", t, *v)
    return out + tail


N0 = [[0, 0, 1]] * 3
TRI = ((0, 1, 2), N0, (0, 1, 0), (0, 0, 1), 0)


def _t16_file(rot_keys=((1 / 24, (0, 0, 0)), (2 / 24, (0, 0.5, 0)))):
    verts = [((1, 2, 3), 0), ((4, 5, 6), 0), ((7, 8, 9), 0)]
    joints = [("j", "", (0, 0, 0), (1, 2, 3), list(rot_keys), [])]
    return build(verts, [TRI], joints=joints)


def test_t16_positions_winding_joint_and_key_ticks():
    f = parse_ms3d(_t16_file())
    sc = scene_from_ms3d(f)
    m = sc.meshes[0]
    np.testing.assert_allclose(m.positions, [[1, 2, -3], [4, 5, -6], [7, 8, -9]])
    np.testing.assert_array_equal(m.face_indices, [0, 2, 1])
    np.testing.assert_allclose(sc.frames.local[0], mat4.translation([1, 2, -3]))
    np.testing.assert_allclose(m.skin.offsets[0], mat4.translation([-1, -2, 3]), atol=1e-12)
    anim = sc.animation_sets[0].animations[0]
    np.testing.assert_array_equal(anim.rotation.times, [0, 1])
    assert sc.animation_sets[0].ticks_per_second == 24 and sc.animation_sets[0].length == 1

def test_winding_follows_handedness():
    # a counter-clockwise RH triangle facing +z; converted it must be clockwise seen from its normal (LH)
    verts = [((0, 0, 0), -1), ((1, 0, 0), -1), ((0, 1, 0), -1)]
    m = scene_from_ms3d(parse_ms3d(build(verts, [TRI]))).meshes[0]
    p = m.positions[m.triangles[0]]
    n = np.cross(p[1] - p[0], p[2] - p[0])  # what kinema.scene.vertex_normals takes as the front (LH, clockwise)
    np.testing.assert_allclose(m.normals, [[0, 0, -1]] * 3)
    assert np.dot(n, m.normals[0]) > 0


def _quad(second_normal=(0, 0, 1), second_uv=0.0):
    """Two triangles sharing corners 0 and 2; the second's shared corners may differ."""
    verts = [((0, 0, 0), -1), ((1, 0, 0), -1), ((1, 1, 0), -1), ((0, 1, 0), -1)]
    n2 = [second_normal, second_normal, [0, 0, 1]]
    t1 = ((0, 1, 2), N0, (0, 1, 1), (0, 0, 1), 0)
    t2 = ((0, 2, 3), n2, (0 + second_uv, 1 + second_uv, 0), (0, 1, 1), 0)
    return parse_ms3d(build(verts, [t1, t2]))


def test_t16_duplicate_corners_collapse():
    assert scene_from_ms3d(_quad()).meshes[0].n_vertices == 4
    assert scene_from_ms3d(_quad(second_normal=(0, 1, 0))).meshes[0].n_vertices == 6
    assert scene_from_ms3d(_quad(second_uv=0.5)).meshes[0].n_vertices == 6
    m = scene_from_ms3d(_quad(second_normal=(0, 1, 0), second_uv=0.5)).meshes[0]
    assert m.n_vertices == 6 and m.skin is None


def test_rotation_keys_conjugation_free_and_relative_to_bind():
    # bind rotation 90° about MilkShape Z; key rotation 90° about Z: total 180° about Z (LH: Z flips, angle keeps)
    joints = [("j", "", (0, 0, np.pi / 2), (0, 0, 0), [(1 / 24, (0, 0, np.pi / 2))], [(1 / 24, (1, 0, 0))])]
    f = parse_ms3d(build([((1, 0, 0), 0)] * 3, [TRI], joints=joints))
    anim = SceneAnimator(scene_from_ms3d(f), dtype=np.float64)
    loc = anim.evaluate_ticks(0).local[0]
    np.testing.assert_allclose(loc[:3, :3], mat4.rotation_z(np.pi)[:3, :3], atol=1e-6)
    # MilkShape viewer: translation = bind rotation applied to the key (1,0,0) -> (0,1,0)
    np.testing.assert_allclose(loc[3, :3], [0, 1, 0], atol=1e-6)
    a2 = SceneAnimator(scene_from_ms3d(f, position_keys="assimp"))
    np.testing.assert_allclose(a2.evaluate_ticks(0).local[0, 3, :3], [1, 0, 0], atol=1e-6)


def test_multiple_roots_unequal_key_counts_and_hierarchy():
    joints = [
        ("a", "", (0, 0, 0), (0, 1, 0), [(1 / 24, (0, 0, 0)), (3 / 24, (0, 0, 0))], [(2 / 24, (0, 0, 0))]),
        ("b", "", (0, 0, 0), (5, 0, 0), [], []),
        ("c", "A", (0, 0, 0), (0, 2, 0), [], [(1 / 24, (0, 0, 1))]),  # parent found case-insensitively
    ]
    sc = scene_from_ms3d(parse_ms3d(build([((0, 0, 0), 2)] * 3, [TRI], joints=joints)))
    assert sc.frames.names == ["a", "c", "b"]
    np.testing.assert_array_equal(sc.frames.parents, [-1, 0, -1])
    a = sc.animation_sets[0]
    assert [x.target for x in a.animations] == ["a", "c"]
    np.testing.assert_array_equal(a.animations[0].rotation.times, [0, 2])
    np.testing.assert_array_equal(a.animations[0].position.times, [1])
    np.testing.assert_allclose(a.animations[1].position.values, [[0, 2, -1]])  # rotation-free bind
    assert a.length == 2


def test_materials_default_and_texture_names(tmp_path):
    mats = [("skin", (1, 0.5, 0.25, 1), ".\\tex\\face.bmp")]
    verts = [((0, 0, 0), -1)] * 3
    data = build(verts, [TRI, TRI], groups=[("a", [0], 0), ("b", [1], -1)], materials=mats)
    data = data[:0] + data
    f = parse_ms3d(data)
    # triangle group ids in TRI are 0: point the second at group 1
    f.triangles["group"][1] = 1
    m = scene_from_ms3d(f).meshes[0]
    assert m.materials[0].texture == "face.bmp" and m.materials[0].name == "skin"
    np.testing.assert_allclose(m.materials[0].diffuse, [1, 0.5, 0.25, 1])
    assert m.materials[1].name == "default" and list(m.face_materials) == [0, 1]
    assert len(m.materials[0].specular) == 3 and len(m.materials[0].emissive) == 3


@pytest.mark.parametrize(
    "cut,message",
    [(5, "truncated"), (20, "truncated"), (60, "truncated")],
)
def test_truncated_files_raise_format_error(cut, message):
    data = _t16_file()
    with pytest.raises(FormatError, match=message) as e:
        parse_ms3d(data[:cut])
    assert e.value.offset is not None


def test_bad_header_version_and_indices():
    with pytest.raises(FormatError, match="not a MilkShape"):
        parse_ms3d(b"MS3D000001" + bytes(10))
    with pytest.raises(FormatError, match="version"):
        parse_ms3d(b"MS3D000000" + struct.pack("<i", 7) + bytes(10))
    bad_tri = ((0, 1, 9), N0, (0, 0, 0), (0, 0, 0), 0)
    with pytest.raises(FormatError, match="vertex 9"):
        parse_ms3d(build([((0, 0, 0), -1)] * 3, [bad_tri]))
    with pytest.raises(FormatError, match="material"):
        parse_ms3d(build([((0, 0, 0), -1)] * 3, [TRI], groups=[("g", [0], 3)]))
    with pytest.raises(FormatError, match="joint"):
        parse_ms3d(build([((0, 0, 0), 4)] * 3, [TRI]))


def test_fuzzed_bytes_never_crash():
    rng = np.random.default_rng(0)
    base = bytearray(_t16_file())
    for _ in range(300):
        b = bytearray(base)
        for i in rng.integers(14, len(b), 4):
            b[int(i)] = int(rng.integers(0, 256))
        try:
            scene_from_ms3d(parse_ms3d(bytes(b)))
        except InputError:
            pass


def test_names_become_valid_x_names_and_stay_unique():
    joints = [("a b", "", (0, 0, 0), (0, 0, 0), [], []), ("a_b", "a b", (0, 0, 0), (1, 0, 0), [], [])]
    sc = scene_from_ms3d(parse_ms3d(build([((0, 0, 0), 1)] * 3, [TRI], joints=joints)))
    assert sc.frames.names == ["a_b", "a_b_2"] and sc.meshes[0].skin.bone_names == ["a_b_2"]
    assert scene_from_ms3d(parse_ms3d(build([((0, 0, 0), 1)] * 3, [TRI], joints=joints)), names="file").frames.names == ["a b", "a_b"]


def test_milkshape_18_extra_weights():
    # vertex extras sub-version 2: boneIds[3], weights[3] (percent), extra uint32
    verts = [((1, 0, 0), 0)] * 3
    joints = [("a", "", (0, 0, 0), (0, 0, 0), [], []), ("b", "", (0, 0, 0), (0, 1, 0), [], [])]
    tail = struct.pack("<i", 1) + struct.pack("<III", 0, 0, 0) + struct.pack("<i", 0)  # no comments
    tail += struct.pack("<i", 2) + (struct.pack("<3b3BI", 1, -1, -1, 25, 0, 0, 0)) * 3
    f = parse_ms3d(build(verts, [TRI], joints=joints, tail=tail))
    assert f.vertex_extra_version == 2
    sk = scene_from_ms3d(f).meshes[0].skin
    v, w = sk.bone_vertices(0)
    np.testing.assert_allclose(w, 0.25)
    v, w = sk.bone_vertices(1)
    np.testing.assert_allclose(w, 0.75)


@pytest.mark.shared
def test_corpus_files_load():
    base = shared_path("corpus", "ms3d")
    human = kinema.load(base / "h3dview" / "human.ms3d")
    assert len(human.frames) == 48 and human.meshes[0].skin.n_bones == 25
    assert len(human.meshes[0].materials) == 4 and human.meshes[0].materials[0].texture == "chest2.bmp"
    assert human.animation_sets[0].ticks_per_second == 24
    assert "Bip01_Footsteps" in human.frames.names and "Bip01_Footsteps" in [a.target for a in human.animation_sets[0].animations]
    raw = kinema.load(base / "h3dview" / "human.ms3d", names="file")
    assert "Bip01 Footsteps" in raw.frames.names
    jeep = kinema.load(base / "assimp" / "jeep1.ms3d")
    assert not jeep.animation_sets and jeep.meshes[0].skin is None and jeep.meshes[0].n_triangles == 2032
    spheres = kinema.load(base / "assimp" / "twospheres_withmats.ms3d")
    assert sorted(set(spheres.meshes[0].face_materials.tolist())) == [0, 1]


# -- found by the format fuzz (tests/fuzz/formats.py): non-finite floats were loaded as they were


@pytest.mark.parametrize("where, expected_offset, what", [
    ("position", 16, "vertex 0 has a non-finite position"),
    ("normal", 16 + 3 * 15 + 2, "triangle 0 has a non-finite normals"),
    ("key", None, "joint 0 rotation key 1 has a non-finite time"),
])
def test_non_finite_floats_are_format_errors_with_offsets(where, expected_offset, what):
    nan = float("nan")
    verts = [((nan if where == "position" else 1, 2, 3), 0), ((4, 5, 6), 0), ((7, 8, 9), 0)]
    nrm = [[0, 0, 1], [0, nan, 1], [0, 0, 1]] if where == "normal" else N0
    keys = ((1 / 24, (0, 0, 0)), (nan, (0, 0.5, 0))) if where == "key" else ((1 / 24, (0, 0, 0)),)
    data = build(verts, [((0, 1, 2), nrm, (0, 1, 0), (0, 0, 1), 0)], joints=[("j", "", (0, 0, 0), (1, 2, 3), list(keys), [])])
    with pytest.raises(FormatError, match=what) as ei:
        parse_ms3d(data, "bad.ms3d")
    assert ei.value.path.name == "bad.ms3d" and ei.value.offset is not None
    if expected_offset is not None:
        assert ei.value.offset == expected_offset


def test_infinite_fps_and_bad_references_have_offsets():
    verts = [((1, 2, 3), 0), ((4, 5, 6), 0), ((7, 8, 9), 0)]
    with pytest.raises(FormatError, match="animation fps is inf"):
        parse_ms3d(build(verts, [TRI], joints=[("j", "", (0, 0, 0), (0, 0, 0), [], [])], fps=float("inf")))
    with pytest.raises(FormatError, match="vertex 1 refers to joint 3 of 1") as ei:
        parse_ms3d(build([((1, 2, 3), 0), ((4, 5, 6), 3), ((7, 8, 9), 0)], [TRI], joints=[("j", "", (0, 0, 0), (0, 0, 0), [], [])]))
    assert ei.value.offset == 16 + 15 + 13
    with pytest.raises(FormatError, match="refers to material 2 of 0") as ei:
        parse_ms3d(build(verts, [TRI], groups=[("g", [0], 2)]))
    assert ei.value.offset is not None
