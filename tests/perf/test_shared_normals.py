"""Normals from the position blend (shared P·Pᵀ) equal the inverse-transpose blend, every code path."""

import numpy as np
import pytest

from kinema.anim.skinning import lbs_numba, lbs_numpy, normal_palette, shared_normal_correction


def _palette(rng, bones, common=None, rigid=True):
    q, _ = np.linalg.qr(rng.standard_normal((bones, 3, 3)))
    pal = np.zeros((bones, 4, 4))
    pal[:, :3, :3] = q if rigid else q * rng.uniform(0.5, 2.0, (bones, 3, 1))
    pal[:, 3, :3] = rng.standard_normal((bones, 3))
    pal[:, 3, 3] = 1.0
    if common is not None:  # one bind scale applied first (row vectors: S·R)
        pal = np.diag([*common, 1.0]) @ pal
    return pal


def test_correction_is_the_inverse_transpose_factor():
    rng = np.random.default_rng(1)
    pal = _palette(rng, 6, common=(1.0, 2.0, 0.5))
    ok, G = shared_normal_correction(pal[None])
    assert ok.tolist() == [True]
    # Pᵢ⁻ᵀ = D⁻¹ Pᵢ for every bone, with D⁻¹ = G (independently: NumPy's inverse-transpose)
    np.testing.assert_allclose(normal_palette(pal)[:, :3, :3], G[0, :, :3] @ pal[:, :3, :3], atol=1e-12)
    ok2, _ = shared_normal_correction(_palette(rng, 6, rigid=False)[None])
    assert ok2.tolist() == [False]


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("nv", [1, 2, 3, 8, 9])
@pytest.mark.parametrize("kind", ["rigid", "common_scale", "sheared"])
def test_lbs_normals_match_numpy(k, nv, kind):
    rng = np.random.default_rng(k * 100 + nv)
    bones = 5
    pal = _palette(rng, bones, common=(1.3, 0.6, 1.0) if kind == "common_scale" else None, rigid=kind != "sheared")
    pos = rng.standard_normal((nv, 3)).astype(np.float32)
    nrm = rng.standard_normal((nv, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    idx = rng.integers(0, bones, (nv, k)).astype(np.uint8)
    w = rng.random((nv, k)).astype(np.float32)
    w /= w.sum(axis=1, keepdims=True)
    ok, _ = shared_normal_correction(pal[None])
    assert bool(ok[0]) == (kind != "sheared")
    p, n = lbs_numba(pos, nrm, idx, w, pal)
    rp, rn = lbs_numpy(pos, nrm, idx, w, pal)
    assert np.abs(p - rp).max() < 2e-5
    assert np.abs(n - rn).max() < 2e-5
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=2e-6)
