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


# ---------------------------------------------------------------- every blend mode, several meshes
# The reference is SceneAnimator's own NumPy path (blend_normalized / blend_book / blend_additive,
# per-set masks) followed by SkinBinding.skin, evaluated for all characters at once.

from kinema.scene import Scene  # noqa: E402


def _mode_reference(an, cr, ticks, weights, masks=None, reference=None):
    names = [c.name for c in cr.clips]
    base = {names[c]: weights[:, c] for c in range(len(names)) if not cr.additive[c]}
    add = {names[c]: weights[:, c] for c in range(len(names)) if cr.additive[c]}
    tk = {names[c]: ticks[:, c] for c in range(len(names))}
    mk = None if masks is None else {names[c]: m for c, m in masks.items()}
    pose = an.blend_ticks(tk, base, mode=cr.mode, masks=mk, additive=add or None, reference=reference)
    return pose, {mi: an.skin(pose, mi) for mi in cr.meshes}


def _compare(an, cr, ticks, weights, masks=None, reference=None, rtol=2e-6):
    cr.update_ticks(ticks, weights)
    pose, ref = _mode_reference(an, cr, ticks, weights, masks, reference)
    lo, hi = an.bounds()
    size = float(np.linalg.norm(hi - lo))
    assert np.abs(cr.local - pose.local).max() <= 1e-9 * max(1.0, np.abs(pose.local).max())
    for mi in cr.meshes:
        p, n = cr.mesh_output(mi)
        rp, rn = ref[mi]
        assert p.shape == rp.shape
        assert np.abs(p - rp).max() <= rtol * size, mi
        assert np.abs(n - rn).max() <= 1e-4, mi
    return pose


def _animator(sc=None):
    return SceneAnimator(sc if sc is not None else character(), matrix_interpolation="rigid", normalize_rotations=True)


def _upper_body_mask(an):
    names = list(an.skeleton.names)
    m = np.zeros(len(names))
    for i, nm in enumerate(names):
        if any(k in nm for k in ("Spine", "Chest", "Neck", "Head", "Clavicle", "Arm", "Hand")):
            m[i] = 1.0
    m[names.index("Chest")] = 0.6  # a fractional mask weight too
    return m



def _ticks(an, cr, seed=0, n=6):
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(0, c.length, n) for c in cr.clips], axis=1)


def test_normalized_with_masks():
    an = _animator()
    mask = _upper_body_mask(an)
    cr = Crowd(an, ["walk", "wave"], n=6, masks={1: mask})
    w = np.array([[1.0, 1.0], [0.7, 0.5], [0.2, 0.1], [0.0, 1.0], [2.0, 0.3], [0.5, -0.4]])
    pose = _compare(an, cr, _ticks(an, cr), w, masks={1: mask})
    # the mask matters (so the comparison above could fail): without it the pose differs
    t = _ticks(an, cr)
    unmasked = an.blend_ticks({"walk": t[:, 0], "wave": t[:, 1]}, {"walk": w[:, 0], "wave": w[:, 1]}, mode="normalized")
    assert np.abs(unmasked.local - pose.local).max() > 1e-3


def test_book_difference_blend_with_masks_and_negative_weights():
    an = _animator()
    mask = _upper_body_mask(an)
    cr = Crowd(an, ["walk", "wave"], n=6, mode="book", masks=[None, mask])
    w = np.array([[1.0, 1.0], [0.7, 0.5], [0.2, 0.1], [0.0, 1.0], [1.5, 0.3], [0.5, -0.4]])
    _compare(an, cr, _ticks(an, cr, 1), w, masks={1: mask})


def test_additive_layer_on_a_normalized_base_with_reference():
    an = _animator()
    ref = an.clips[1].sample(0.0, matrix_interpolation="rigid", normalize_rotations=True)
    full = an.skeleton.rest.copy()
    full[an.clips[1].joints] = ref
    cr = Crowd(an, ["walk"], n=5, additive=["wave"], reference=full)
    w = np.array([[1.0, 1.0], [1.0, 0.5], [0.6, 1.5], [1.0, 0.0], [0.3, -0.5]])
    pose = _compare(an, cr, _ticks(an, cr, 2, 5), w, reference=full)
    # additive on top of the book blend, default (rest) reference, masked additive layer
    mask = _upper_body_mask(an)
    cr2 = Crowd(an, ["walk"], n=5, additive=["wave"], mode="book", masks={1: mask})
    pose2 = _compare(an, cr2, _ticks(an, cr2, 3, 5), w, masks={1: mask})
    assert np.abs(pose.local - pose2.local).max() > 1e-3


def _two_skinned_meshes_scene():
    sc = character()
    an = SceneAnimator(sc)
    mesh = sc.meshes[0]
    names = ["L_Hand", "Head", "R_Shin"]
    rest = an.rest_model
    idx = [an.skeleton.names.index(n) for n in names]
    rng = np.random.default_rng(5)
    pts = rest[idx, 3, :3].repeat(4, axis=0) + rng.normal(scale=0.05, size=(12, 3))
    # vertex 10: one bone; vertex 11: no influence (it follows the mesh frame: the extra palette entry)
    infl = [(v, v % 3, 0.75 if v < 10 else 1.0) for v in range(11)] + [(v, (v + 1) % 3, 0.25) for v in range(10)]
    offs = np.linalg.inv(rest[idx])
    extra = point_mesh(pts, names, offs, infl)
    static = point_mesh(pts + 1.0, [], np.zeros((0, 4, 4)), [], frame=an.skeleton.names.index("Chest"))
    # a bone with a scale key: its palette leaves the shared-normal form, so the two-blend path runs too
    squash = set_of("squash", Animation("Spine", scale=track([0, 40], [[1, 1, 1], [1.4, 0.7, 1.0]])))
    return Scene(sc.frames, [mesh, static, extra], list(sc.animation_sets) + [squash], ticks_per_second=sc.ticks_per_second)


def test_several_skinned_meshes_and_both_normal_paths():
    an = _animator(_two_skinned_meshes_scene())
    assert [b is not None for b in an.skins] == [True, False, True]
    cr = Crowd(an, ["walk", "squash"], n=4)
    assert cr.meshes == [0, 2]
    w = np.array([[1.0, 0.0], [0.5, 0.5], [1.0, 1.0], [0.3, 0.9]])
    _compare(an, cr, _ticks(an, cr, 4, 4), w)
    shared = cr.shared.reshape(4, 2)
    assert shared[0].all() and not shared[1:].any()  # rigid pose: one blend; squashed: inverse-transposes
    with pytest.raises(ValueError):
        Crowd(an, ["walk"], n=2, meshes=[1])
    with pytest.raises(ValueError):
        cr.mesh_output(1)


def test_threads_give_the_same_result():
    an = _animator()
    t = np.array([[0.1, 0.7], [0.5, 1.3], [2.2, 0.0], [3.3, 4.4], [0.9, 0.9]])
    w = np.array([[0.7, 0.3], [1.0, 0.0], [0.2, 0.1], [2.0, 1.0], [0.0, 0.0]])
    a = Crowd(an, ["walk", "wave"], n=5, threads=1)
    b = Crowd(an, ["walk", "wave"], n=5)
    pa, na = (x.copy() for x in a.update(t, w))
    pb, nb = b.update(t, w)
    assert np.array_equal(pa, pb) and np.array_equal(na, nb)


def test_streaming_stores_equal_plain_stores_aligned_or_not():
    """The non-temporal output path (64-vertex blocks through a scratch block) equals plain stores and
    the reference, also where a character's blocks are not 32-byte aligned (204 vertices: every other
    character starts 612 floats on, off the boundary, and takes the plain-store copy)."""
    fr = chain([mat4.translation([0, 1, 0]), mat4.translation([0, 1, 0]), mat4.translation([1, 0, 0])], names=["a", "b", "c"])
    rng = np.random.default_rng(3)
    V = 204
    nrm = rng.normal(size=(V, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    infl = [(v, v % 3, 0.6) for v in range(V)] + [(v, (v + 1) % 3, 0.4) for v in range(V)]
    mesh = point_mesh(rng.normal(size=(V, 3)), ["a", "b", "c"], np.linalg.inv(fr.model()), infl, normals=nrm)
    keys = [mat4.rotation_x(0.3 * k) @ mat4.translation([0, 1, 0.1 * k]) for k in range(4)]
    s1 = set_of("m", Animation("a", matrix=track([0, 10, 20, 30], keys)), Animation("c", rotation=track([0, 30], [rot_y_quat(0), rot_y_quat(80)])))
    an = SceneAnimator(scene(fr, [mesh], [s1]), matrix_interpolation="rigid", normalize_rotations=True)
    times = np.array([[0.005], [0.017], [0.03], [0.011]])
    _check(an, ["m"], times, np.ones((4, 1)))  # the default (streaming) path against SceneAnimator + LBS
    plain = Crowd(an, ["m"], n=4, stream=False)
    fast = Crowd(an, ["m"], n=4)
    assert fast.stream and not plain.stream
    pp, pn = (x.copy() for x in plain.update(times, np.ones((4, 1))))
    fp, fn = fast.update(times, np.ones((4, 1)))
    assert [(fast._out_p[c * 3 * V :].ctypes.data % 32 == 0) for c in range(4)] == [True, False, True, False]
    assert np.array_equal(pp, fp) and np.array_equal(pn, fn)
    assert not np.allclose(fp[0], fp[2])  # the characters really differ
