"""The book's tiny.x (CD Chap04) loads into the scene the other chapters need (spec ch04-06 §5)."""

import numpy as np
import pytest

import kinema
from tests.conftest import shared_path


@pytest.fixture(scope="module")
def tiny():
    return kinema.load(shared_path("book", "cd", "Chap04", "Data", "tiny.x"))


def test_frames(tiny):
    f = tiny.frames
    assert len(f) == 48 and f.names[0] == "Scene_Root" and f.parents[0] == -1
    assert f.names[1] == "body" and f.parents[1] == 0
    assert f.names[2] == "" and f.parents[2] == 1  # the unnamed frame holding the mesh
    assert f.names[f.parents[f.find("Bip01")]] == "Box01"
    # FrameTransformMatrix of 'body' as written (row-vector, translation in row 3)
    np.testing.assert_allclose(f.local[1][3], [0.135977, 2.027985, 133.967667, 1.0], atol=1e-6)
    np.testing.assert_allclose(f.local[1][1], [0.0, 0.0, 1.123165, 0.0], atol=1e-6)


def test_skinned_mesh(tiny):
    (m,) = tiny.meshes
    assert m.frame == 2
    assert m.n_vertices == 4432 and m.n_faces == 6841 and m.n_triangles == 6841
    np.testing.assert_allclose(m.positions[0], [-34.720058, -12.484819, 48.088928], atol=1e-5)
    assert m.normals is not None and m.face_normal_indices.shape == (3 * 6841,)
    assert m.uvs.shape == (4432, 2)
    assert len(m.materials) == 1 and m.materials[0].texture == "Tiny_skin.bmp"
    assert m.materials[0].texture_path is not None and m.materials[0].texture_path.name == "Tiny_skin.bmp"
    sk = m.skin
    assert sk.n_bones == 35 and sk.max_weights_per_vertex == 2 and sk.max_weights_per_face == 4
    b = sk.bone_names.index("Bip01_R_UpperArm")
    v, w = sk.bone_vertices(b)
    assert len(v) == 156 and list(v[:4]) == [0, 3449, 3429, 3427]
    assert m.duplication_indices is not None and len(m.duplication_indices) == 4432


def test_animation(tiny):
    (s,) = tiny.animation_sets
    assert s.name is None and len(s.animations) == 47 and s.length == 4960
    assert s.ticks_per_second is None  # tiny.x has no AnimTicksPerSecond
    counts = sorted(a.key_counts()["matrix"] for a in s.animations)
    assert counts == [2, 2] + [62] * 45
    a = s.find("Box01")
    assert a.matrix.values.shape == (62, 4, 4) and a.matrix.times[1] == 80
    # spec ch04-06 §5.10: Box01's key translation goes (-88.70, -245.95, 351.63) -> (... 360.08)
    np.testing.assert_allclose(a.matrix.values[0][3, :3], [-88.70, -245.95, 351.63], atol=0.01)
    np.testing.assert_allclose(a.matrix.values[1][3, 2], 360.08, atol=0.01)
    assert "warnings" not in tiny.extras
