"""The DX6 ``Boolean`` (DWORD, GUID 537DA6A0-...) and the documented array form of
``MeshFaceWraps`` (GUID ED1EC5C0-...), declared by a file, read with the values the file holds;
the standard forms (WORD ``Boolean``, one ``Boolean2d``) without a declaration (spec ch01-03
§templates, items on Boolean and MeshFaceWraps). Values are the hand-written ones below."""

from __future__ import annotations

import numpy as np

import kinema
from kinema.io import x

MESH = b"""Mesh M { 4; 0;0;0;, 1;0;0;, 0;1;0;, 1;1;0;; 2; 3;0,1,2;, 3;1,3,2;;
  MeshFaceWraps { 2; 1;0;, 0;1;; }
}
"""
DX6 = b"""xof 0303txt 0032
template Boolean { <537DA6A0-CA37-11d0-941C-0080C80CFA7B> DWORD truefalse; }
template MeshFaceWraps { <ED1EC5C0-C0A8-11D0-941C-0080C80CFA7B> DWORD nFaceWrapValues; array Boolean2d faceWrapValues[nFaceWrapValues]; }
""" + MESH


def _wraps(xf: x.XFile):
    (fw,) = [c for c in xf.objects[0].children if getattr(c, "template", None) is not None and c.template.name == "MeshFaceWraps"]
    return fw


def _uv(values) -> list[tuple[int, int]]:
    u = np.asarray(values["u"]["truefalse"]).reshape(-1)
    v = np.asarray(values["v"]["truefalse"]).reshape(-1)
    return [(int(a), int(b)) for a, b in zip(u, v)]


def test_dx6_boolean_and_array_mesh_face_wraps_read_their_values():
    xf = x.read(DX6)
    fw = _wraps(xf)
    assert fw.template.guid is not None and str(fw.template.guid).upper().startswith("ED1EC5C0")
    assert xf.templates["Boolean"].members[0].type == "DWORD"
    assert fw["nFaceWrapValues"] == 2 and _uv(fw["faceWrapValues"]) == [(1, 0), (0, 1)]


def test_the_variants_survive_binary_and_compressed_encodings():
    xf = x.read(DX6)
    for fmt in ("bin", "tzip", "bzip"):
        data = x.write(xf.objects, None, format=fmt, templates=xf.templates)
        again = x.read(data)
        assert again.format == fmt and _uv(_wraps(again)["faceWrapValues"]) == [(1, 0), (0, 1)]
        assert str(_wraps(again).template.guid).upper().startswith("ED1EC5C0")  # the array form is declared
        # (The writer does not redeclare the DX6 Boolean, whose name is standard; binary integers
        # are tokens of their own, so the values survive: noted in issue #10's report.)


def test_the_standard_mesh_face_wraps_is_one_boolean2d():
    xf = x.read(b"xof 0303txt 0032\nMesh M { 3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;;\n MeshFaceWraps { 1; 1;0;; }\n}\n")
    fw = _wraps(xf)
    assert xf.templates["Boolean"].members[0].type == "WORD"
    assert fw["nFaceWrapValues"] == 1 and fw["faceWrapValues"]["u"]["truefalse"] == 1 and fw["faceWrapValues"]["v"]["truefalse"] == 0


def test_a_mesh_with_dx6_face_wraps_loads_as_a_scene(tmp_path):
    p = tmp_path / "dx6.x"
    p.write_bytes(DX6)
    scene = kinema.load(p)
    (m,) = scene.meshes
    assert m.n_faces == 2 and m.n_vertices == 4 and not scene.extras.get("warnings")
