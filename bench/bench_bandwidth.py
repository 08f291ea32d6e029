"""Memory bandwidth of this machine: the physical limit later benchmarks are held against.

NumPy ``copyto`` of large float32 arrays, counted STREAM-style (read + write, no write-allocate),
best of several repetitions; plus the same copy as a one-pass numba loop (the kind of kernel
kinema's skinning uses), reported against the NumPy figure.
"""

from __future__ import annotations

import numpy as np

from .common import Result, timeit

NAME = "bandwidth"


def measure_copy_gbs(mb: int = 512, reps: int = 7) -> float:
    n = mb * 2**20 // 4
    src = np.ones(n, np.float32)
    dst = np.zeros(n, np.float32)
    best, _ = timeit(lambda: np.copyto(dst, src), reps=reps)
    return 2 * src.nbytes / best / 1e9


def run(quick: bool = False) -> list[Result]:
    mb = 128 if quick else 512
    reps = 3 if quick else 7
    numpy_gbs = measure_copy_gbs(mb, reps)
    results = [Result("memory_bandwidth", numpy_gbs, "GB/s", notes=f"numpy copyto {mb} MB float32, read+write, best of {reps}")]
    try:
        import numba

        @numba.njit(cache=False, fastmath=True)
        def copy_kernel(dst, src):  # pragma: no cover - compiled
            for i in range(src.shape[0]):
                dst[i] = src[i]

        n = mb * 2**20 // 4
        src = np.ones(n, np.float32)
        dst = np.zeros(n, np.float32)
        copy_kernel(dst[:16], src[:16])
        best, _ = timeit(lambda: copy_kernel(dst, src), reps=reps)
        results.append(Result("numba_copy_bandwidth", 2 * src.nbytes / best / 1e9, "GB/s", peer="memory_bandwidth (numpy copyto)", peer_value=numpy_gbs))
    except ImportError:
        pass
    return results
