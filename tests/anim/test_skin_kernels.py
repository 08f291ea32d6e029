"""The compiled skinning loops and the crowd's key search, against NumPy references.

The whole-loop skinning intrinsics normalise float32 normals 8 at a time in blocks of
``NORM_BLOCK`` vertices and use 4-float stores for every vertex but the last: these tests cross
the block boundaries, put zero normals inside and at the end of blocks, and check nothing is
written past each character's output.
"""

import numba
import numpy as np
import pytest

from kinema.anim._kernels import NORM_BLOCK, _search
from kinema.anim.skinning import lbs_numba, lbs_numpy, shared_normal_correction


@numba.njit(cache=False)
def _k1(times, lo, hi, t):  # pragma: no cover - compiled
    k1, k2, s = _search(times, lo, hi, t)
    return k1, k2, s


def _ref_search(times, lo, hi, t):
    if t <= times[lo]:
        k1 = lo
    elif t >= times[hi - 1]:
        k1 = hi - 1
    else:
        k1 = lo + int(np.searchsorted(times[lo:hi], t, side="right")) - 1
    k2 = min(k1 + 1, hi - 1)
    dt = times[k2] - times[k1]
    s = (t - times[k1]) / (dt if dt != 0 else 1.0)
    return k1, k2, min(max(s, 0.0), 1.0)


@pytest.mark.parametrize("kind", ["uniform", "random", "duplicates", "clustered"])
def test_key_search_is_the_last_key_at_or_before_t(kind):
    rng = np.random.default_rng(len(kind))
    n = 40
    if kind == "uniform":
        keys = np.arange(n) * 80.0
    elif kind == "random":
        keys = np.sort(rng.random(n) * 1000)
    elif kind == "duplicates":
        keys = np.sort(rng.integers(0, 12, n).astype(np.float64) * 10)
    else:  # most keys bunched at the start: the even-spacing guess is far off
        keys = np.sort(np.concatenate([rng.random(n - 3), [500.0, 900.0, 1000.0]]))
    times = np.concatenate([[-5.0, -4.0], keys, [2e4]])  # the track is [2, 2 + n) of a longer array
    lo, hi = 2, 2 + n
    probes = np.concatenate([keys, keys + 1e-9, keys - 1e-9, rng.uniform(keys[0] - 50, keys[-1] + 50, 200)])
    for t in probes:
        got = _k1(times, lo, hi, float(t))
        want = _ref_search(times, lo, hi, float(t))
        assert got[:2] == want[:2], (kind, t)
        assert got[2] == pytest.approx(want[2], abs=1e-12)


def _palette(rng, bones, common=None):
    q, _ = np.linalg.qr(rng.standard_normal((bones, 3, 3)))
    pal = np.zeros((bones, 4, 4))
    pal[:, :3, :3] = q
    pal[:, 3, :3] = rng.standard_normal((bones, 3))
    pal[:, 3, 3] = 1.0
    if common is not None:
        pal = np.diag([*common, 1.0]) @ pal
    return pal


@pytest.mark.parametrize("k", [1, 2, 3, 4])
@pytest.mark.parametrize("nv", [NORM_BLOCK - 1, NORM_BLOCK, NORM_BLOCK + 1, 2 * NORM_BLOCK, 2 * NORM_BLOCK + 1, 203])
@pytest.mark.parametrize("common", [None, (1.3, 0.6, 1.0)])
def test_loops_across_normalisation_blocks(k, nv, common):
    rng = np.random.default_rng(k * 1000 + nv)
    bones, chars = 7, 2
    pal = np.stack([_palette(rng, bones, common) for _ in range(chars)])
    assert shared_normal_correction(pal)[0].all()  # the shared-blend path (rigid, or one bind scale)
    pos = rng.standard_normal((nv, 3)).astype(np.float32)
    nrm = rng.standard_normal((nv, 3)).astype(np.float32)
    zero = [5, NORM_BLOCK - 1, nv - 1]  # inside a block, a block's last vertex, the very last one
    nrm[[z for z in zero if z < nv]] = 0.0
    idx = rng.integers(0, bones, (nv, k)).astype(np.uint8)
    w = rng.random((nv, k)).astype(np.float32)
    w /= w.sum(axis=1, keepdims=True)
    size = chars * nv * 3
    buf_p = np.full(size + 8, 7.0, np.float32)  # sentinels after the output
    buf_n = np.full(size + 8, 7.0, np.float32)
    out_p = buf_p[:size].reshape(chars, nv, 3)
    out_n = buf_n[:size].reshape(chars, nv, 3)
    lbs_numba(pos, nrm, idx, w, pal, out=out_p, out_normals=out_n)
    rp, rn = lbs_numpy(pos, nrm, idx, w, pal)
    assert np.all(buf_p[size:] == 7.0) and np.all(buf_n[size:] == 7.0)
    assert np.abs(out_p - rp).max() < 2e-5
    assert np.abs(out_n - rn).max() < 2e-6
    lengths = np.linalg.norm(out_n, axis=-1)
    nonzero = np.ones(nv, bool)
    nonzero[[z for z in zero if z < nv]] = False
    np.testing.assert_allclose(lengths[:, nonzero], 1.0, atol=1e-6)
    assert np.all(out_n[:, ~nonzero] == 0.0)
    # positions only: the same loops without normals
    buf_p[:] = 7.0
    lbs_numba(pos, None, idx, w, pal, out=out_p)
    assert np.all(buf_p[size:] == 7.0)
    assert np.abs(out_p - rp).max() < 2e-5
