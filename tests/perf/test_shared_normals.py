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


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_compiled_palette_preparation_equals_the_numpy_reference(dtype):
    """``_kernels.prepare_palettes`` / ``pack_normal_palettes`` (what lbs_numba runs each call) give
    the packed palette, the shared test, ``G`` and the normal palette of the NumPy functions, for
    rigid, commonly scaled, sheared and singular palettes of several characters at once."""
    from kinema.anim import _kernels
    from kinema.anim.skinning import SHARED_NORMAL_TOL, pack_palette

    rng = np.random.default_rng(7)
    singular = _palette(rng, 4)
    singular[2, :3, 2] = 0.0  # a zero-scale bone: no inverse
    pals = np.stack([_palette(rng, 4), _palette(rng, 4, common=(1.0, 2.0, 0.5)), _palette(rng, 4, rigid=False), singular])
    P = np.empty(pals.size, dtype)
    G = np.empty(12 * len(pals), dtype)
    shared = np.empty(len(pals), np.bool_)
    every = _kernels.prepare_palettes(pals.reshape(-1), SHARED_NORMAL_TOL, P, G, shared)
    ok, G_ref = shared_normal_correction(pals)
    assert shared.tolist() == ok.tolist() == [True, True, False, False] and not every
    np.testing.assert_array_equal(P, pack_palette(pals, dtype))
    np.testing.assert_allclose(G.reshape(-1, 3, 4), G_ref, rtol=1e-6 if dtype == np.float32 else 1e-12, atol=1e-7)
    NP = np.empty(pals.size, dtype)
    _kernels.pack_normal_palettes(pals.reshape(-1), NP)
    np.testing.assert_allclose(NP, pack_palette(normal_palette(pals), dtype), rtol=1e-6 if dtype == np.float32 else 1e-12, atol=1e-7)
    assert _kernels.prepare_palettes(pals[:2].reshape(-1), SHARED_NORMAL_TOL, P, G, shared[:2])  # (both rigid or one scale: every one shares)
    assert not _kernels.prepare_palettes(pals[:2].reshape(-1), -1.0, P, G, shared[:2]) and not shared[:2].any()  # positions only: not tested
    np.testing.assert_array_equal(G[:24].reshape(2, 3, 4), np.broadcast_to(np.eye(3, 4), (2, 3, 4)))
