"""Spec ch08-11 §4 items 1-6 and 20-25: two-target lerp and N-channel blending (hand-worked values)."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.morph import blend_normals, blend_numpy, blend_positions, lerp, lerp_normals


def test_lerp_worked_examples() -> None:
    # §4.1: lerp(10, 20, 0.5) == 15; vector form (10,0,0)->(20,4,-2) at 0.25 -> (12.5, 1, -0.5)
    assert lerp([[10.0, 0, 0]], [[20.0, 0, 0]], 0.5)[0, 0] == 15.0
    got = lerp(np.array([[10.0, 0, 0]]), np.array([[20.0, 4, -2]]), 0.25)
    np.testing.assert_allclose(got, [[12.5, 1.0, -0.5]], atol=0)


def test_lerp_endpoints_bitwise() -> None:
    # §4.2: float32 (1-s)a + sb is exactly a at s=0 and b at s=1
    rng = np.random.default_rng(1)
    a = rng.standard_normal((5000, 3)).astype(np.float32) * 100
    b = rng.standard_normal((5000, 3)).astype(np.float32) * 100
    assert np.array_equal(lerp(a, b, 0.0), a)
    assert np.array_equal(lerp(a, b, 1.0), b)
    mid = lerp(a, b, 0.3)
    assert mid.dtype == np.float32
    np.testing.assert_allclose(mid, 0.7 * a.astype(np.float64) + 0.3 * b, rtol=1e-5, atol=1e-4)


def test_lerp_normals_book_and_renormalised() -> None:
    # §4.4: (0,0,1) -> (0,1,0) at 0.5: book (0,.5,.5); renormalised (0,.70711,.70711)
    src, tgt = np.array([[0.0, 0, 1]]), np.array([[0.0, 1, 0]])
    np.testing.assert_allclose(lerp_normals(src, tgt, 0.5, renormalize=False), [[0, 0.5, 0.5]], atol=1e-12)
    np.testing.assert_allclose(lerp_normals(src, tgt, 0.5), [[0, 0.70711, 0.70711]], atol=1e-5)


def test_vertex_count_mismatch() -> None:
    # §4.6
    with pytest.raises(InputError, match="3 vertices but target has 4"):
        lerp(np.zeros((3, 3)), np.zeros((4, 3)), 0.5)
    with pytest.raises(InputError, match="deltas must be"):
        blend_positions(np.zeros((3, 3)), np.zeros((2, 4, 3), np.float32), [1, 1])
    with pytest.raises(InputError, match="1 weights for 2 morph targets"):
        blend_positions(np.zeros((3, 3)), np.zeros((2, 3, 3), np.float32), [1])


def test_blend_worked_example() -> None:
    # §4.20: base 0, T1 (1,0,0), T2 (0,2,0), w (.5,.5) -> (0.5, 1, 0)
    base = np.zeros((1, 3), np.float32)
    deltas = np.array([[[1, 0, 0]], [[0, 2, 0]]], np.float32)
    np.testing.assert_array_equal(blend_positions(base, deltas, [0.5, 0.5]), [[0.5, 1.0, 0.0]])


def test_blend_zero_weights_and_filler_targets() -> None:
    # §4.21: all weights 0 -> base exactly; a base bound as filler target (delta 0) changes nothing
    rng = np.random.default_rng(2)
    base = rng.standard_normal((777, 3)).astype(np.float32)
    deltas = rng.standard_normal((5, 777, 3)).astype(np.float32)
    assert np.array_equal(blend_positions(base, deltas, np.zeros(5)), base)
    filled = np.concatenate([deltas[:2], np.zeros((2, 777, 3), np.float32)])
    w = np.array([0.3, 0.6, 0.9, 5.0])
    np.testing.assert_array_equal(blend_positions(base, filled, w), blend_positions(base, deltas[:2], w[:2]))


def test_blend_exaggeration() -> None:
    # §4.22: w = 2 -> base + 2 (T - base)
    base = np.array([[1.0, 2, 3]])
    target = np.array([[2.0, 0, 3]])
    got = blend_positions(base, (target - base)[None].astype(np.float32), [2.0])
    np.testing.assert_allclose(got, [[3.0, -2.0, 3.0]], atol=0)


def test_blend_normals_renormalised() -> None:
    # §4.23: base (0,0,1), T (0,1,0): w=1 -> (0,1,0); w=.5 -> (0,.7071,.7071)
    base = np.array([[0.0, 0, 1]], np.float32)
    d = (np.array([[0.0, 1, 0]]) - base)[None].astype(np.float32)
    np.testing.assert_allclose(blend_normals(base, d, [1.0]), [[0, 1, 0]], atol=1e-7)
    np.testing.assert_allclose(blend_normals(base, d, [0.5]), [[0, 0.70711, 0.70711]], atol=1e-5)
    # zero-length blended normal stays zero (no NaN)
    z = blend_normals(base, (-base)[None], [1.0])
    assert np.array_equal(z, np.zeros((1, 3)))


@pytest.mark.parametrize("n_targets", [1, 3, 4, 7, 20, 64, 65])
def test_blend_many_channels_matches_einsum(n_targets: int) -> None:
    # §4.24: N >= 64 channels match B + Σ w_k D_k to 1e-5 (relative), including weights of 0 and > 1
    # (20 targets leave 13 non-zero: the kernel's 8-, 4- and 1-channel passes all run)
    rng = np.random.default_rng(n_targets)
    v = 10_001  # not a multiple of the kernel's block
    base = rng.standard_normal((v, 3)).astype(np.float32)
    deltas = (rng.standard_normal((n_targets, v, 3)) * 0.1).astype(np.float32)
    w = rng.random(n_targets).astype(np.float32)
    w[::3] = 0.0
    w[1::5] = 1.7
    ref = blend_numpy(base, deltas, w)
    got = blend_positions(base, deltas, w)
    scale = np.abs(ref).max()
    assert np.abs(got - ref).max() <= 1e-5 * scale
    out = np.empty_like(base)
    assert blend_positions(base, deltas, w, out=out) is out
    np.testing.assert_array_equal(out, got)
    # float64 base stays float64
    got64 = blend_positions(base.astype(np.float64), deltas, w)
    assert got64.dtype == np.float64


def test_crossfade_identity() -> None:
    # §4.25: B + (1-u)(A-B) + u(C-B) == (1-u)A + uC
    rng = np.random.default_rng(3)
    b, a, c = (rng.standard_normal((100, 3)) for _ in range(3))
    u = 0.37
    got = blend_positions(b, np.stack([a - b, c - b]), [1 - u, u])
    np.testing.assert_allclose(got, (1 - u) * a + u * c, atol=1e-6)


def test_bad_out() -> None:
    with pytest.raises(InputError, match="out must be"):
        blend_positions(np.zeros((3, 3)), np.zeros((1, 3, 3), np.float32), [1], out=np.empty((4, 3)))


def test_mixed_layouts_normals_stay_the_sources() -> None:
    # §4.5: a source with normals and a target without -> positions morph, normals stay the source's
    from kinema.morph import MorphAnimator
    from kinema.scene import Mesh, Scene, with_targets

    src = Mesh("src", np.eye(3), [3], [0, 1, 2], normals=np.tile([0.0, 0.0, -1.0], (3, 1)))
    tgt = Mesh("tgt", np.eye(3) * 2, [3], [0, 1, 2])
    base = with_targets(src, [tgt])
    assert np.array_equal(base.morph_normal_deltas, np.zeros((1, 3, 3)))
    p, n = MorphAnimator(Scene(meshes=[base])).morph(0, [0.5])
    np.testing.assert_allclose(p, np.eye(3) * 1.5, atol=1e-7)
    np.testing.assert_allclose(n, np.tile([0.0, 0.0, -1.0], (3, 1)), atol=1e-7)


def test_no_targets_is_the_base() -> None:
    base = np.arange(12, dtype=np.float32).reshape(4, 3)
    assert np.array_equal(blend_positions(base, np.zeros((0, 4, 3), np.float32), []), base)
