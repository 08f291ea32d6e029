"""The ClothMasses / ClothSprings templates (spec §2.10, §6 item 22): exact GUIDs, the book's parser
rules, and round trips through all four encodings."""

import tempfile
from pathlib import Path

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.io import x as xio
from kinema.physics import xcloth
from kinema.physics.cloth import Cloth
from tests.conftest import shared_path

EXAMPLE = b"""xof 0303txt 0032
template ClothMasses {
   <F5AD0F93-9BF2-4bcf-B7CF-D68CD6B54156>
   DWORD NumPoints; // # of point mass values
   array FLOAT Mass[NumPoints]; // mass values
}
template ClothSprings {
    <8C08B088-728E-46c8-BE87-72672B81DB11>
   DWORD NumSprings;  // # of springs to load
   DWORD NumVertices; // NumSprings * 2
   array DWORD Vertex[NumVertices]; // spring points to use
}
Frame Holder {
ClothMasses {
   6;
   1.0, 0.0, 0.0, 1.0, 1.0, 1.0;
}
}
ClothSprings {
   3;
   6;
   0,1,
   1,2,
   2,0;
}
"""


def _six_point_cloth():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    faces = np.array([[0, 1, 2], [1, 3, 2], [1, 4, 3], [4, 5, 3]])
    return Cloth.from_arrays(pos, faces, springs="edges", solver="book")


def test_guids_are_the_define_guid_bytes():
    g = xcloth.CLOTH_MASSES_GUID
    assert (g.time_low, g.time_mid, g.time_hi_version) == (0xF5AD0F93, 0x9BF2, 0x4BCF)
    assert g.bytes[8:] == bytes([0xB7, 0xCF, 0xD6, 0x8C, 0xD6, 0xB5, 0x41, 0x56])
    s = xcloth.CLOTH_SPRINGS_GUID
    assert (s.time_low, s.time_mid, s.time_hi_version) == (0x8C08B088, 0x728E, 0x46C8)
    assert s.bytes[8:] == bytes([0xBE, 0x87, 0x72, 0x67, 0x2B, 0x81, 0xDB, 0x11])
    reg = xio.TemplateRegistry.standard()
    assert reg["ClothMasses"].guid == g and reg["ClothSprings"].guid == s
    # the binary encoding stores the template GUID as Data1..Data3 little-endian, then Data4
    raw = xcloth.write_cloth([1.0], None, format="bin")
    assert bytes([0x93, 0x0F, 0xAD, 0xF5, 0xF2, 0x9B, 0xCF, 0x4B, 0xB7, 0xCF, 0xD6, 0x8C, 0xD6, 0xB5, 0x41, 0x56]) in raw


def test_example_applied_like_the_book_parser():
    data = xcloth.read_cloth(EXAMPLE)  # masses nested in a frame: found anyway
    c = _six_point_cloth()
    assert len(c.springs) == 9
    c.apply_xcloth(*data)
    assert c.pinned.tolist() == [False, True, True, False, False, False]
    assert len(c.springs) == 3  # replaced the 9 edge springs
    assert c.book_springs().tolist() == [[2, 0], [1, 2], [0, 1]]  # the book's list order (head insertion)
    assert np.all(c.ks == 8.0) and np.all(c.kd == 0.5)
    assert np.allclose(c.rest, [1.0, np.sqrt(2.0), 1.0])
    # a count that does not match the points is ignored (CD)
    c2 = _six_point_cloth()
    c2.apply_xcloth(np.zeros(5), None)
    assert not c2.pinned.any() and len(c2.springs) == 9


def test_bad_cloth_data_is_an_error():
    with pytest.raises(InputError, match="more values"):  # the .X reader: 6 indices for NumVertices 4
        xcloth.read_cloth(EXAMPLE.replace(b"   3;\n   6;", b"   3;\n   4;"))
    bad = EXAMPLE.replace(b"   3;\n   6;\n   0,1,\n   1,2,\n   2,0;", b"   3;\n   4;\n   0,1,\n   1,2;")
    with pytest.raises(InputError, match="NumVertices must be 2"):
        xcloth.read_cloth(bad)
    c = _six_point_cloth()
    with pytest.raises(InputError, match="out of range"):
        c.apply_xcloth(None, [[0, 9]])


@pytest.mark.parametrize("fmt", ["txt", "bin", "tzip", "bzip"])
@pytest.mark.parametrize("float_size", [32, 64])
def test_round_trip_every_encoding(fmt, float_size):
    m = np.array([0.0, 0.5, 1.0, 2.25, 0.0, 1.0])
    s = np.array([[0, 1], [1, 2], [2, 0], [5, 3]])
    raw = xcloth.write_cloth(m, s, format=fmt, float_size=float_size)
    assert xio.read(raw).format == fmt
    back = xcloth.read_cloth(raw)
    assert np.array_equal(back.masses, m) and np.array_equal(back.springs, s)
    # and again from what was read: byte-identical
    raw2 = xcloth.write_cloth(back.masses, back.springs, format=fmt, float_size=float_size)
    assert raw2 == raw


def test_write_refuses_to_overwrite():
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.x"
        xcloth.write_cloth([1.0], None, p)
        with pytest.raises(InputError, match="exists"):
            xcloth.write_cloth([1.0], None, p)
        xcloth.write_cloth([2.0], None, p, force=True)
        assert xcloth.read_cloth(p).masses.tolist() == [2.0]


@pytest.mark.shared
@pytest.mark.parametrize("fmt", ["txt", "bin", "tzip", "bzip"])
def test_cape_round_trip_through_the_scene(fmt):
    from kinema import load
    from kinema.scene.to_x import save_x

    path = shared_path("book", "cd", "Chap13", "Data", "cape.X")
    scene = load(path)
    data = xcloth.cloth_from_scene(scene)
    assert len(data.masses) == 36 and data.springs is None
    assert np.flatnonzero(data.masses == 0).tolist() == [0, 1, 2, 3, 4, 5, 6, 11]  # the cape's collar
    raw = save_x(scene, None, format=fmt)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"cape.{fmt}.x"
        p.write_bytes(raw)
        again = load(p)
    back = xcloth.cloth_from_scene(again)
    assert np.array_equal(back.masses, data.masses)
    c1 = Cloth.from_mesh(scene.meshes[0], xcloth=data, solver="book")
    c2 = Cloth.from_mesh(again.meshes[0], xcloth=back, solver="book")
    assert np.allclose(c1.x0, c2.x0, atol=1e-4) and np.array_equal(c1.springs, c2.springs)
    assert np.array_equal(c1.mass, c2.mass)
