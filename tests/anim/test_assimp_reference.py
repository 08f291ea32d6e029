"""Acceptance: posed vertices and combined matrices agree with an independent evaluation of Assimp's
export, at every key time and every moment halfway between two, for every animated corpus file
(and the book's tiny.x files), to 1e-4 of the model's size, every vertex both ways. Files whose
rotation keys are not unit quaternions (generated here from corpus files) pose as rotations.
Skips (outside CI) without the assimp CLI or ../shared.

The one exclusion: nodes whose channel Assimp cannot represent (:meth:`Reference.broken_nodes`:
tiny.x's ``Dummy01``, ``Dummy02``, ``Dummy16``, whose matrix keys mirror, which Assimp turns into
non-unit "quaternions") have their matrices left out; they move no vertex (asserted), so every
vertex is still compared.
"""

from __future__ import annotations


import numpy as np
import pytest

import kinema
from kinema.anim import SceneAnimator

from conftest import need_assimp, shared_path
from .assimp_ref import Reference, export

MS3D = ["corpus/ms3d/h3dview/human.ms3d", "corpus/ms3d/h3dview/bones.ms3d"]
XFILES = [
    "corpus/x/dxsdk/Media/Tiny/tiny.x",
    "corpus/x/assimp/models/Testwuson.X",
    "corpus/x/assimp/models/anim_test.x",
    "corpus/x/assimp/models-nonbsd/dwarf.x",
    "corpus/x/dxsdk/Media/misc/sphere.x",
    "corpus/x/dxsdk/Media/PRT Demo/wall_with_pillars.x",
    "book/cd/Chap04/Data/tiny.x",
    "book/cd/Chap06/Data/tiny.x",
]


def _pairs(a: np.ndarray, b: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """All index pairs ``(i, j)`` with ``|a[i] - b[j]| <= tol`` (grid hashing; NumPy only)."""
    cell = 2.0 * tol
    ka = np.floor(a / cell).astype(np.int64)
    kb = np.floor(b / cell).astype(np.int64)
    lo = np.minimum(ka.min(0), kb.min(0)) - 1
    span = np.maximum(ka.max(0), kb.max(0)) - lo + 2

    def key(k: np.ndarray) -> np.ndarray:
        k = k - lo
        return (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]

    order = np.argsort(key(kb), kind="stable")
    sorted_keys = key(kb)[order]
    ii, jj = [], []
    for d in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T:
        q = key(ka + d)
        start = np.searchsorted(sorted_keys, q, "left")
        stop = np.searchsorted(sorted_keys, q, "right")
        n = stop - start
        i = np.repeat(np.arange(len(a)), n)
        j = order[np.repeat(start, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))]
        ii.append(i)
        jj.append(j)
    i, j = np.concatenate(ii), np.concatenate(jj)
    close = np.linalg.norm(a[i] - b[j], axis=1) <= tol
    return i[close], j[close]


def _pairs_close(bind_a, posed_a, pairs, posed_b, tol, skip_a=None):
    """For each vertex of A, some vertex of B at the same stored position (``pairs``) has the same posed position."""
    i, j = pairs
    has = np.zeros(len(bind_a), dtype=bool)
    has[i] = True
    assert has.all(), f"vertex {int(np.flatnonzero(~has)[0])} at {bind_a[~has][0]} has no counterpart"
    err = np.full(len(bind_a), np.inf)
    np.minimum.at(err, i, np.linalg.norm(posed_b[j] - posed_a[i], axis=1))
    if skip_a is not None:
        err = np.where(skip_a, 0.0, err)
    worst = float(err.max(initial=0.0))
    assert worst <= tol, f"posed vertices differ by {worst:.3g} (tolerance {tol:.3g})"
    return worst


def _compare(rel, tmp_path, tick_shift: float, load_opts=None, assimp_src=None, **ref_opts):
    """kinema's evaluation of ``rel`` against Assimp's of ``assimp_src`` (default the same file)."""
    exe = need_assimp()
    src = shared_path(*rel.split("/")) if isinstance(rel, str) else rel
    ref = Reference(export(exe, assimp_src or src, tmp_path / "out.json"))
    scene = kinema.load(src, **(load_opts or {}))
    anim = SceneAnimator(scene, dtype=np.float64, warn=False)
    assert ref.animations and anim.clips, "expected an animated file"
    lo, hi = anim.bounds()
    size = float(np.linalg.norm(hi - lo))
    tol = 1e-4 * size
    keys = ref.key_times(0)
    times = np.sort(np.concatenate([keys, (keys[1:] + keys[:-1]) / 2]))  # every key and halfway between
    checked = 0
    broken = ref.broken_nodes(0)
    stored, _, _ = ref.skinned(None)
    ours_stored = np.concatenate([m.positions for m in scene.meshes])
    match = 1e-5 * size  # the JSON export prints 6 significant digits
    ab = _pairs(stored, ours_stored, match)
    ba = _pairs(ours_stored, stored, match)
    # Between matrix keys D3DX lerps element-wise, Assimp decomposes and slerps: kinema's
    # matrix_interpolation="rigid" is the latter (docs/differences.md), so halfway moments use it.
    rigid = SceneAnimator(scene, dtype=np.float64, warn=False, matrix_interpolation="rigid")
    for t in times:
        an = anim if t in set(keys.tolist()) else rigid
        pose = an.evaluate_ticks(t + tick_shift, None, loop=False)
        mats = ref.file_matrices(t, **ref_opts)
        for name, m in mats.items():
            j = anim.skeleton.find(name)
            if j is None or name in broken:
                continue
            np.testing.assert_allclose(pose.model[j, 3, :3], m[3, :3], atol=tol, err_msg=f"{name} at {t}")
            np.testing.assert_allclose(pose.model[j, :3, :3], m[:3, :3], atol=1e-4 * max(1.0, np.abs(m[:3, :3]).max()), err_msg=f"{name} at {t}")
            checked += 1
        _, posed, trusted = ref.skinned(t, **ref_opts)
        ours_posed = an.posed_vertices(pose)
        _pairs_close(stored, posed, ab, ours_posed, tol, skip_a=~trusted)
        # the other way round, skipping our vertices that sit where an untrusted Assimp vertex sits
        skip = np.zeros(len(ours_stored), dtype=bool)
        skip[ba[0][~trusted[ba[1]]]] = True
        _pairs_close(ours_stored, ours_posed, ba, posed, tol, skip_a=skip)
        assert trusted.all(), f"{int((~trusted).sum())} vertices moved by {sorted(broken)} were not compared"
    assert checked > 0


@pytest.mark.shared
@pytest.mark.parametrize("rel", MS3D)
def test_ms3d_matches_assimp(rel, tmp_path):
    """With Assimp's own reading of position keys (``t_bind + t_key``), kinema matches it exactly.

    kinema counts MilkShape frames from 0 (MeshConv); Assimp's ticks are ``fps·t``, i.e. from 1.
    """
    _compare(rel, tmp_path, tick_shift=-1.0, load_opts={"position_keys": "assimp", "names": "file"})


@pytest.mark.shared
@pytest.mark.parametrize("rel", MS3D)
def test_ms3d_default_matches_milkshape_reading_of_assimp_export(rel, tmp_path):
    """kinema's default follows the MilkShape viewer (and MeshConv): ``t_bind + R_bind·t_key``.

    The same Assimp export, with its position keys re-read that way, agrees to 1e-4 of the size.
    """
    _compare(rel, tmp_path, tick_shift=-1.0, load_opts={"names": "file"}, milkshape_positions=True)


@pytest.mark.shared
@pytest.mark.assimp
@pytest.mark.slow
@pytest.mark.parametrize("rel", XFILES)
def test_x_matches_assimp(rel, tmp_path):
    _compare(rel, tmp_path, tick_shift=0.0)


#: Corpus files whose rotation keys are rewritten with norms 0.9978-1.0022 (the held-out Blender
#: file of issue #10 had norms down to 0.9978).
NON_UNIT = ["corpus/x/assimp/models/anim_test.x", "corpus/x/assimp/models-nonbsd/dwarf.x", "corpus/x/assimp/models/Testwuson.X"]


@pytest.mark.shared
@pytest.mark.assimp
@pytest.mark.slow
@pytest.mark.parametrize("rel", NON_UNIT)
def test_non_unit_rotation_keys_pose_as_rotations_like_assimp(rel, tmp_path):
    """Scale every rotation key of a corpus file by a factor in [0.9978, 1.0022] and write it with
    kinema's writer. A unit key is what Irrlicht's loader and glTF make of such a key, so kinema's
    reading of the rewritten file must pose as Assimp's reading of the *original* file: every
    vertex, every key and halfway between, to 1e-4 of the size; the rotation channel's matrices
    orthonormal to 1e-6. (Assimp's own reading of the rewritten file is no oracle: its
    .X importer turns keys into matrices and decomposes them again, which skews a non-unit key by
    up to 0.1 degrees.) The book option ``normalize_rotations=False`` shrinks the limbs by the
    norm squared: it must differ by far more."""
    from kinema.scene.to_x import save_x

    scene = kinema.load(shared_path(*rel.split("/")))
    rng = np.random.default_rng(10)
    changed = 0
    for s in scene.animation_sets:
        for a in s.animations:
            if a.rotation is not None and len(a.rotation):
                f = rng.uniform(0.9978, 1.0022, size=(len(a.rotation), 1))
                a.rotation.values = np.asarray(a.rotation.values) * f
                changed += len(f)
    assert changed > 0, "the file has no rotation keys"
    out = tmp_path / "non_unit.x"
    save_x(scene, out)
    norms = np.concatenate([np.linalg.norm(a.rotation.values, axis=1) for s in kinema.load(out).animation_sets
                            for a in s.animations if a.rotation is not None and len(a.rotation)])
    assert norms.min() < 0.999 and norms.max() > 1.001  # the written file really is non-unit
    _compare(out, tmp_path, tick_shift=0.0, assimp_src=shared_path(*rel.split("/")))
    from kinema.anim.sampling import Clip
    from kinema.anim.skeleton import Skeleton

    rewritten = kinema.load(out)
    clip = Clip.from_set(rewritten.animation_sets[0], Skeleton(rewritten.frames))
    clip.scale = clip.scale.build([], (3,))  # the rotation channel alone: R of S.R.T
    clip.position = clip.position.build([], (3,))
    times = np.unique(clip.rotation.times)
    times = np.concatenate([times, (times[1:] + times[:-1]) / 2])
    r = clip.sample(times)[..., np.isin(np.arange(clip.n_tracks), clip.rotation.tracks), :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-6)
    r0 = clip.sample(times, normalize_rotations=False)[..., np.isin(np.arange(clip.n_tracks), clip.rotation.tracks), :3, :3]
    assert np.abs(r0 @ np.swapaxes(r0, -1, -2) - np.eye(3)).max() > 1e-3  # the book option: not rotations
    book = SceneAnimator(kinema.load(out), dtype=np.float64, warn=False, normalize_rotations=False)
    unit = SceneAnimator(kinema.load(out), dtype=np.float64, warn=False)
    t = unit.clips[0].length / 2
    lo, hi = unit.bounds()
    gap = np.abs(book.posed_vertices(book.evaluate_ticks(t, None, loop=False)) - unit.posed_vertices(unit.evaluate_ticks(t, None, loop=False))).max()
    assert gap > 2e-4 * np.linalg.norm(hi - lo)


@pytest.mark.shared
@pytest.mark.parametrize("rel", MS3D)
def test_ms3d_converted_to_x_reads_the_same_in_assimp(rel, tmp_path):
    """``kinema convert in.ms3d out.x``: Assimp's reading of the written .X equals kinema's of the .ms3d."""
    from kinema.cli import main

    import subprocess

    out = tmp_path / "converted.x"
    assert main(["convert", str(shared_path(*rel.split("/"))), str(out)]) == 0
    probe = subprocess.run([need_assimp(), "info", str(out)], capture_output=True, text=True)
    err = next((line for line in probe.stdout.splitlines() + probe.stderr.splitlines() if "ERROR" in line), "")
    assert probe.returncode == 0, f"assimp cannot read the .X kinema wrote: {err.strip()}"
    _compare(rel, tmp_path, tick_shift=0.0, assimp_src=out)
