"""Morph blending on the CPU: two-target lerp (ch. 8) and N-channel delta blending (ch. 10).

* :func:`lerp` -- ``P = P_src·(1−s) + P_tgt·s`` (exact at ``s`` = 0 and 1);
* :func:`blend_positions` -- ``P = B + Σ_k w_k·D_k`` with ``D_k = T_k − B`` the mesh's
  ``morph_deltas``, any number of channels;
* :func:`blend_normals` -- the same on normals, then renormalised (the book's ch. 10 CPU path);
* :func:`blend_numpy` -- the NumPy ``einsum`` reference the kernels are tested and benchmarked against.

Arrays in, arrays out: ``base (V, 3)``, ``deltas (T, V, 3)`` float32, ``weights (T,)``; ``out``
(optional, ``(V, 3)`` contiguous) is filled and returned. Hot loops are numba (:mod:`._kernels`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["lerp", "lerp_normals", "blend_positions", "blend_normals", "blend_numpy", "normalize_rows"]

Floats = NDArray[np.floating]


def _kernels():  # type: ignore[no-untyped-def]
    from . import _kernels

    return _kernels


def _float(a: ArrayLike, what: str) -> Floats:
    arr = np.asarray(a)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float32)
    arr = np.ascontiguousarray(arr)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"{what} must be (V, 3), got shape {arr.shape}")
    return arr


def _out(out: NDArray | None, shape: tuple[int, ...], dtype: np.dtype, what: str) -> Floats:
    if out is None:
        return np.empty(shape, dtype)
    if out.shape != shape or out.dtype not in (np.float32, np.float64) or not out.flags.c_contiguous:
        raise InputError(f"{what}: out must be a C-contiguous float array of shape {shape}, got {out.shape} {out.dtype}")
    return out


def lerp(source: ArrayLike, target: ArrayLike, s: float, out: NDArray | None = None) -> Floats:
    """Two-target morph ``source·(1−s) + target·s`` of ``(V, 3)`` arrays (book ch. 8).

    Raises :class:`~kinema.errors.InputError` when the vertex counts differ (the book's rule 2a).
    """
    a = _float(source, "lerp: source")
    b = _float(target, "lerp: target")
    if a.shape != b.shape:
        raise InputError(f"lerp: source has {len(a)} vertices but target has {len(b)}")
    if b.dtype != a.dtype:
        b = b.astype(a.dtype)
    res = _out(out, a.shape, a.dtype, "lerp")
    if res.dtype != a.dtype:
        a, b = a.astype(res.dtype), b.astype(res.dtype)
    _kernels().lerp_kernel(a.reshape(-1), b.reshape(-1), res.dtype.type(s), res.reshape(-1))
    return res


def lerp_normals(source: ArrayLike, target: ArrayLike, s: float, out: NDArray | None = None, *, renormalize: bool = True) -> Floats:
    """Normal lerp; renormalised unless ``renormalize=False`` (the book's ch. 8 behaviour)."""
    res = lerp(source, target, s, out)
    if renormalize:
        _kernels().normalize_kernel(res)
    return res


def _check_blend(base: ArrayLike, deltas: ArrayLike, weights: ArrayLike, what: str) -> tuple[Floats, Floats, Floats]:
    b = _float(base, f"{what}: base")
    d = np.asarray(deltas)
    if d.ndim != 3 or d.shape[1:] != b.shape:
        raise InputError(f"{what}: deltas must be (targets, {len(b)}, 3) for a base of {len(b)} vertices, got shape {d.shape}")
    if d.dtype not in (np.float32, np.float64):
        d = d.astype(np.float32)
    d = np.ascontiguousarray(d)
    w = np.ascontiguousarray(np.asarray(weights, dtype=d.dtype).reshape(-1))
    if len(w) != len(d):
        raise InputError(f"{what}: {len(w)} weights for {len(d)} morph targets")
    return b, d, w


def blend_positions(base: ArrayLike, deltas: ArrayLike, weights: ArrayLike, out: NDArray | None = None) -> Floats:
    """``base + Σ_k weights[k]·deltas[k]`` for ``base (V, 3)``, ``deltas (T, V, 3)``, ``weights (T,)``.

    The result has ``base``'s float type (float32 for other types) unless ``out`` is given. Channels
    with weight exactly 0 cost nothing; all weights 0 give ``base`` exactly.
    """
    b, d, w = _check_blend(base, deltas, weights, "blend_positions")
    res = _out(out, b.shape, b.dtype, "blend_positions")
    if b.dtype != res.dtype:
        b = b.astype(res.dtype)
    _kernels().blend_kernel(b.reshape(-1), d.reshape(len(d), b.size), w, res.reshape(-1))
    return res


def blend_normals(base_normals: ArrayLike, normal_deltas: ArrayLike, weights: ArrayLike, out: NDArray | None = None) -> Floats:
    """``normalize(N_base + Σ_k weights[k]·ΔN_k)`` per vertex (zero-length results stay zero)."""
    b, d, w = _check_blend(base_normals, normal_deltas, weights, "blend_normals")
    res = _out(out, b.shape, b.dtype, "blend_normals")
    if b.dtype != res.dtype:
        b = b.astype(res.dtype)
    k = _kernels()
    k.blend_kernel(b.reshape(-1), d.reshape(len(d), b.size), w, res.reshape(-1))
    k.normalize_kernel(res)
    return res


def normalize_rows(v: NDArray) -> NDArray:
    """Normalise the rows of a contiguous ``(V, 3)`` float array in place and return it."""
    _kernels().normalize_kernel(v)
    return v


def blend_numpy(base: ArrayLike, deltas: ArrayLike, weights: ArrayLike) -> NDArray[np.float64]:
    """Reference ``B + einsum('t,tvc->vc', w, D)`` in float64 (tests and the benchmark's baseline)."""
    b = np.asarray(base, dtype=np.float64)
    return b + np.einsum("t,tvc->vc", np.asarray(weights, dtype=np.float64), np.asarray(deltas, dtype=np.float64))
