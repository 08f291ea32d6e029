"""The reader's one-pass array paths (take_run, walk_counted) agree with the element-by-element
meaning of the file, including their edge cases, and hand bad tokens to the located errors."""

import numpy as np
import pytest

from kinema.errors import XFileError
from kinema.io import x
from tests.x.test_bad_input import _bin, floats, ints, name, tok

TXT = b"xof 0303txt 0032\n"


def test_long_faces_overflow_the_first_buffer():
    # one 100-gon and one triangle: 103 indices for 2 faces (more than 16 a face: the retry path)
    idx = list(range(100))
    faces = b"2; 100; " + b",".join(b"%d" % i for i in idx) + b";, 3; 0,1,2;;"
    verts = b"".join(b"%d;0;0;%s" % (i, b";" if i == 99 else b",") for i in range(100))
    m = x.read(TXT + b"Mesh { 100; " + verts + b" " + faces + b" }").objects[0]
    col = m["faces"]["faceVertexIndices"]
    assert m["faces"]["nFaceVertexIndices"].tolist() == [100, 3]
    assert col.flat.tolist() == idx + [0, 1, 2] and col.offsets.tolist() == [0, 100, 103]
    assert col.flat.dtype == np.uint32 and m["vertices"].numeric().shape == (100, 3)


def test_animation_keys_in_one_pass():
    src = TXT + b"AnimationKey { 4; 2; 0; 16; 1,0,0,0, 0,1,0,0, 0,0,1,0, 1,2,3,1;;, 160; 16; 2,0,0,0, 0,2,0,0, 0,0,2,0, 0,0,0,1;;; }"
    k = x.read(src).objects[0]["keys"]
    assert k["time"].tolist() == [0, 160] and k["time"].dtype == np.uint32
    v = k["tfkeys"]["values"]
    assert v.flat.dtype == np.float32 and v.flat.reshape(2, 16)[0, 12:15].tolist() == [1, 2, 3]
    assert k["tfkeys"]["nValues"].tolist() == [16, 16]


@pytest.mark.parametrize(
    "body, message",
    [
        (b"Mesh { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3; 0,1,-2;; }", "out of range"),  # a negative DWORD in a face
        (b"Mesh { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3; 0,1 2;; }", "separator"),  # a missing separator in a face
        (b"Mesh { 3; 0;0;0;, 1;0;x;, 0;1;0;; 1; 3; 0,1,2;; }", "bad value"),  # a name among the vertices
        (b"AnimationKey { 0; 1; 0; 4; 1,0,0;;; }", "bad"),  # a key short of its values
        (b"MeshMaterialList { 1; 2; 0, 4294967296;; }", "out of range"),  # a DWORD past 2^32 - 1
    ],
)
def test_bad_tokens_still_get_located_errors(body, message):
    with pytest.raises(XFileError, match=message) as ei:
        x.read(TXT + body)
    assert ei.value.line == 2 and ei.value.column is not None


def test_binary_arrays_straight_from_lists_and_across_them():
    # 40 vertices: long enough (>= 64 values) for take_list, which reads a list's bytes directly
    want = (np.arange(120, dtype=np.float32).reshape(40, 3) * np.float32(0.1)).astype(np.float32)
    vals = want.reshape(-1).tolist()
    faces = ints(1, 3, 0, 1, 2)
    one = _bin(name("Mesh"), tok(10), ints(40), floats(*vals), faces, tok(11))
    split = _bin(name("Mesh"), tok(10), ints(40), floats(*vals[:50]), floats(*vals[50:]), faces, tok(11))
    as_ints = _bin(name("Mesh"), tok(10), ints(40, *range(120)), faces, tok(11))  # FLOATs given as integers
    for data in (one, split):
        v = x.read(data).objects[0]["vertices"].numeric()
        assert v.dtype == np.float32 and np.array_equal(v, want)
    assert np.array_equal(x.read(as_ints).objects[0]["vertices"].numeric(), np.arange(120).reshape(40, 3))
    assert x.read(one).objects[0]["faces"]["faceVertexIndices"].flat.tolist() == [0, 1, 2]
    # ';' after the vertex list is a bad separator on its last value (Wine's rule), located
    bad = _bin(name("Mesh"), tok(10), ints(40), floats(*vals), tok(20), faces, tok(11))
    with pytest.raises(XFileError, match="bad separator") as ei:
        x.read(bad)
    assert ei.value.offset == 16 + 10 + 2 + 10 + 6 + 119 * 4
