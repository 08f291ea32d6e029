"""CPU skinning: bone palettes, linear blend skinning (numba and NumPy), dual quaternions.

Bone matrix ``Bᵢ = Offsetᵢ · Combinedᵢ`` (row vectors: offset first, spec ch04-06 §4.11); a bone
whose frame is missing uses ``Offsetᵢ`` alone (T18); a missing offset is the inverse of the bone's
rest combined matrix. Positions: ``p' = Σ wᵢ·([p 1]·Bᵢ)``; normals use the inverse-transpose of each
bone's 3x3 part, blended, then renormalised (§4.12 [rec], T5). Vertices with no influence follow
their mesh's frame: they get an extra palette entry, the frame's combined matrix, with weight 1.

:class:`SkinBinding` packs a mesh's skin once: float32 positions/normals/weights, uint8 palette
indices when there are at most 256 entries (uint16 otherwise), padded to the largest influence
count. :func:`lbs` runs the fused single-pass numba kernel (:mod:`._kernels`) over one or many
characters; :func:`lbs_numpy` is the NumPy fallback and reference; :func:`dqs` is dual-quaternion
skinning (no "candy wrapper" collapse on twisted joints), with any scale/shear of a bone blended
linearly before the rigid part ("scale then DQ").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import quat
from ..math.vec import cross
from ..scene import Mesh, SkinReport
from ..scene.mesh import mesh_vertex_normals
from .skeleton import Skeleton

__all__ = [
    "SkinBinding",
    "bone_palette",
    "normal_palette",
    "lbs",
    "lbs_numpy",
    "lbs_numba",
    "dqs",
    "mesh_vertex_normals",
    "aligned_empty",
]

F64 = NDArray[np.float64]
Backend = Literal["auto", "numba", "numpy"]


def aligned_empty(shape: tuple[int, ...], dtype: np.dtype | type = np.float32, align: int = 64) -> NDArray:
    """An uninitialised C-contiguous array whose data starts on an ``align``-byte boundary."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(n + align, dtype=np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start : start + n].view(dtype).reshape(shape)


def _cofactor3(a: F64) -> tuple[F64, F64]:
    """Cofactor matrix (rows = crosses of the other rows) and determinant of ``(..., 3, 3)``."""
    c0 = cross(a[..., 1, :], a[..., 2, :])
    c1 = cross(a[..., 2, :], a[..., 0, :])
    c2 = cross(a[..., 0, :], a[..., 1, :])
    cof = np.stack([c0, c1, c2], axis=-2)
    det = np.sum(a[..., 0, :] * c0, axis=-1)
    return cof, det


def normal_palette(palette: ArrayLike) -> F64:
    """``(..., P, 4, 4)`` with the inverse-transpose of each 3x3 part (row-vector ``n' = n @ X``).

    Row 3 is zero (directions ignore translation). A singular bone keeps its cofactor matrix,
    which gives the right direction wherever one exists.
    """
    p = np.asarray(palette, dtype=np.float64)
    cof, det = _cofactor3(p[..., :3, :3])
    safe = np.where(np.abs(det) > 1e-300, det, 1.0)
    out = np.zeros(p.shape)
    out[..., :3, :3] = cof / safe[..., None, None]
    return out


@dataclass(eq=False)
class SkinBinding:
    """A mesh's skin packed for the kernels, built once per mesh.

    ``indices``/``weights`` are ``(V, K)``; index ``n_bones`` is the extra palette entry (the mesh
    frame's combined matrix) that unweighted vertices use. ``bone_frames[i]`` is the joint of bone
    ``i`` (``-1`` when no frame has its name: then ``Bᵢ = Offsetᵢ``). ``report`` says how many
    vertices had weights not summing to 1 (they are normalised), how many had none, and how many
    influences a ``max_influences`` cap dropped.
    """

    mesh_index: int
    bone_names: list[str]
    bone_frames: NDArray[np.intp]
    offsets: F64
    mesh_frame: int | None
    indices: NDArray[np.integer]
    weights: NDArray[np.floating]
    positions: NDArray[np.floating]
    normals: NDArray[np.floating] | None
    report: SkinReport
    missing_bones: list[str] = field(default_factory=list)

    @classmethod
    def from_mesh(
        cls,
        mesh: Mesh,
        skeleton: Skeleton,
        rest_model: ArrayLike | None = None,
        *,
        mesh_index: int = 0,
        dtype: type | np.dtype = np.float32,
        max_influences: int | None = None,
        normalize: bool = True,
        normals: bool = True,
    ) -> "SkinBinding":
        skin = mesh.skin
        if skin is None or skin.n_bones == 0:
            raise ValueError(f"mesh {mesh.name!r} is not skinned")
        rest_model = skeleton.model() if rest_model is None else np.asarray(rest_model)
        frames = np.array([-1 if (j := skeleton.find(n)) is None else j for n in skin.bone_names], dtype=np.intp)
        missing = [n for n, f in zip(skin.bone_names, frames) if f < 0]
        offsets = np.array(skin.offsets, dtype=np.float64, copy=True)
        absent = ~np.all(np.isfinite(offsets), axis=(1, 2)) | np.all(offsets == 0.0, axis=(1, 2))
        for i in np.flatnonzero(absent):  # no offset in the file: inverse bind pose
            offsets[i] = np.linalg.inv(rest_model[frames[i]]) if frames[i] >= 0 else np.eye(4)
        idx, w, report = skin.packed(mesh.n_vertices, max_influences, normalize=normalize)
        nb = skin.n_bones
        unweighted = w.sum(axis=1) <= 0
        idx = idx.copy()
        idx[unweighted, 0] = nb
        w = w.astype(np.float64)
        w[unweighted, 0] = 1.0
        itype = np.uint8 if nb + 1 <= 256 else (np.uint16 if nb + 1 <= 65536 else np.int32)
        dtype = np.dtype(dtype)
        nrm = mesh_vertex_normals(mesh).astype(dtype) if normals else None
        return cls(
            mesh_index=mesh_index,
            bone_names=list(skin.bone_names),
            bone_frames=frames,
            offsets=offsets,
            mesh_frame=mesh.frame,
            indices=np.ascontiguousarray(idx, dtype=itype),
            weights=np.ascontiguousarray(w, dtype=dtype),
            positions=np.ascontiguousarray(mesh.positions, dtype=dtype),
            normals=None if nrm is None else np.ascontiguousarray(nrm),
            report=report,
            missing_bones=missing,
        )

    def for_render(self, mesh: Mesh) -> "SkinBinding":
        """The same skin on ``mesh.render_arrays()`` vertices (split per normal), for per-corner normals."""
        ra = mesh.render_arrays()
        dt = self.positions.dtype
        return SkinBinding(
            mesh_index=self.mesh_index, bone_names=self.bone_names, bone_frames=self.bone_frames, offsets=self.offsets,
            mesh_frame=self.mesh_frame, indices=np.ascontiguousarray(self.indices[ra.source]),
            weights=np.ascontiguousarray(self.weights[ra.source]), positions=np.ascontiguousarray(ra.positions, dtype=dt),
            normals=np.ascontiguousarray(ra.normals, dtype=dt), report=self.report, missing_bones=self.missing_bones,
        )

    @property
    def n_bones(self) -> int:
        return len(self.bone_names)

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def max_influences(self) -> int:
        return self.indices.shape[1]

    def palette(self, model: ArrayLike) -> F64:
        """Bone matrices ``(..., B, 4, 4)``: ``offset @ combined`` (``offset`` for frameless bones)."""
        model = np.asarray(model, dtype=np.float64)
        comb = model[..., np.maximum(self.bone_frames, 0), :, :]
        comb = np.where((self.bone_frames >= 0)[:, None, None], comb, np.eye(4))
        return self.offsets @ comb

    def full_palette(self, model: ArrayLike) -> F64:
        """:meth:`palette` plus the mesh-frame entry for unweighted vertices: ``(..., B + 1, 4, 4)``."""
        model = np.asarray(model, dtype=np.float64)
        pal = self.palette(model)
        extra = model[..., self.mesh_frame, :, :] if self.mesh_frame is not None else np.broadcast_to(np.eye(4), model.shape[:-3] + (4, 4))
        return np.concatenate([pal, extra[..., None, :, :]], axis=-3)

    def skin(
        self, model: ArrayLike, *, method: Literal["lbs", "dq"] = "lbs", normals: bool = True, backend: Backend = "auto",
        positions: ArrayLike | None = None, base_normals: ArrayLike | None = None,
    ) -> tuple[NDArray, NDArray | None]:
        """Skinned positions and normals for combined matrices ``model`` (``(..., F, 4, 4)``).

        ``positions``/``base_normals`` replace the bind-pose vertices (same count and order), e.g.
        morphed ones: morph targets apply before skinning.
        """
        pal = self.full_palette(model)
        src = self.positions if positions is None else np.ascontiguousarray(positions, dtype=self.positions.dtype)
        if src.shape != self.positions.shape:
            raise ValueError(f"skin: {src.shape} positions for a binding of {self.positions.shape}")
        nrm = (self.normals if base_normals is None else np.ascontiguousarray(base_normals, dtype=self.positions.dtype)) if normals else None
        if method == "dq":
            return dqs(src, nrm, self.indices, self.weights, pal)
        if method != "lbs":
            raise ValueError(f"unknown skinning method {method!r} (expected 'lbs' or 'dq')")
        # indices were built below n_bones + 1 = len(pal): no per-call check
        return lbs(src, nrm, self.indices, self.weights, pal, backend=backend, check=False)


def bone_palette(offsets: ArrayLike, model: ArrayLike, bone_frames: ArrayLike) -> F64:
    """``offsets[i] @ model[bone_frames[i]]``; frames ``< 0`` give ``offsets[i]``."""
    frames = np.asarray(bone_frames, dtype=np.intp)
    model = np.asarray(model, dtype=np.float64)
    comb = np.where((frames >= 0)[:, None, None], model[..., np.maximum(frames, 0), :, :], np.eye(4))
    return np.asarray(offsets, dtype=np.float64) @ comb


# --------------------------------------------------------------------------------------------- LBS


def lbs_numpy(
    positions: ArrayLike, normals: ArrayLike | None, indices: ArrayLike, weights: ArrayLike, palette: ArrayLike
) -> tuple[F64, F64 | None]:
    """Reference linear blend skinning in NumPy (float64): ``palette`` is ``(..., P, 4, 4)``."""
    p = np.asarray(positions, dtype=np.float64)
    idx = np.asarray(indices, dtype=np.intp)
    w = np.asarray(weights, dtype=np.float64)
    pal = np.asarray(palette, dtype=np.float64)
    m = np.einsum("vk,...vkij->...vij", w, pal[..., idx, :, :])
    out = np.einsum("vi,...vij->...vj", p, m[..., :3, :3]) + m[..., 3, :3]
    nout = None
    if normals is not None:
        npal = normal_palette(pal)
        nm = np.einsum("vk,...vkij->...vij", w, npal[..., idx, :3, :3])
        nout = np.einsum("vi,...vij->...vj", np.asarray(normals, dtype=np.float64), nm)
        ln = np.linalg.norm(nout, axis=-1, keepdims=True)
        nout = np.divide(nout, ln, out=np.zeros_like(nout), where=ln > 0)
    return out, nout


def _kernel():  # type: ignore[no-untyped-def]
    """The numba kernel (module ``._kernels``, imported on first use to keep numba out of import time)."""
    from ._kernels import lbs_kernel

    return lbs_kernel




def pack_palette(palette: ArrayLike, dtype: np.dtype | type = np.float32) -> NDArray:
    """``(..., P, 4, 4)`` palettes as one 64-byte-aligned flat array of 16 floats per entry."""
    pal = np.asarray(palette)
    out = aligned_empty((pal.size,), dtype)
    out[:] = pal.reshape(-1)
    return out


#: Relative tolerance on ``Pᵢ·Pᵢᵀ = D`` for normals to share the position blend.
SHARED_NORMAL_TOL = 1e-5


def shared_normal_correction(palette: ArrayLike, tol: float = SHARED_NORMAL_TOL) -> tuple[NDArray[np.bool_], F64]:
    """Per character of ``(N, P, 4, 4)`` palettes: can normals share the position blend, and ``G``.

    When every entry's 3x3 part has the same ``D = Pᵢ·Pᵢᵀ`` (rigid bones, possibly under one common
    bind scale), ``Pᵢ⁻ᵀ = D⁻¹·Pᵢ`` exactly, so ``Σ wᵢ·Pᵢ⁻ᵀ = D⁻¹·Σ wᵢ·Pᵢ``: the normal is
    ``(n·G)·M`` with ``G = D⁻¹`` and ``M`` the blended position matrix, one blend instead of two.
    Returns ``(ok (N,), G (N, 3, 4))`` (``G`` padded with a zero 4th column; identity where not ok).
    """
    pal = np.asarray(palette, dtype=np.float64)
    a = pal[..., :3, :3]
    d = a @ np.swapaxes(a, -1, -2)
    scale = np.abs(d).max(axis=(-3, -2, -1))
    ok = np.abs(d - d[:, :1]).max(axis=(-3, -2, -1)) <= tol * np.maximum(scale, 1e-300)
    det = np.linalg.det(d[:, 0])
    ok &= np.abs(det) > 1e-12 * scale**3
    G = np.zeros(ok.shape + (3, 4))
    G[..., :3, :3] = np.eye(3)
    if ok.any():
        G[ok, :3, :3] = np.linalg.inv(d[ok, 0])
    return ok, G


def lbs_numba(
    positions: NDArray,
    normals: NDArray | None,
    indices: NDArray,
    weights: NDArray,
    palette: ArrayLike,
    *,
    out: NDArray | None = None,
    out_normals: NDArray | None = None,
    check: bool = True,
) -> tuple[NDArray, NDArray | None]:
    """Fused single-pass LBS in numba. ``palette`` is ``(P, 4, 4)`` or ``(N, P, 4, 4)`` (N characters).

    Works in the dtype of ``positions`` (float32 or float64); results are ``(V, 3)`` or ``(N, V, 3)``.
    ``check`` verifies every index is below ``P`` (one pass over the indices; a
    :class:`SkinBinding` validated them when it was built and skips this).
    """
    dtype = np.dtype(positions.dtype)
    if dtype not in (np.float32, np.float64):
        raise TypeError("lbs_numba: positions must be float32 or float64")
    pal = np.asarray(palette, dtype=np.float64)
    lead = pal.shape[:-3]
    n_chars = int(np.prod(lead)) if lead else 1
    n_pal = pal.shape[-3]
    V, K = indices.shape
    if check and indices.size and int(indices.max()) >= n_pal:
        raise ValueError(f"lbs_numba: palette index {int(indices.max())} but only {n_pal} entries")
    do_n = normals is not None
    from . import _kernels  # (compiled on first use)

    # packed palette, and for normals the shared-blend test (shared_normal_correction), in one pass
    flat = np.ascontiguousarray(pal).reshape(-1)
    P = aligned_empty((pal.size,), dtype)
    G = np.empty(12 * n_chars, dtype)
    shared = np.empty(n_chars, np.bool_)
    every = _kernels.prepare_palettes(flat, SHARED_NORMAL_TOL if do_n else -1.0, P, G, shared)
    NP = P
    if do_n and not every:
        NP = aligned_empty((pal.size,), dtype)
        _kernels.pack_normal_palettes(flat, NP)
    if out is None:
        out = np.empty(lead + (V, 3), dtype)
    if do_n and out_normals is None:
        out_normals = np.empty(lead + (V, 3), dtype)
    src_n = np.ascontiguousarray(normals, dtype=dtype).reshape(-1) if do_n else np.zeros(3, dtype)
    dst_n = out_normals.reshape(-1) if do_n else np.zeros(3, dtype)  # type: ignore[union-attr]
    _kernel()(
        P, NP, G, shared, np.ascontiguousarray(indices).reshape(-1), np.ascontiguousarray(weights, dtype=dtype).reshape(-1), K,
        np.ascontiguousarray(positions).reshape(-1), src_n, out.reshape(-1), dst_n, n_chars, V, n_pal, do_n,
    )
    return out, (out_normals if do_n else None)


def lbs(
    positions: NDArray,
    normals: NDArray | None,
    indices: NDArray,
    weights: NDArray,
    palette: ArrayLike,
    *,
    backend: Backend = "auto",
    check: bool = True,
) -> tuple[NDArray, NDArray | None]:
    """Linear blend skinning with the numba kernel (``"auto"``/``"numba"``) or NumPy (``"numpy"``)."""
    if backend == "numpy":
        return lbs_numpy(positions, normals, indices, weights, palette)
    if backend not in ("auto", "numba"):
        raise ValueError(f"unknown skinning backend {backend!r}")
    try:
        return lbs_numba(positions, normals, indices, weights, palette, check=check)
    except ImportError:  # pragma: no cover - numba is a dependency
        if backend == "numba":
            raise
        return lbs_numpy(positions, normals, indices, weights, palette)


# ------------------------------------------------------------------------------- dual quaternions


def _polar(a: F64) -> tuple[F64, F64]:
    """Row-vector polar split ``A = K · R`` (``K`` symmetric stretch, ``R`` a proper rotation)."""
    u, s, vt = np.linalg.svd(a)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.ones(a.shape[:-1])
    fix[..., -1] = d
    u_f = u * fix[..., None, :]
    r = u_f @ vt
    k = (u_f * (s * fix)[..., None, :]) @ np.swapaxes(u_f, -1, -2)
    return k, r


def dqs(
    positions: ArrayLike, normals: ArrayLike | None, indices: ArrayLike, weights: ArrayLike, palette: ArrayLike
) -> tuple[F64, F64 | None]:
    """Dual-quaternion skinning (Kavan et al. 2007), NumPy, float64; ``palette`` ``(..., P, 4, 4)``.

    Each bone is split into a stretch ``K`` (blended linearly, applied first) and a rigid
    rotation+translation (blended as dual quaternions, sign-aligned to the first influence).
    """
    p = np.asarray(positions, dtype=np.float64)
    idx = np.asarray(indices, dtype=np.intp)
    w = np.asarray(weights, dtype=np.float64)
    pal = np.asarray(palette, dtype=np.float64)
    k, r = _polar(pal[..., :3, :3])
    q = quat.from_matrix(r)
    t = pal[..., 3, :3]
    tq = np.concatenate([t, np.zeros(t.shape[:-1] + (1,))], axis=-1)
    d = 0.5 * quat.multiply(tq, q)
    qv = q[..., idx, :]  # (..., V, K, 4)
    dv = d[..., idx, :]
    sign = np.where(np.sum(qv * qv[..., :1, :], axis=-1) < 0, -1.0, 1.0)
    ws = w * sign
    qb = np.einsum("...vk,...vkc->...vc", ws, qv)
    db = np.einsum("...vk,...vkc->...vc", ws, dv)
    n = np.linalg.norm(qb, axis=-1, keepdims=True)
    n = np.where(n > 0, n, 1.0)
    qb, db = qb / n, db / n
    kb = np.einsum("vk,...vkij->...vij", w, k[..., idx, :, :])
    ps = np.einsum("vi,...vij->...vj", p, kb)
    trans = 2.0 * quat.multiply(db, quat.conjugate(qb))[..., :3]
    out = quat.rotate(qb, ps) + trans
    nout = None
    if normals is not None:
        cof, _ = _cofactor3(kb)
        ns = np.einsum("vi,...vij->...vj", np.asarray(normals, dtype=np.float64), cof)
        nout = quat.rotate(qb, ns)
        ln = np.linalg.norm(nout, axis=-1, keepdims=True)
        nout = np.divide(nout, ln, out=np.zeros_like(nout), where=ln > 0)
    return out, nout
