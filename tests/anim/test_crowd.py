"""Crowd: one numba call for many characters equals SceneAnimator (rigid matrix keys, normalised blend) + LBS."""

import numpy as np
import pytest

import kinema
from kinema.anim import SceneAnimator
from kinema.anim.blending import Layer, blend_normalized
from kinema.anim.crowd import Crowd
from kinema.assets import character
from kinema.math import mat4
from kinema.scene import Animation

from conftest import shared_path

from .scenes import chain, point_mesh, rot_y_quat, scene, set_of, track


def _reference(an, crowd, ticks, weights):
    out_p, out_n = [], []
    for i in range(len(ticks)):
        layers = [Layer(c.joints, an._sample(c, ticks[i, k]), weights[i, k]) for k, c in enumerate(crowd.clips)]
        local, _ = blend_normalized(an.skeleton.rest, layers)
        p, n = an.skin(an.pose(local), crowd.mesh_index)
        out_p.append(p)
        out_n.append(n)
    return np.stack(out_p), np.stack(out_n)


def _check(an, sets, times, weights, rtol=2e-6):
    cr = Crowd(an, sets, n=len(times))
    p, n = cr.update(times, weights)
    rp, rn = _reference(an, cr, cr.ticks(times), np.asarray(weights, dtype=float))
    lo, hi = an.bounds()
    size = float(np.linalg.norm(hi - lo))
    assert np.abs(p - rp).max() <= rtol * size
    assert np.abs(n - rn).max() <= 1e-4


def test_builtin_character_two_sets():
    an = SceneAnimator(character(), matrix_interpolation="rigid", normalize_rotations=True)
    times = np.array([[0.1, 0.7], [0.5, 1.3], [2.2, 0.0], [3.3, 4.4], [0.9, 0.9]])
    weights = np.array([[0.7, 0.3], [1.0, 0.0], [0.2, 0.1], [2.0, 1.0], [0.0, 0.0]])
    _check(an, ["walk", "wave"], times, weights)


def test_matrix_keys_and_mixed_tracks():
    fr = chain([mat4.translation([0, 1, 0]), mat4.translation([0, 1, 0]), mat4.translation([1, 0, 0])], names=["a", "b", "c"])
    comb = fr.model()
    mesh = point_mesh(np.random.default_rng(0).normal(size=(9, 3)), ["a", "b", "c"], np.linalg.inv(comb), [(v, v % 3, 0.6) for v in range(9)] + [(v, (v + 1) % 3, 0.4) for v in range(9)])
    keys = [mat4.rotation_x(0.3 * k) @ mat4.scaling([1, 1 + 0.1 * k, 1]) @ mat4.translation([0, 1, 0.1 * k]) for k in range(4)]
    s1 = set_of("m", Animation("a", matrix=track([0, 10, 20, 30], keys)), Animation("c", rotation=track([0, 30], [rot_y_quat(0), rot_y_quat(80)]), position=track([0], [[1, 0, 0]])))
    s2 = set_of("mixed", Animation("b", rotation=track([0, 30], [rot_y_quat(10), rot_y_quat(50)]), matrix=track([0, 30], [mat4.translation([0, 1, 0]), mat4.rotation_z(0.5) @ mat4.translation([0, 2, 0])])))
    an = SceneAnimator(scene(fr, [mesh], [s1, s2]), matrix_interpolation="rigid", normalize_rotations=True)
    times = np.array([[0.005, 0.012], [0.017, 0.025], [0.03, 0.0]])
    _check(an, ["m", "mixed"], times, [[1.0, 1.0], [0.3, 0.9], [0.5, 0.0]])


@pytest.mark.shared
def test_tiny_same_clip_twice_half_a_cycle_apart():
    an = SceneAnimator(kinema.load(shared_path("book", "cd", "Chap04", "Data", "tiny.x")), matrix_interpolation="rigid", normalize_rotations=True, warn=False)
    t = np.array([0.0, 0.3, 1.7, 4.96])
    times = np.stack([t, t + 2.48], axis=1)
    _check(an, [None, None], times, np.full((4, 2), 0.5))
