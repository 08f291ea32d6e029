"""Texture matrices: the spec's §6 numbers (28-30), D3DX agreement, animation and its parser."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.math import mat4, texmat


def test_spec28_translation_to_3x3():
    m = texmat.matrix4x4_to_3x3(mat4.translation([0.25, 0.5, 0.0]))
    assert m[2, :2].tolist() == [0.25, 0.5] and m[2, 2] == 1  # the book's corner is _43 = 0; kinema's 1 composes
    np.testing.assert_array_equal(texmat.translation(0.25, 0.5), m)
    assert texmat.apply(m, [0, 0]).tolist() == [[0.25, 0.5]]
    assert 64 / 256 == m[2, 0]  # 64 px of a 256-px texture


def test_spec29_rotation_about_the_centre():
    m = texmat.about(texmat.rotation(math.pi / 2))
    np.testing.assert_allclose(texmat.apply(m, [[1, 0.5], [0.5, 0.5]]), [[0.5, 1.0], [0.5, 0.5]], atol=1e-12)


def test_3x3_equals_d3dx_4x4_on_padded_coordinates():
    """[u v 1] @ M3 equals the 4x4 D3DX product on [u v 0 1] for translation, Rz and scale chains."""
    m4 = mat4.translation([-0.5, -0.5, 0]) @ mat4.rotation_z(0.47) @ mat4.scaling([2, 3, 1]) @ mat4.translation([0.5, 0.5, 0])
    uv = np.random.default_rng(1).random((20, 2))
    ref = np.concatenate([uv, np.zeros((20, 1)), np.ones((20, 1))], axis=1) @ m4
    np.testing.assert_allclose(texmat.apply(texmat.matrix4x4_to_3x3(m4), uv), ref[:, :2], atol=1e-12)
    built = texmat.about(texmat.rotation(0.47) @ texmat.scaling(2, 3))
    np.testing.assert_allclose(built, texmat.matrix4x4_to_3x3(m4), atol=1e-12)


def test_spec30_waterfall_scroll_repeats_every_500_ms():
    anim = texmat.TextureAnimation(scroll=(0.0, -2.0))  # v' = v - t/500 ms
    assert anim.offset_at(0.25)[1] == pytest.approx(0.5)
    assert anim.offset_at(1.0)[1] == pytest.approx(anim.offset_at(0.0)[1])
    assert anim.offset_at(0.625)[1] == pytest.approx(0.75)   # -1.25 ≡ 0.75 (mod 1)
    assert texmat.TextureAnimation(offset=(1.25, 0)).offset_at(0)[0] == pytest.approx(0.25)
    # offsets stay in [0, 1) after a day of scrolling (precision)
    assert 0 <= anim.offset_at(86400.123)[1] < 1


def test_animation_tracks_and_rates():
    track = texmat.Track([0, 1, 2], [[0, 0], [0.5, 0], [0.5, 0.5]])
    anim = texmat.TextureAnimation(offset_track=track, spin=math.pi, scale_track=texmat.Track([0, 2], [1, 3]))
    assert anim.offset_at(1.5).tolist() == [0.5, 0.25]
    assert anim.angle_at(0.5) == pytest.approx(math.pi / 2)
    assert anim.scale_at(1.0).tolist() == [2.0, 2.0]
    m = anim.matrix(0.0)  # all identity at t = 0
    np.testing.assert_allclose(m, np.eye(3), atol=1e-12)
    loop = texmat.Track([0, 1], [0, 1], loop=True)
    assert loop(1.25)[0] == pytest.approx(0.25)


def test_parse_animation():
    a = texmat.parse_animation("scroll:0,-2+rotate:90+scale:2")
    assert a.scroll.tolist() == [0, -2] and a.spin == pytest.approx(math.pi / 2) and a.scale.tolist() == [2, 2]
    for bad in ("wobble:1", "scroll:1", "rotate:x", "scale:1,2,3"):
        with pytest.raises(InputError, match="texture animation"):
            texmat.parse_animation(bad)


def test_flipbook_cells():
    """4x2 sheet at 10 fps: frame 5 (t = 0.55 s) is column 1 of row 1: uv (0,0)-(1,1) -> (0.25,0.5)-(0.5,1)."""
    m = texmat.flipbook(0.55, 10, 4, 2)
    np.testing.assert_allclose(texmat.apply(m, [[0, 0], [1, 1]]), [[0.25, 0.5], [0.5, 1.0]])
    np.testing.assert_allclose(texmat.flipbook(0.85, 10, 4, 2), texmat.flipbook(0.05, 10, 4, 2))  # 8 cells: loops
    np.testing.assert_allclose(texmat.flipbook(0.65, 10, 4, 2, frames=6), texmat.flipbook(0.05, 10, 4, 2))
    np.testing.assert_allclose(texmat.flipbook(9.0, 10, 4, 2, loop=False), texmat.flipbook(0.75, 10, 4, 2))
