"""CPU skinning throughput (one core) against the memory-bandwidth limit measured in the same run.

Synthetic mesh as in peer-baselines §5: 64 bones, 4 influences per vertex, float32 positions and
weights, uint8 palette indices (kinema's packed layout), rigid bone matrices. Timed through
``kinema.anim.skinning.lbs_numba`` (palette packing and inverse-transposes included, the index
check off as in ``SkinBinding.skin``), best of several calls.

The limit is ``memory_bandwidth / bytes per vertex-influence`` of the reference layout that
peer-baselines §1 uses to define the skinning floor: float32 positions 12 + int32 indices 4K +
float32 weights 4K + output 12 bytes per vertex (56 B for K = 4; +24 B with normals). kinema's
packed layout moves less (uint8 indices: 44 B), which is how it gets closer to that limit; the
``*_own_bytes`` figures divide by what kinema's layout really moves instead (a plain streaming
numba loop, which like this kernel pays the write-allocate, reaches about half of the NumPy copy
figure). 1M vertices (44 MB) and a 512 MB copy between calls keep it out of the (480 MB) L3.
The bandwidth copy (NumPy ``copyto`` of 512 MB float32) and the skinning calls alternate, so both
see the same machine load; each figure is the best over the repetitions.

Normals: the bones here are rigid, so every palette entry has the same ``P·Pᵀ`` and
``lbs_numba`` takes the normals from the position blend (one blend per vertex instead of two,
exact: :func:`kinema.anim.skinning.shared_normal_correction`); sheared palettes fall back to
blending the inverse-transposes.
"""

from __future__ import annotations

import time

import numpy as np

from .common import Result, timeit

NAME = "skinning"


def _mesh(nv: int, k: int, bones: int, seed: int = 0):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    pos = rng.standard_normal((nv, 3)).astype(np.float32)
    nrm = rng.standard_normal((nv, 3)).astype(np.float32)
    idx = rng.integers(0, bones, (nv, k)).astype(np.uint8)
    w = rng.random((nv, k)).astype(np.float32)
    w /= w.sum(axis=1, keepdims=True)
    q, _ = np.linalg.qr(rng.standard_normal((bones, 3, 3)))
    pal = np.zeros((bones, 4, 4))
    pal[:, :3, :3] = q
    pal[:, 3, :3] = rng.standard_normal((bones, 3))
    pal[:, 3, 3] = 1.0
    return pos, nrm, idx, w, pal


def run(quick: bool = False) -> list[Result]:
    from kinema.anim.skinning import lbs_numba, lbs_numpy

    nv = 250_000 if quick else 1_000_000
    k, bones = 4, 64
    reps = 5 if quick else 15
    mb = 128 if quick else 512
    src = np.ones(mb * 2**20 // 4, np.float32)
    dst = np.zeros_like(src)
    pos, nrm, idx, w, pal = _mesh(nv, k, bones)
    out = np.empty((nv, 3), np.float32)
    out_n = np.empty((nv, 3), np.float32)
    # correctness on a slice before timing
    ref, ref_n = lbs_numpy(pos[:1000], nrm[:1000], idx[:1000], w[:1000], pal)
    got, got_n = lbs_numba(pos[:1000], nrm[:1000], idx[:1000], w[:1000], pal)
    assert np.abs(got - ref).max() < 1e-4 and np.abs(got_n - ref_n).max() < 1e-4
    # check=False: the per-call index check is a full pass over the indices; SkinBinding (what
    # SceneAnimator.skin uses) validates them once when packing and skips it the same way
    calls = {False: lambda: lbs_numba(pos, None, idx, w, pal, out=out, check=False),
             True: lambda: lbs_numba(pos, nrm, idx, w, pal, out=out, out_normals=out_n, check=False)}
    for f in calls.values():
        f()
    copy_t: list[float] = []
    skin_t: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(reps):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        copy_t.append(time.perf_counter() - t0)
        for normals, f in calls.items():
            t0 = time.perf_counter()
            f()
            skin_t[normals].append(time.perf_counter() - t0)
    gbs = 2 * src.nbytes / min(copy_t) / 1e9
    results = [Result("memory_bandwidth", gbs, "GB/s", notes=f"numpy copyto {mb} MB float32, read+write, best of {reps}, interleaved with the skinning calls")]
    for normals in (False, True):
        best, med = min(skin_t[normals]), float(np.median(skin_t[normals]))
        own = 12 + k + 4 * k + 12 + (24 if normals else 0)  # what kinema's layout moves per vertex
        ref_bytes = 12 + 4 * k + 4 * k + 12 + (24 if normals else 0)  # peer-baselines §1 reference layout
        vi = nv * k / best
        label = "positions_normals" if normals else "positions"
        results.append(
            Result(
                f"skinning_lbs_{label}", vi / 1e6, "M vertex-influences/s",
                peer=f"memory-bandwidth limit ({gbs:.1f} GB/s / {ref_bytes / k:.0f} B per influence, reference layout)",
                peer_value=gbs * 1e9 / (ref_bytes / k) / 1e6,
                notes=f"{nv} vertices x {k} influences, {bones} bones, float32/uint8, one core; {nv / best / 1e6:.0f} M vertices/s, "
                f"median {nv * k / med / 1e6:.0f} M vi/s",
            )
        )
        results.append(
            Result(
                f"skinning_lbs_{label}_own_bytes", own * nv / best / 1e9, "GB/s moved",
                peer=f"memory bandwidth ({own / k:.2f} B per influence in kinema's layout)", peer_value=gbs,
            )
        )
    # the NumPy fallback on a smaller slice (it is ~10-30x slower)
    m = nv // 10
    tn, _ = timeit(lambda: lbs_numpy(pos[:m], None, idx[:m], w[:m], pal), reps=3, warmup=1)
    tb, _ = timeit(lambda: lbs_numba(pos[:m], None, idx[:m], w[:m], pal, out=out[:m]), reps=reps, warmup=1)
    results.append(Result("skinning_numpy_fallback", m * k / tn / 1e6, "M vertex-influences/s", peer="kinema numba kernel", peer_value=m * k / tb / 1e6,
                          notes=f"{m} vertices, float64 einsum reference"))
    return results
