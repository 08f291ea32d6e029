"""Vertex data beyond one uv set (issue #10): DeclData tangents and binormals, several texture
coordinate sets (MeshTextureCoords twice, DeclData TEXCOORD1, FVFData's second set). The files
are written here byte by byte from hand-chosen floats; the loader must give those floats back."""

from __future__ import annotations

import struct

import numpy as np

import kinema

HEAD = b"xof 0303txt 0032\n"
TRI = b"3; 0;0;0;, 1;0;0;, 0;1;0;; 1; 3;0,1,2;;\n"

# D3DDECLTYPE: FLOAT2 1, FLOAT3 2; D3DDECLUSAGE: NORMAL 3, TEXCOORD 5, TANGENT 6, BINORMAL 7
ELEMENTS = [(2, 3, 0), (1, 5, 0), (1, 5, 1), (2, 6, 0), (2, 7, 0)]
NORMAL = np.array([[0, 0, -1], [0, 0, -1], [0, 0, -1]], float)
UV0 = np.array([[0, 0], [1, 0], [0, 1]], float)
UV1 = np.array([[0.25, 0.5], [0.75, 0.5], [0.25, 1.0]], float)
TANGENT = np.array([[1, 0, 0], [0.6, 0.8, 0], [0, 1, 0]], float)
BINORMAL = np.array([[0, 1, 0], [-0.8, 0.6, 0], [-1, 0, 0]], float)


def _dwords(values: np.ndarray) -> str:
    """Floats as the DWORDs DeclData/FVFData store (little-endian IEEE bits), comma-separated."""
    raw = struct.pack(f"<{values.size}f", *values.ravel())
    return ",".join(str(d) for d in struct.unpack(f"<{values.size}I", raw))


def _load(tmp_path, body: bytes):
    p = tmp_path / "m.x"
    p.write_bytes(HEAD + b"Mesh M { " + TRI + body + b"}\n")
    scene = kinema.load(p)
    assert not scene.extras.get("warnings"), scene.extras.get("warnings")
    (m,) = scene.meshes
    return m


def test_decldata_tangents_binormals_and_a_second_uv_set(tmp_path):
    per_vertex = np.concatenate([NORMAL, UV0, UV1, TANGENT, BINORMAL], axis=1)  # the element order
    elems = ", ".join(f"{t}; 0; {u}; {i};" for t, u, i in ELEMENTS)
    body = f"DeclData {{ {len(ELEMENTS)}; {elems}; {per_vertex.size}; {_dwords(per_vertex)};; }}\n".encode()
    m = _load(tmp_path, body)
    np.testing.assert_allclose(m.uvs, UV0)
    np.testing.assert_allclose(m.tangents, TANGENT, atol=1e-7)
    np.testing.assert_allclose(m.binormals, BINORMAL, atol=1e-7)
    assert len(m.uv_sets) == 1
    np.testing.assert_allclose(m.uv_sets[0], UV1)


def test_two_mesh_texture_coords_are_two_sets(tmp_path):
    def coords(uv):
        return ("MeshTextureCoords { 3; " + ", ".join(f"{u};{v};" for u, v in uv) + "; }\n").encode()

    m = _load(tmp_path, coords(UV0) + coords(UV1))
    np.testing.assert_allclose(m.uvs, UV0)
    assert len(m.uv_sets) == 1
    np.testing.assert_allclose(m.uv_sets[0], UV1)
    assert m.tangents is None and m.binormals is None


def test_fvfdata_second_texture_set(tmp_path):
    fvf = 0x010 | (2 << 8)  # D3DFVF_NORMAL | D3DFVF_TEX2, both sets two floats
    per_vertex = np.concatenate([NORMAL, UV0, UV1], axis=1)
    body = f"FVFData {{ {fvf}; {per_vertex.size}; {_dwords(per_vertex)}; }}\n".encode()
    m = _load(tmp_path, body)
    np.testing.assert_allclose(m.uvs, UV0)
    np.testing.assert_allclose(m.uv_sets[0], UV1)
