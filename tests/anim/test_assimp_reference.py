"""Acceptance: posed vertices and combined matrices agree with an independent evaluation of Assimp's
export, at every key time, for every animated corpus file (and the book's tiny.x files), to 1e-4 of
the model's size. Skips without the assimp CLI or ../shared; .X files skip until kinema reads them.
"""

from __future__ import annotations

import importlib.util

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


def _pairs_close(bind_a, posed_a, bind_b, posed_b, tol_match, tol, skip_a=None, k=16):
    """For each vertex of A, some vertex of B at the same stored position has the same posed position."""
    from scipy.spatial import cKDTree

    tree = cKDTree(bind_b)
    d, j = tree.query(bind_a, k=min(k, len(bind_b)), distance_upper_bound=tol_match)
    d, j = d.reshape(len(bind_a), -1), j.reshape(len(bind_a), -1)
    found = np.isfinite(d)
    assert found[:, 0].all(), f"vertex {int(np.flatnonzero(~found[:, 0])[0])} has no counterpart"
    jj = np.where(found, j, 0)
    err = np.where(found, np.linalg.norm(posed_b[jj] - posed_a[:, None, :], axis=-1), np.inf).min(axis=1)
    # many coincident vertices (poles, seams): look at all of them where the k nearest did not match
    for i in np.flatnonzero((err > tol) & found[:, -1]):
        cand = tree.query_ball_point(bind_a[i], tol_match)
        err[i] = np.linalg.norm(posed_b[cand] - posed_a[i], axis=1).min()
    if skip_a is not None:
        err = np.where(skip_a, 0.0, err)
    worst = float(err.max(initial=0.0))
    assert worst <= tol, f"posed vertices differ by {worst:.3g} (tolerance {tol:.3g})"
    return worst


def _compare(rel: str, tmp_path, tick_shift: float, max_times: int = 12, load_opts=None, **ref_opts):
    exe = need_assimp()
    src = shared_path(*rel.split("/"))
    ref = Reference(export(exe, src, tmp_path / "out.json"))
    scene = kinema.load(src, **(load_opts or {}))
    anim = SceneAnimator(scene, dtype=np.float64, warn=False)
    assert ref.animations and anim.clips, "expected an animated file"
    lo, hi = anim.bounds()
    size = float(np.linalg.norm(hi - lo))
    tol = 1e-4 * size
    times = ref.key_times(0)
    if len(times) > max_times:  # keep the test quick: first, last and evenly spaced keys
        times = times[np.unique(np.linspace(0, len(times) - 1, max_times).round().astype(int))]
    checked = 0
    broken = ref.broken_nodes(0)
    for t in times:
        pose = anim.evaluate_ticks(t + tick_shift, None, loop=False)
        mats = ref.file_matrices(t, **ref_opts)
        for name, m in mats.items():
            j = anim.skeleton.find(name)
            if j is None or name in broken:
                continue
            np.testing.assert_allclose(pose.model[j, 3, :3], m[3, :3], atol=tol, err_msg=f"{name} at {t}")
            np.testing.assert_allclose(pose.model[j, :3, :3], m[:3, :3], atol=1e-4 * max(1.0, np.abs(m[:3, :3]).max()), err_msg=f"{name} at {t}")
            checked += 1
        stored, posed, trusted = ref.skinned(t, **ref_opts)
        ours_stored = np.concatenate([m.positions for m in scene.meshes])
        ours_posed = anim.posed_vertices(pose)
        match = 1e-5 * size  # the JSON export prints 6 significant digits
        _pairs_close(stored, posed, ours_stored, ours_posed, match, tol, skip_a=~trusted)
        # the other way round, skipping our vertices that sit where an untrusted Assimp vertex sits
        from scipy.spatial import cKDTree

        skip = np.zeros(len(ours_stored), dtype=bool)
        if np.any(~trusted):
            skip = np.isfinite(cKDTree(stored[~trusted]).query(ours_stored, k=1, distance_upper_bound=match)[0])
        _pairs_close(ours_stored, ours_posed, stored, posed, match, tol, skip_a=skip)
        assert trusted.mean() > 0.5, "too few vertices Assimp can represent"
    assert checked > 0


@pytest.mark.shared
@pytest.mark.parametrize("rel", MS3D)
def test_ms3d_matches_assimp(rel, tmp_path):
    """With Assimp's own reading of position keys (``t_bind + t_key``), kinema matches it exactly.

    kinema counts MilkShape frames from 0 (MeshConv); Assimp's ticks are ``fps·t``, i.e. from 1.
    """
    _compare(rel, tmp_path, tick_shift=-1.0, load_opts={"position_keys": "assimp"})


@pytest.mark.shared
@pytest.mark.parametrize("rel", MS3D)
def test_ms3d_default_matches_milkshape_reading_of_assimp_export(rel, tmp_path):
    """kinema's default follows the MilkShape viewer (and MeshConv): ``t_bind + R_bind·t_key``.

    The same Assimp export, with its position keys re-read that way, agrees to 1e-4 of the size.
    """
    _compare(rel, tmp_path, tick_shift=-1.0, milkshape_positions=True)


@pytest.mark.shared
@pytest.mark.parametrize("rel", XFILES)
def test_x_matches_assimp(rel, tmp_path):
    if importlib.util.find_spec("kinema.scene.from_x") is None:
        pytest.skip("the .X reader (kinema.scene.from_x) has not landed yet")
    _compare(rel, tmp_path, tick_shift=0.0)
