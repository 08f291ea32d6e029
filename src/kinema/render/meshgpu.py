"""GPU-side data of one :class:`~kinema.scene.Mesh`: split vertices, material subsets, skin attributes.

Made once per mesh and context (the renderer caches it); per frame only the CPU-skinned vertices
or the bone palette change. Triangles are sorted by material so each subset is one index range
(what D3DX's ``OptimizeInplace(ATTRSORT)`` does for the book's ``DrawSubset``).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import moderngl
import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..math import mat4
from ..scene import Mesh
from .triorder import reuse_order

__all__ = ["MeshGPU", "MAX_INFLUENCES", "palette_texels", "normal_source"]

#: Influences per vertex the skinning shader reads (two ivec4/vec4 pairs); heavier ones are dropped.
MAX_INFLUENCES = 8

F32 = NDArray[np.float32]


def normal_source(mesh: Mesh) -> NDArray[np.int32] | None:
    """For each render vertex of :meth:`Mesh.render_arrays`, the index into ``mesh.normals`` it uses."""
    if mesh.normals is None or mesh.face_normal_indices is None:
        return None
    _, _, tcorner = mesh._tri  # the same corner order render_arrays uses
    corner_v = mesh.face_indices[tcorner.reshape(-1)]
    corner_n = mesh.face_normal_indices[tcorner.reshape(-1)]
    key = corner_v.astype(np.int64) * (len(mesh.normals) + 1) + corner_n
    uniq = np.unique(key)
    return (uniq % (len(mesh.normals) + 1)).astype(np.int32)


def palette_texels(bones: NDArray[np.float64], n_bones: int | None = None) -> F32:
    """Row-vector bone matrices → the ``(B + 1, 7, 4)`` texture rows skin.glsl reads.

    ``bones`` is ``(B, 4, 4)`` (``offset @ combined``) or ``(B + 1, 4, 4)`` whose extra last entry
    is what vertices without influences follow (``SceneAnimator.drawables`` passes the mesh
    frame's combined matrix there); with ``B`` entries that slot is the identity (bind pose).
    Row ``b`` holds the 4 matrix rows and the 3 rows of the normal matrix ``inv(A)ᵀ``.
    """
    m = np.asarray(bones, dtype=np.float64).reshape(-1, 4, 4)
    nb = len(m) if n_bones is None else n_bones
    if len(m) == nb:
        m = np.concatenate([m, np.eye(4)[None]], axis=0)
    elif len(m) != nb + 1:
        raise ValueError(f"palette of {len(m)} matrices for {nb} bones (expected {nb} or {nb + 1})")
    out = np.zeros((nb + 1, 7, 4), np.float32)
    if _texels(np.ascontiguousarray(m), out):  # compiled: ~3 us where NumPy's inverse takes ~80 per palette
        return out
    out[:, :4, :] = m
    a = m[:, :3, :3]
    try:
        nm = np.swapaxes(np.linalg.inv(a), -1, -2)
    except np.linalg.LinAlgError:  # a degenerate (zero-scale) bone: fall back per bone
        nm = np.stack([np.swapaxes(np.linalg.pinv(x), 0, 1) for x in a])
    out[:, 4:7, :3] = nm
    return out


@nb.njit(cache=True, nogil=True)
def _texels(m, out):  # type: ignore[no-untyped-def]
    """``out[b]`` = the 4 rows of ``m[b]`` and the rows of ``inv(A)ᵀ = cofactor(A) / det(A)``;
    False (``out`` partly written) when a bone is singular or not finite."""
    for b in range(m.shape[0]):
        for i in range(4):
            for j in range(4):
                out[b, i, j] = m[b, i, j]
        a00, a01, a02 = m[b, 0, 0], m[b, 0, 1], m[b, 0, 2]
        a10, a11, a12 = m[b, 1, 0], m[b, 1, 1], m[b, 1, 2]
        a20, a21, a22 = m[b, 2, 0], m[b, 2, 1], m[b, 2, 2]
        c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c01 + a02 * c02
        if det == 0.0 or not np.isfinite(det):
            return False
        r = 1.0 / det
        out[b, 4, 0], out[b, 4, 1], out[b, 4, 2] = c00 * r, c01 * r, c02 * r
        out[b, 5, 0], out[b, 5, 1], out[b, 5, 2] = (a02 * a21 - a01 * a22) * r, (a00 * a22 - a02 * a20) * r, (a01 * a20 - a00 * a21) * r
        out[b, 6, 0], out[b, 6, 1], out[b, 6, 2] = (a01 * a12 - a02 * a11) * r, (a02 * a10 - a00 * a12) * r, (a00 * a11 - a01 * a10) * r
        out[b, 4, 3] = out[b, 5, 3] = out[b, 6, 3] = 0.0
    return True


@dataclass(eq=False)
class MeshGPU:
    """Buffers for one mesh. ``subsets`` are ``(material index, first index, index count)``.

    It refers to its mesh weakly, so the renderer's cache (keyed weakly by mesh) lets both go
    when the mesh is dropped."""

    mesh_ref: "weakref.ref[Mesh]"
    n_render: int
    source: NDArray[np.int32]
    normal_source: NDArray[np.int32] | None
    bind_positions: F32
    bind_normals: F32
    static_vbo: moderngl.Buffer
    ibo: moderngl.Buffer
    subsets: list[tuple[int, int, int]]
    uv_vbo: moderngl.Buffer | None = None
    color_vbo: moderngl.Buffer | None = None
    skin_vbo: moderngl.Buffer | None = None
    n_bones: int = 0
    influences: int = 0
    dynamic_vbo: moderngl.Buffer | None = None
    dynamic_nbo: moderngl.Buffer | None = None
    identity_source: bool = False
    palette_tex: moderngl.Texture | None = None
    palette_ubo: moderngl.Buffer | None = None
    active: "weakref.ref[object] | None" = None  # the frame item whose posed data the buffers hold now
    triangles: NDArray[np.int32] | None = None
    draw_triangles: NDArray[np.int32] | None = None  # what ibo holds: (T, 3), subsets' order
    culled_ibo: moderngl.Buffer | None = None  # this draw's triangles that can make a pixel (render/cull.py)
    culled_host: NDArray[np.int32] | None = None  # (D, T, 3): every draw's culled triangles this frame, reused
    vaos: dict = field(default_factory=dict)
    morph: object | None = None  # render/morph.py: the mesh's morph deltas on the GPU, made on first use

    @property
    def mesh(self) -> Mesh:
        m = self.mesh_ref()
        if m is None:
            raise ReferenceError("the mesh of this MeshGPU was garbage-collected")
        return m

    @classmethod
    def build(cls, ctx: moderngl.Context, mesh: Mesh) -> "MeshGPU":
        ra = mesh.render_arrays()
        n = len(ra.positions)
        pos = ra.positions.astype(np.float32)
        nrm = ra.normals.astype(np.float32)
        tris = ra.triangles.astype(np.int32)
        mats = ra.material.astype(np.int32) if len(ra.material) else np.zeros(len(tris), np.int32)
        order = np.argsort(mats, kind="stable")
        sorted_tris = tris[order]
        subsets: list[tuple[int, int, int]] = []
        if len(order):
            m_sorted = mats[order]
            cuts = np.flatnonzero(np.diff(m_sorted)) + 1
            starts = np.concatenate([[0], cuts])
            ends = np.concatenate([cuts, [len(m_sorted)]])
            subsets = [(int(m_sorted[s]), int(s) * 3, int(e - s) * 3) for s, e in zip(starts, ends)]
            # Within each subset, triangles in batches that share vertices (render/triorder.py):
            # llvmpipe shades ~40 % fewer vertices; the picture is the same.
            for s, e in zip(starts, ends):
                sub = sorted_tris[s:e]
                sorted_tris[s:e] = sub[reuse_order(sub, n)]
        static = ctx.buffer(np.ascontiguousarray(np.concatenate([pos, nrm], axis=1)).tobytes() if n else b"\0" * 24)
        ibo = ctx.buffer(np.ascontiguousarray(sorted_tris).tobytes() if len(sorted_tris) else b"\0" * 12)
        g = cls(weakref.ref(mesh), n, ra.source.astype(np.int32), normal_source(mesh), pos, nrm, static, ibo, subsets, triangles=tris,
                draw_triangles=sorted_tris)
        g.identity_source = n == mesh.n_vertices and bool(np.array_equal(ra.source, np.arange(n)))
        if ra.uvs is not None:
            g.uv_vbo = ctx.buffer(ra.uvs.astype(np.float32).tobytes())
        if ra.colors is not None:
            g.color_vbo = ctx.buffer(ra.colors.astype(np.float32).tobytes())
        if mesh.is_skinned and mesh.skin is not None:
            g.n_bones = mesh.skin.n_bones
            idx, wts = cls.skin_attributes(mesh)
            used = np.flatnonzero(wts.any(axis=0))
            g.influences = int(used.max()) + 1 if len(used) else 1
            data = np.concatenate([idx[ra.source].view(np.float32), wts[ra.source]], axis=1)
            g.skin_vbo = ctx.buffer(np.ascontiguousarray(data).tobytes())
        return g

    @staticmethod
    def skin_attributes(mesh: Mesh) -> tuple[NDArray[np.int32], F32]:
        """Per file vertex ``(V, 8)`` bone indices and weights; unweighted vertices use the identity slot."""
        assert mesh.skin is not None
        idx, wts, _ = mesh.skin.packed(mesh.n_vertices, MAX_INFLUENCES)
        k = idx.shape[1]
        full_i = np.zeros((mesh.n_vertices, MAX_INFLUENCES), np.int32)
        full_w = np.zeros((mesh.n_vertices, MAX_INFLUENCES), np.float32)
        full_i[:, :k] = idx
        full_w[:, :k] = wts
        none = full_w.sum(axis=1) == 0
        full_i[none, 0] = mesh.skin.n_bones
        full_w[none, 0] = 1.0
        return full_i, full_w

    # -- per-frame data ---------------------------------------------------------------------
    def posed_arrays(self, positions: np.ndarray, normals: np.ndarray | None) -> tuple[F32, F32]:
        """CPU-posed vertex data → render vertices.

        Positions are per file vertex (or already per render vertex); normals per file vertex,
        per render vertex, or per entry of ``mesh.normals``; missing normals are recomputed.
        """
        p = np.asarray(positions, dtype=np.float32).reshape(-1, 3)
        if len(p) == self.mesh.n_vertices:
            rp = p if self.identity_source else p[self.source]
        elif len(p) == self.n_render:
            rp = p
        else:
            raise ValueError(f"mesh {self.mesh.name!r}: {len(p)} posed positions for {self.mesh.n_vertices} vertices")
        if normals is None:
            rn = _smooth_normals(rp, self.triangles)
        else:
            nn = np.asarray(normals, dtype=np.float32).reshape(-1, 3)
            if len(nn) == self.mesh.n_vertices:  # file vertex order (SceneAnimator's output)
                rn = nn if self.identity_source else nn[self.source]
            elif len(nn) == self.n_render:
                rn = nn
            elif self.normal_source is not None and self.mesh.normals is not None and len(nn) == len(self.mesh.normals):
                rn = nn[self.normal_source]
            else:
                rn = _smooth_normals(rp, self.triangles)
        return np.ascontiguousarray(rp), np.ascontiguousarray(rn)

    def upload_posed(self, ctx: moderngl.Context, rp: F32, rn: F32) -> None:
        """Write CPU-skinned render vertices (from :meth:`posed_arrays`) into the dynamic buffers."""
        if self.dynamic_vbo is None or self.dynamic_vbo.size != rp.nbytes:
            for b in (self.dynamic_vbo, self.dynamic_nbo):
                if b is not None:
                    b.release()
            self.dynamic_vbo = ctx.buffer(rp, dynamic=True)
            self.dynamic_nbo = ctx.buffer(rn, dynamic=True)
            self.vaos = {k: v for k, v in self.vaos.items() if not k[1]}
        else:
            self.dynamic_vbo.write(rp)
            assert self.dynamic_nbo is not None
            self.dynamic_nbo.write(rn)

    @staticmethod
    def palette_kind(texels: F32, max_ubo_bones: int) -> str:
        """``"ubo"`` when the palette fits the uniform block, else ``"texture"``."""
        return "ubo" if texels.shape[0] <= max_ubo_bones else "texture"

    def upload_palette(self, ctx: moderngl.Context, texels: F32, kind: str) -> None:
        """Write palette rows (from :func:`palette_texels`) into the uniform block or the texture."""
        data = texels.tobytes()
        if kind == "ubo":
            if self.palette_ubo is None or self.palette_ubo.size != len(data):
                if self.palette_ubo is not None:
                    self.palette_ubo.release()
                self.palette_ubo = ctx.buffer(data, dynamic=True)
            else:
                self.palette_ubo.write(data)
            return
        rows = texels.shape[0]
        if self.palette_tex is None or self.palette_tex.height != rows:
            if self.palette_tex is not None:
                self.palette_tex.release()
            self.palette_tex = ctx.texture((7, rows), 4, dtype="f4")
            self.palette_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.palette_tex.write(data)

    def bind_palette(self, kind: str) -> None:
        if kind == "ubo":
            assert self.palette_ubo is not None
            self.palette_ubo.bind_to_uniform_block(0)
        else:
            assert self.palette_tex is not None
            self.palette_tex.use(1)

    def upload_culled(self, ctx: moderngl.Context, tris: NDArray[np.int32]) -> None:
        """Write one draw's culled triangles (render/cull.py) into :attr:`culled_ibo`, made once
        as large as the whole index buffer."""
        if self.culled_ibo is None:
            self.culled_ibo = ctx.buffer(reserve=max(self.ibo.size, 12), dynamic=True)
        if len(tris):
            self.culled_ibo.write(np.ascontiguousarray(tris))

    def vao(self, ctx: moderngl.Context, program: moderngl.Program, key: str, *, dynamic: bool, skinned: bool,
            extra: list | None = None, culled: bool = False) -> moderngl.VertexArray:
        """The vertex array for ``program`` (cached by ``key``); ``extra`` are more (buffer, format, names) streams;
        ``culled``: indexed by :attr:`culled_ibo` (made here if needed) instead of the mesh's own."""
        k = (key, dynamic, skinned) + (("culled",) if culled else ())
        if k not in self.vaos:
            if dynamic:
                content = [(self.dynamic_vbo, "3f", "in_position"), (self.dynamic_nbo, "3f", "in_normal")]
            else:
                content = [(self.static_vbo, "3f 3f", "in_position", "in_normal")]
            if self.uv_vbo is not None:
                content.append((self.uv_vbo, "2f", "in_uv"))
            if self.color_vbo is not None:
                content.append((self.color_vbo, "4f", "in_color"))
            if skinned and self.skin_vbo is not None:
                content.append((self.skin_vbo, "4i 4i 4f 4f", "in_bones0", "in_bones1", "in_weights0", "in_weights1"))
            content += extra or []  # e.g. morph target streams (render/morph.py)
            if culled and self.culled_ibo is None:
                self.upload_culled(ctx, np.zeros((0, 3), np.int32))
            index = None if key.startswith("feedback") else (self.culled_ibo if culled else self.ibo)
            self.vaos[k] = ctx.vertex_array(program, content, index_buffer=index, index_element_size=4, skip_errors=True)
        return self.vaos[k]

    def release(self) -> None:
        if self.morph is not None:
            self.morph.release()  # type: ignore[attr-defined]
        for v in self.vaos.values():
            v.release()
        self.vaos.clear()
        if self.culled_ibo is not None:
            self.culled_ibo.release()
            self.culled_ibo = None
        for b in (self.static_vbo, self.ibo, self.uv_vbo, self.color_vbo, self.skin_vbo, self.dynamic_vbo, self.dynamic_nbo,
                  self.palette_tex, self.palette_ubo):
            if b is not None:
                b.release()


def _smooth_normals(p: np.ndarray, tris: np.ndarray | None) -> F32:
    from ..scene import vertex_normals

    if tris is None:
        return np.zeros_like(p, dtype=np.float32)
    return vertex_normals(p, tris).astype(np.float32)


def world_normal_matrix(world: np.ndarray) -> NDArray[np.float64]:
    """Row-vector normal matrix of a world matrix (identity-safe for degenerate ones)."""
    try:
        return mat4.normal_matrix(world)
    except np.linalg.LinAlgError:
        return np.asarray(world, dtype=np.float64)[:3, :3].copy()
