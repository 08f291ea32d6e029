"""numba kernels for morphing: two-target lerp, N-channel delta blend, normal renormalisation.

All arrays are flat and contiguous (``(V, 3)`` viewed as ``(3V,)``, deltas as ``(T, 3V)``), so the
inner loops are unit-stride. The blend walks the vertices in blocks that stay in L1; inside a block
it streams eight channels' delta rows at a time (one read-modify-write of the block per eight
channels, then one pass of four and single channels for the rest), skipping channels whose weight
is exactly zero. Each delta byte is read once, which is what makes the kernel memory-bandwidth
bound for large ``T·V``. The inner loops index block *views* from 0: with ``out[i]`` for
``i in range(start, end)`` numba keeps its negative-index wraparound select, which stops LLVM from
vectorising (the earlier kernel ran scalar at about half the bandwidth); from 0 the loops compile
to AVX2 FMAs (checked with ``blend_kernel.inspect_asm()``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["lerp_kernel", "blend_kernel", "normalize_kernel"]

_njit = numba.njit(cache=True, boundscheck=False, nogil=True)
_njit_fast = numba.njit(cache=True, boundscheck=False, nogil=True, fastmath=True)

#: floats per block (a multiple of 3): 1024 vertices, 12 KB of float32 accumulators (L1 keeps them
#: beside the eight 12 KB delta rows streaming through it)
BLOCK = 3072


@_njit
def lerp_kernel(a, b, s, out):  # type: ignore[no-untyped-def]
    """``out = a·(1−s) + b·s`` (exactly ``a`` at s = 0 and ``b`` at s = 1; no fast-math on purpose)."""
    r = 1.0 - s
    for i in range(a.size):
        out[i] = a[i] * r + b[i] * s


@_njit_fast
def blend_kernel(base, deltas, weights, out):  # type: ignore[no-untyped-def]
    """``out = base + Σ_t weights[t]·deltas[t]`` over flat ``base (n,)``, ``deltas (T, n)``."""
    n = base.size
    nt = deltas.shape[0]
    # compact the non-zero channels once
    act = np.empty(nt, np.int64)
    na = 0
    for t in range(nt):
        if weights[t] != 0.0:
            act[na] = t
            na += 1
    for start in range(0, n, BLOCK):
        end = min(start + BLOCK, n)
        # block views indexed from 0: LLVM then sees non-negative unit-stride indices and vectorises
        o = out[start:end]
        b = base[start:end]
        m = o.size
        for i in range(m):
            o[i] = b[i]
        j = 0
        while j + 8 <= na:
            t0, t1, t2, t3 = act[j], act[j + 1], act[j + 2], act[j + 3]
            t4, t5, t6, t7 = act[j + 4], act[j + 5], act[j + 6], act[j + 7]
            w0, w1, w2, w3 = weights[t0], weights[t1], weights[t2], weights[t3]
            w4, w5, w6, w7 = weights[t4], weights[t5], weights[t6], weights[t7]
            d0, d1, d2, d3 = deltas[t0, start:end], deltas[t1, start:end], deltas[t2, start:end], deltas[t3, start:end]
            d4, d5, d6, d7 = deltas[t4, start:end], deltas[t5, start:end], deltas[t6, start:end], deltas[t7, start:end]
            for i in range(m):
                o[i] += ((w0 * d0[i] + w1 * d1[i]) + (w2 * d2[i] + w3 * d3[i])) + ((w4 * d4[i] + w5 * d5[i]) + (w6 * d6[i] + w7 * d7[i]))
            j += 8
        if j + 4 <= na:
            t0, t1, t2, t3 = act[j], act[j + 1], act[j + 2], act[j + 3]
            w0, w1, w2, w3 = weights[t0], weights[t1], weights[t2], weights[t3]
            d0, d1, d2, d3 = deltas[t0, start:end], deltas[t1, start:end], deltas[t2, start:end], deltas[t3, start:end]
            for i in range(m):
                o[i] += (w0 * d0[i] + w1 * d1[i]) + (w2 * d2[i] + w3 * d3[i])
            j += 4
        while j < na:
            t0 = act[j]
            w0 = weights[t0]
            d0 = deltas[t0, start:end]
            for i in range(m):
                o[i] += w0 * d0[i]
            j += 1


@_njit_fast
def normalize_kernel(v):  # type: ignore[no-untyped-def]
    """Normalise ``(V, 3)`` rows in place; zero rows stay zero."""
    for i in range(v.shape[0]):
        x, y, z = v[i, 0], v[i, 1], v[i, 2]
        ln = np.sqrt(x * x + y * y + z * z)
        if ln > 0.0:
            inv = 1.0 / ln
            v[i, 0] = x * inv
            v[i, 1] = y * inv
            v[i, 2] = z * inv
