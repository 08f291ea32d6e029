"""Morph-target blending throughput (one core) against the memory-bandwidth bound measured in the same run.

Issue #12's figure: 100k vertices × 64 channels, every weight non-zero, blended per call by
``kinema.morph.blend_positions`` (float32 deltas, ``out=`` given). The bound is
``memory_bandwidth / 12 B per vertex-channel``: each channel's delta (3 float32) must be read once;
base and output (24 B per vertex) are amortised over the channels. The peer is NumPy in the same
run: ``base + einsum('t,tvc->vc', w, deltas)`` on the same float32 arrays (which NumPy hands to
BLAS as a matrix-vector product, itself memory bound).

The bandwidth copy (NumPy ``copyto`` of 512 MB float32, read + write) and the blend calls
alternate, so both see the same machine load; each figure is the best over the repetitions.
The 77 MB of deltas do not fit the cache, so every call streams them from memory.
"""

from __future__ import annotations

import time

import numpy as np

from .common import Result

NAME = "morph"


def run(quick: bool = False) -> list[Result]:
    from kinema.morph import blend_numpy, blend_positions

    nv, nt = 100_000, 64
    reps = 5 if quick else 15
    mb = 128 if quick else 512
    rng = np.random.default_rng(0)
    base = rng.standard_normal((nv, 3)).astype(np.float32)
    deltas = (rng.standard_normal((nt, nv, 3)) * 0.1).astype(np.float32)
    w = (rng.random(nt) * 0.9 + 0.05).astype(np.float32)
    out = np.empty_like(base)
    # correctness before timing
    ref = blend_numpy(base[:2000], deltas[:, :2000], w)
    assert np.abs(blend_positions(base[:2000], deltas[:, :2000], w) - ref).max() <= 1e-5 * np.abs(ref).max()
    src = np.ones(mb * 2**20 // 4, np.float32)
    dst = np.zeros_like(src)

    def numpy_blend() -> np.ndarray:
        return base + np.einsum("t,tvc->vc", w, deltas)

    blend_positions(base, deltas, w, out=out)
    numpy_blend()
    copy_t, ours, theirs = [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        copy_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        blend_positions(base, deltas, w, out=out)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        numpy_blend()
        theirs.append(time.perf_counter() - t0)
    gbs = 2 * src.nbytes / min(copy_t) / 1e9
    vc = nv * nt
    bound = gbs * 1e9 / 12 / 1e6
    best, med = min(ours), float(np.median(ours))
    return [
        Result("memory_bandwidth", gbs, "GB/s", notes=f"numpy copyto {mb} MB float32, read+write, best of {reps}, interleaved with the blend calls"),
        Result("morph_blend", vc / best / 1e6, "M vertex-channels/s",
               peer=f"memory-bandwidth bound ({gbs:.1f} GB/s / 12 B per vertex-channel)", peer_value=bound,
               notes=f"{nv} vertices x {nt} channels float32, one core, {best * 1e3:.2f} ms per call (median {med * 1e3:.2f}); "
               f"{deltas.nbytes / best / 1e9:.1f} GB/s of deltas read"),
        Result("morph_blend_vs_numpy", vc / best / 1e6, "M vertex-channels/s", peer="NumPy base + einsum (float32, same arrays)",
               peer_value=vc / min(theirs) / 1e6, notes=f"einsum {min(theirs) * 1e3:.2f} ms per call"),
    ]
