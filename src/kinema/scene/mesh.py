"""Meshes, materials and skins as arrays.

A :class:`Mesh` keeps what the file stores -- vertex positions, polygons of any size (``face_sizes``
plus the flat ``face_indices``), per-face material ids, normals with their own per-corner indices,
per-vertex uvs and colours -- and derives triangles (fan triangulation, each triangle remembers its
face and material) and GPU-ready split vertices (:meth:`Mesh.render_arrays`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["Material", "Skin", "Mesh", "RenderArrays", "SkinReport", "triangulate", "vertex_normals", "mesh_vertex_normals"]

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]


def _vec(x: ArrayLike, n: int) -> F64:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.shape != (n,):
        raise InputError(f"expected {n} components, got {a.shape[0]}")
    return a


@dataclass(eq=False)
class Material:
    """The .X ``Material``: D3DMATERIAL9 colours plus an optional texture.

    ``ambient`` equals ``diffuse`` (the book's rule ``Ambient := Diffuse``). ``texture`` is the
    name written in the file; ``texture_path`` where it was found on disk (``None`` when missing);
    ``image`` an in-memory RGBA ``(H, W, 4)`` uint8 texture for generated assets.
    """

    name: str = ""
    diffuse: F64 = field(default_factory=lambda: np.ones(4))
    power: float = 0.0
    specular: F64 = field(default_factory=lambda: np.zeros(3))
    emissive: F64 = field(default_factory=lambda: np.zeros(3))
    texture: str | None = None
    texture_path: Path | None = None
    image: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        self.diffuse = _vec(self.diffuse, 4)
        self.specular = _vec(self.specular, 3)
        self.emissive = _vec(self.emissive, 3)
        self.power = float(self.power)

    @property
    def ambient(self) -> F64:
        return self.diffuse

    @property
    def is_transparent(self) -> bool:
        """Drawn with alpha blending after opaque subsets (book: diffuse alpha != 1)."""
        return bool(self.diffuse[3] != 1.0)

    @classmethod
    def default(cls) -> "Material":
        """The material D3DX gives a mesh without a material list: white, no texture."""
        return cls(name="default")


@dataclass
class SkinReport:
    """What :meth:`Skin.packed` found: vertices whose weights did not sum to 1, unweighted ones, dropped influences."""

    unnormalized: int = 0
    max_weight_error: float = 0.0
    unweighted: int = 0
    dropped_influences: int = 0
    max_influences: int = 0


@dataclass(eq=False)
class Skin:
    """Bones of a skinned mesh: names, offset (inverse bind) matrices and weights.

    Weights are stored as the file stores them, one ``(vertex, bone, weight)`` triplet per entry,
    grouped by bone (``SkinWeights`` order). :meth:`packed` gives the per-vertex padded arrays that
    skinning kernels use.
    """

    bone_names: list[str]
    offsets: F64
    vertex: I32
    bone: I32
    weight: F64
    max_weights_per_vertex: int | None = None
    max_weights_per_face: int | None = None

    def __post_init__(self) -> None:
        nb = len(self.bone_names)
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(nb, 4, 4) if nb else np.zeros((0, 4, 4))
        self.vertex = np.asarray(self.vertex, dtype=np.int32).reshape(-1)
        self.bone = np.asarray(self.bone, dtype=np.int32).reshape(-1)
        self.weight = np.asarray(self.weight, dtype=np.float64).reshape(-1)
        if not (len(self.vertex) == len(self.bone) == len(self.weight)):
            raise InputError("Skin: vertex, bone and weight arrays differ in length")
        if len(self.bone) and (self.bone.min() < 0 or self.bone.max() >= nb):
            raise InputError(f"Skin: bone index out of range 0..{nb - 1}")

    @property
    def n_bones(self) -> int:
        return len(self.bone_names)

    def bone_vertices(self, b: int) -> tuple[I32, F64]:
        """Vertex indices and weights of bone ``b`` (one ``SkinWeights`` object)."""
        sel = self.bone == b
        return self.vertex[sel], self.weight[sel]

    def weight_sums(self, n_vertices: int) -> F64:
        return np.bincount(self.vertex, weights=self.weight, minlength=n_vertices)[:n_vertices]

    def packed(
        self, n_vertices: int, max_influences: int | None = None, *, normalize: bool = True
    ) -> tuple[I32, NDArray[np.float32], SkinReport]:
        """Per-vertex ``(indices (V, K) int32, weights (V, K) float32, report)``, padded with weight 0.

        ``K`` is the largest influence count (or ``max_influences``, keeping the heaviest and
        renormalising). With ``normalize`` weights are scaled to sum to 1; the report says how many
        vertices needed it. Vertices with no influence get all-zero weights: skinning kernels leave
        them in bind pose (i.e. they follow the mesh's frame).
        """
        if len(self.vertex) and (self.vertex.min() < 0 or self.vertex.max() >= n_vertices):
            raise InputError(f"Skin: vertex index out of range 0..{n_vertices - 1}")
        report = SkinReport()
        order = np.lexsort((-self.weight, self.vertex))
        v, b, w = self.vertex[order], self.bone[order], self.weight[order]
        counts = np.bincount(v, minlength=n_vertices)
        k_all = int(counts.max(initial=0))
        report.max_influences = k_all
        k = k_all if max_influences is None else min(k_all, max_influences)
        k = max(k, 1)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(len(v)) - starts[v]
        keep = slot < k
        report.dropped_influences = int((~keep).sum())
        idx = np.zeros((n_vertices, k), np.int32)
        wts = np.zeros((n_vertices, k), np.float64)
        idx[v[keep], slot[keep]] = b[keep]
        wts[v[keep], slot[keep]] = w[keep]
        sums = wts.sum(axis=1)
        full_sums = self.weight_sums(n_vertices)
        weighted = counts > 0
        report.unweighted = int((~weighted).sum())
        err = np.abs(full_sums[weighted] - 1.0)
        report.unnormalized = int((err > 1e-4).sum())
        report.max_weight_error = float(err.max(initial=0.0))
        if normalize:
            ok = sums > 0
            wts[ok] /= sums[ok, None]
        return idx, wts.astype(np.float32), report


def triangulate(face_sizes: ArrayLike, face_indices: ArrayLike) -> tuple[I32, I32, I32]:
    """Fan-triangulate polygons: ``(triangles (T,3), triangle_face (T,), triangle_corners (T,3))``.

    ``triangle_corners`` index the flat corner list (``face_indices``) so per-corner data such as
    normal indices can be gathered the same way. Faces with fewer than 3 corners give nothing.
    """
    sizes = np.asarray(face_sizes, dtype=np.int64)
    flat = np.asarray(face_indices, dtype=np.int32)
    ntri = np.maximum(sizes - 2, 0)
    face = np.repeat(np.arange(len(sizes), dtype=np.int32), ntri)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    first_tri = np.concatenate([[0], np.cumsum(ntri)[:-1]]).astype(np.int64)
    j = np.arange(len(face), dtype=np.int64) - first_tri[face]  # 0..n-3 within the face
    base = starts[face]
    corners = np.stack([base, base + j + 1, base + j + 2], axis=1)
    return flat[corners].astype(np.int32), face, corners.astype(np.int32)


def vertex_normals(positions: ArrayLike, triangles: ArrayLike) -> F64:
    """Area-weighted smooth vertex normals (left-handed: clockwise front faces point at the viewer)."""
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.intp)
    n = np.zeros_like(p)
    if len(t):
        fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
        for k in range(3):
            np.add.at(n, t[:, k], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def mesh_vertex_normals(mesh: "Mesh") -> F64:
    """One unit normal per file vertex: the file's own when per vertex, else corner normals averaged.

    Meshes without normals get area-weighted normals of their triangles.
    """
    nv = mesh.n_vertices
    if mesh.normals is None or mesh.face_normal_indices is None:
        return vertex_normals(mesh.positions, mesh.triangles)
    if len(mesh.normals) == nv and np.array_equal(mesh.face_normal_indices, mesh.face_indices):
        n = mesh.normals.copy()
    else:
        n = np.zeros((nv, 3))
        np.add.at(n, mesh.face_indices, mesh.normals[mesh.face_normal_indices])
        missing = np.linalg.norm(n, axis=1) == 0
        if np.any(missing):
            n[missing] = vertex_normals(mesh.positions, mesh.triangles)[missing]
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


@dataclass
class RenderArrays:
    """Split vertices for a GPU: one vertex per distinct (position, normal) corner.

    ``source`` maps each render vertex to the file vertex it came from (skin weights, uvs and
    colours follow it); ``triangles`` index render vertices; ``material`` is per triangle.
    """

    positions: F64
    normals: F64
    uvs: F64 | None
    colors: F64 | None
    source: I32
    triangles: I32
    material: I32


@dataclass(eq=False)
class Mesh:
    """A polygon mesh as stored in a file, attached to frame ``frame`` (or ``None``)."""

    name: str
    positions: F64
    face_sizes: I32
    face_indices: I32
    face_materials: I32 | None = None
    materials: list[Material] = field(default_factory=list)
    frame: int | None = None
    normals: F64 | None = None
    face_normal_indices: I32 | None = None
    uvs: F64 | None = None
    colors: F64 | None = None
    skin: Skin | None = None
    duplication_indices: I32 | None = None
    n_original_vertices: int | None = None
    #: Morph targets as glTF keeps them: position deltas from the base, ``(T, V, 3)`` float32 in
    #: the base's vertex order (absolute targets become deltas on load), optional normal deltas
    #: of the same shape, and one name per target. The weights of a moment are pose data
    #: (:attr:`kinema.scene.Drawable.morph_weights`), never stored on the mesh.
    morph_deltas: NDArray[np.float32] | None = None
    morph_normal_deltas: NDArray[np.float32] | None = None
    morph_names: list[str] = field(default_factory=list)
    #: Per-vertex data beyond the first uv set (issue #10), file vertex order, ``None``/empty when
    #: absent: ``tangents``/``binormals`` ``(V, 3)`` (DeclData TANGENT/BINORMAL) and ``uv_sets``,
    #: the texture coordinate sets after ``uvs`` (a second ``MeshTextureCoords``, DeclData
    #: TEXCOORD1.., FVFData's second texture set...), each ``(V, 2)``.
    tangents: F64 | None = None
    binormals: F64 | None = None
    uv_sets: list[F64] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.face_sizes = np.asarray(self.face_sizes, dtype=np.int32).reshape(-1)
        self.face_indices = np.asarray(self.face_indices, dtype=np.int32).reshape(-1)
        if int(self.face_sizes.sum()) != len(self.face_indices):
            raise InputError(
                f"mesh {self.name!r}: face sizes add up to {int(self.face_sizes.sum())} corners "
                f"but {len(self.face_indices)} indices are given"
            )
        nv = len(self.positions)
        if len(self.face_indices) and (self.face_indices.min() < 0 or self.face_indices.max() >= nv):
            raise InputError(f"mesh {self.name!r}: face index out of range 0..{nv - 1}")
        if self.face_materials is None:
            self.face_materials = np.zeros(self.n_faces, np.int32)
        self.face_materials = np.asarray(self.face_materials, dtype=np.int32).reshape(-1)
        if len(self.face_materials) != self.n_faces:
            raise InputError(f"mesh {self.name!r}: {len(self.face_materials)} face material ids for {self.n_faces} faces")
        if self.normals is not None:
            self.normals = np.asarray(self.normals, dtype=np.float64).reshape(-1, 3)
            if self.face_normal_indices is None:
                if len(self.normals) != nv:
                    raise InputError(f"mesh {self.name!r}: normals without face indices must be per vertex")
                self.face_normal_indices = self.face_indices.copy()
            self.face_normal_indices = np.asarray(self.face_normal_indices, dtype=np.int32).reshape(-1)
            fni = self.face_normal_indices
            if len(fni) != len(self.face_indices):
                raise InputError(f"mesh {self.name!r}: normal face indices do not match the faces' corner count")
            if len(fni) and (fni.min() < 0 or fni.max() >= len(self.normals)):
                raise InputError(f"mesh {self.name!r}: normal index out of range 0..{len(self.normals) - 1}")
        if self.uvs is not None:
            self.uvs = np.asarray(self.uvs, dtype=np.float64).reshape(-1, 2)
            if len(self.uvs) != nv:
                raise InputError(f"mesh {self.name!r}: {len(self.uvs)} texture coordinates for {nv} vertices")
        if self.colors is not None:
            self.colors = np.asarray(self.colors, dtype=np.float64).reshape(-1, 4)
            if len(self.colors) != nv:
                raise InputError(f"mesh {self.name!r}: {len(self.colors)} vertex colours for {nv} vertices")
        if self.face_materials.size and self.materials and self.face_materials.max() >= len(self.materials):
            raise InputError(f"mesh {self.name!r}: material id {int(self.face_materials.max())} but {len(self.materials)} materials")
        for what in ("morph_deltas", "morph_normal_deltas"):
            d = getattr(self, what)
            if d is None:
                continue
            d = np.ascontiguousarray(d, dtype=np.float32)
            if d.ndim != 3 or d.shape[1:] != (nv, 3):
                raise InputError(f"mesh {self.name!r}: {what} must be (targets, {nv}, 3), got {d.shape}")
            setattr(self, what, d)
        if self.morph_deltas is not None and self.morph_normal_deltas is not None and len(self.morph_normal_deltas) != len(self.morph_deltas):
            raise InputError(f"mesh {self.name!r}: {len(self.morph_normal_deltas)} normal targets for {len(self.morph_deltas)} position targets")

    @property
    def n_morph_targets(self) -> int:
        return 0 if self.morph_deltas is None else int(self.morph_deltas.shape[0])

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def n_faces(self) -> int:
        return len(self.face_sizes)

    @cached_property
    def _tri(self) -> tuple[I32, I32, I32]:
        return triangulate(self.face_sizes, self.face_indices)

    @property
    def triangles(self) -> I32:
        """``(T, 3)`` vertex indices after fan triangulation."""
        return self._tri[0]

    @property
    def triangle_faces(self) -> I32:
        """Source face of each triangle."""
        return self._tri[1]

    @property
    def triangle_materials(self) -> I32:
        assert self.face_materials is not None
        return self.face_materials[self._tri[1]]

    @property
    def n_triangles(self) -> int:
        return len(self._tri[0])

    @property
    def is_skinned(self) -> bool:
        """Skinned iff it has at least one bone (book/D3DX rule)."""
        return self.skin is not None and self.skin.n_bones > 0

    def material_list(self) -> list[Material]:
        """The materials, or one default white material when the file gives none (D3DX rule)."""
        return self.materials if self.materials else [Material.default()]

    def face_polygons(self) -> list[I32]:
        """Faces as a list of index arrays (for inspection; use the flat arrays for work)."""
        return np.split(self.face_indices, np.cumsum(self.face_sizes)[:-1]) if self.n_faces else []

    def render_arrays(self) -> RenderArrays:
        """Split vertices so each has one position and one normal (what D3DX does for GPU buffers)."""
        tris, tface, tcorner = self._tri
        if self.normals is not None and self.face_normal_indices is not None:
            corner_v = self.face_indices[tcorner.reshape(-1)]
            corner_n = self.face_normal_indices[tcorner.reshape(-1)]
            key = corner_v.astype(np.int64) * (len(self.normals) + 1) + corner_n
            uniq, inv = np.unique(key, return_inverse=True)
            src_v = (uniq // (len(self.normals) + 1)).astype(np.int32)
            src_n = (uniq % (len(self.normals) + 1)).astype(np.int32)
            normals = self.normals[src_n]
            ln = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.divide(normals, ln, out=np.zeros_like(normals), where=ln > 0)
            triangles = inv.reshape(-1, 3).astype(np.int32)
        else:
            src_v = np.arange(self.n_vertices, dtype=np.int32)
            normals = vertex_normals(self.positions, tris)
            triangles = tris
        return RenderArrays(
            positions=self.positions[src_v],
            normals=normals,
            uvs=None if self.uvs is None else self.uvs[src_v],
            colors=None if self.colors is None else self.colors[src_v],
            source=src_v,
            triangles=triangles,
            material=self.triangle_materials,
        )

    def bounds(self) -> tuple[F64, F64]:
        if self.n_vertices == 0:
            return np.zeros(3), np.zeros(3)
        return self.positions.min(axis=0), self.positions.max(axis=0)
