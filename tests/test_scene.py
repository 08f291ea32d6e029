"""Scene data model: hierarchies (spec ch01-03 T1.1–T1.3, ch04-06 T1), meshes, skins, assets."""

import math

import numpy as np
import pytest

from kinema import assets
from kinema.errors import InputError
from kinema.math import mat4
from kinema.scene import FrameHierarchy, Material, Mesh, Scene, Skin, local_to_model, triangulate


def tree():
    # root{A{A1}, B} in depth-first order
    names = ["root", "A", "A1", "B"]
    parents = [-1, 0, 1, 0]
    return FrameHierarchy(names, np.array(parents), mat4.identity(4))


def test_find_and_count_t1_1():
    f = tree()
    assert f.find("A1") == 2
    assert f.find("Z") is None
    assert f.find(None) is None
    assert len(f) == 4
    unnamed = FrameHierarchy(["", "x"], np.array([-1, 0]), mat4.identity(2))
    assert unnamed.find("") is None


def test_update_hierarchy_t1_2():
    f = FrameHierarchy(["root", "child", "sib"], np.array([-1, 0, -1]), np.stack([mat4.translation([1, 0, 0]), mat4.translation([0, 2, 0]), mat4.identity()]))
    m = f.model()
    np.testing.assert_allclose(m[1, 3, :3], [1, 2, 0])
    f.local[0] = mat4.rotation_z(math.pi / 2)
    f.local[1] = mat4.translation([1, 0, 0])
    np.testing.assert_allclose(f.model()[1, 3, :3], [0, 1, 0], atol=1e-12)
    shifted = f.model(root=mat4.translation([0, 0, 5]))
    np.testing.assert_allclose(shifted[:, 3, 2], [5, 5, 5])  # siblings of the root get M too


def test_chain_t1_ch04():
    f = FrameHierarchy(["root", "A", "B", "A2"], np.array([-1, 0, 1, 0]),
                       np.stack([mat4.translation([0, 10, 0]), mat4.rotation_z(math.pi / 2), mat4.translation([5, 0, 0]), mat4.identity()]))
    m = f.model()
    np.testing.assert_allclose(m[2, 3, :3], [0, 15, 0], atol=1e-12)
    np.testing.assert_allclose(m[3], mat4.translation([0, 10, 0]))  # sibling of A gets root's matrix
    m2 = f.model(root=mat4.translation([1, 2, 3]))
    np.testing.assert_allclose(m2[:, 3, :3] - m[:, 3, :3], np.tile([1, 2, 3], (4, 1)), atol=1e-12)


def test_local_to_model_batched_over_characters():
    f = tree()
    rng = np.random.default_rng(0)
    local = mat4.compose(rng.uniform(0.5, 2, (5, 4, 3)), np.tile([0, 0, 0, 1.0], (5, 4, 1)), rng.normal(size=(5, 4, 3)))
    batched = local_to_model(f.parents, local)
    for c in range(5):
        ref = np.empty((4, 4, 4))
        for i, p in enumerate(f.parents):
            ref[i] = local[c, i] if p < 0 else local[c, i] @ ref[p]
        np.testing.assert_allclose(batched[c], ref)


def test_hierarchy_rejects_bad_parent_order():
    with pytest.raises(InputError):
        FrameHierarchy(["a", "b"], np.array([1, -1]), mat4.identity(2))


def test_tree_text_and_subtree():
    f = tree()
    assert f.tree_text() == "root\n  A\n    A1\n  B"
    assert list(f.subtree(1)) == [1, 2]


def test_triangulate_polygons_of_any_size():
    tris, face, corners = triangulate([3, 4, 5], np.arange(12))
    assert tris.tolist() == [[0, 1, 2], [3, 4, 5], [3, 5, 6], [7, 8, 9], [7, 9, 10], [7, 10, 11]]
    assert face.tolist() == [0, 1, 1, 2, 2, 2]


def pyramid():
    v = [(0, 10, 0), (-10, 0, 10), (10, 0, 10), (-10, 0, -10), (10, 0, -10)]
    faces = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [2, 1, 4], [2, 4, 3]]
    return Mesh("PyramidMesh", v, [3] * 6, np.concatenate(faces))


def test_mesh_face_normals_t3_10():
    m = pyramid()
    p = m.positions[m.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(n[0], [0, 0.707107, 0.707107], atol=1e-6)
    np.testing.assert_allclose(n[4], [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(n[5], [0, 1, 0], atol=1e-9)
    # kinema's area-weighted vertex normals, worked by hand from the raw cross products:
    # vertex 1 sums (0,200,200) + (-200,0,-200) + (0,-400,0) = (-200,-200,0); the apex's four
    # side faces (0,200,200), (200,0,-200), (0,-200,200), (-200,0,-200) cancel (the book's
    # pyramid lists a diagonal), which gives a zero normal, not NaN.
    from kinema.scene.mesh import vertex_normals

    vn = vertex_normals(m.positions, m.triangles)
    np.testing.assert_allclose(vn[1], [-0.5 ** 0.5, -0.5 ** 0.5, 0], atol=1e-12)
    np.testing.assert_allclose(vn[0], [0, 0, 0], atol=1e-12)


def test_mesh_validation_errors():
    with pytest.raises(InputError, match="out of range"):
        Mesh("m", [(0, 0, 0)], [3], [0, 1, 2])
    with pytest.raises(InputError, match="corners"):
        Mesh("m", [(0, 0, 0)] * 3, [4], [0, 1, 2])


def test_render_arrays_split_by_normal_index():
    # A quad whose two triangles have different normals at the shared corners -> 6 render vertices.
    m = Mesh("q", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [3, 3], [0, 1, 2, 0, 2, 3],
             normals=[(0, 0, -1), (0, 0, 1)], face_normal_indices=[0, 0, 0, 1, 1, 1])
    r = m.render_arrays()
    assert len(r.positions) == 6
    np.testing.assert_allclose(r.positions[r.triangles], m.positions[m.triangles])
    same = Mesh("q", m.positions, [3, 3], [0, 1, 2, 0, 2, 3], normals=[(0, 0, -1)], face_normal_indices=[0] * 6)
    assert len(same.render_arrays().positions) == 4


def test_default_material_t1_6():
    m = Material("m", (0.5, 0.6, 0.7, 1.0))
    np.testing.assert_allclose(m.ambient, m.diffuse)
    d = pyramid().material_list()
    assert len(d) == 1 and d[0].texture is None
    np.testing.assert_allclose(d[0].diffuse, 1)
    np.testing.assert_allclose(d[0].specular, 0)
    assert Material("a", (1, 1, 1, 0.5)).is_transparent and not Material("b").is_transparent


def test_skin_packed_normalizes_and_reports():
    skin = Skin(["a", "b"], mat4.identity(2), vertex=[0, 1, 1, 2], bone=[0, 0, 1, 1], weight=[1.0, 0.3, 0.3, 1.0])
    idx, w, rep = skin.packed(4)
    assert idx.shape == (4, 2)
    np.testing.assert_allclose(w[1], [0.5, 0.5])
    assert rep.unnormalized == 1 and rep.unweighted == 1
    np.testing.assert_allclose(w[3], 0)
    idx1, w1, rep1 = skin.packed(4, max_influences=1)
    assert rep1.dropped_influences == 1 and w1[1, 0] == 1.0


def test_builtin_character_meets_the_foundation_bar():
    s = assets.character()
    assert len(s.frames) >= 16
    mesh = s.meshes[0]
    assert mesh.is_skinned and mesh.skin.n_bones >= 15
    assert len(s.animation_sets) >= 2
    assert {a.name for a in s.animation_sets} >= {"walk", "wave"}
    for a in s.animation_sets:
        for anim in a.animations:
            assert s.frames.find(anim.target) is not None, anim.target
    # Bind pose: offsets are the inverses of the bones' rest model matrices.
    model = s.frames.model()
    for b, name in enumerate(mesh.skin.bone_names):
        np.testing.assert_allclose(mesh.skin.offsets[b] @ model[s.frames.find(name)], np.eye(4), atol=1e-12)
    _, _, rep = mesh.skin.packed(mesh.n_vertices)
    assert rep.unnormalized == 0 and rep.unweighted == 0
    # Every face is wound clockwise-outward: with D3D's face normal cross(p1-p0, p2-p0), each
    # connected part (a closed limb shell) has a positive signed volume, sum p0.(p1 x p2) / 6
    # (an inward-wound part would have a negative one).
    tri = mesh.triangles
    parent = np.arange(mesh.n_vertices)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for t0, t1, t2 in tri:
        for u, v in ((t0, t1), (t1, t2)):
            ru, rv = root(u), root(v)
            if ru != rv:
                parent[ru] = rv
    part = np.array([root(i) for i in tri[:, 0]])
    p = mesh.positions[tri]
    vol = np.einsum("fk,fk->f", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6.0
    volumes = np.bincount(np.unique(part, return_inverse=True)[1], weights=vol)
    assert len(volumes) >= 10 and (volumes > 0).all(), f"parts with inward winding: {np.flatnonzero(volumes <= 0)}"


def test_stage_has_ground_and_textured_prop():
    s = assets.stage()
    names = [m.name for m in s.meshes]
    assert "Ground" in names and "Crate" in names
    crate = s.meshes[names.index("Crate")]
    assert crate.materials[0].image is not None and crate.uvs is not None
    lo, hi = s.bounds()
    assert hi[1] > 1.7 and lo[1] < 0.01
    assert isinstance(s, Scene)


def test_load_names_the_file_in_every_input_error(tmp_path, monkeypatch):
    import struct

    import kinema
    from kinema.errors import InputError
    from kinema.scene import from_ms3d

    with pytest.raises(InputError, match="no such file") as ei:
        kinema.load(tmp_path / "missing.ms3d")
    assert ei.value.path == tmp_path / "missing.ms3d"
    with pytest.raises(FileNotFoundError) as fe:  # still what Python code expects of a missing file
        kinema.load(tmp_path / "missing.x")
    assert str(fe.value) == f"{tmp_path / 'missing.x'}: no such file"
    assert fe.value.errno == 2 and fe.value.filename == str(tmp_path / "missing.x")
    p = tmp_path / "empty_model.ms3d"
    p.write_bytes(b"MS3D000000" + struct.pack("<i4HffiH", 4, 0, 0, 0, 0, 24.0, 0.0, 0, 0))
    assert kinema.load(p).meshes[0].n_vertices == 0

    def builder_error(*a, **k):  # an error raised below the reader (a Mesh, a KeyTrack) names no file
        raise InputError("mesh 'm': face index out of range 0..2")

    monkeypatch.setattr(from_ms3d, "scene_from_ms3d", builder_error)
    with pytest.raises(InputError, match=r"empty_model.ms3d: mesh 'm': face index out of range") as ei:
        kinema.load(p)
    assert ei.value.path == p
