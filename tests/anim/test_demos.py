"""The chapter 4-6 demos: headless poses, key toggles, book time mapping, built-in fallback."""

import numpy as np
import pytest

from kinema import demos
from kinema.demos.skeletal import BLEND_SETS

from conftest import shared_path

NAMES = ["skeletal", "skeletalanim", "skeletalanimblend"]


@pytest.mark.parametrize("name", NAMES)
def test_builtin_fallback_runs_headless(name, tmp_path):
    d = demos.get(name)(tmp_path)  # an empty data folder: built-in character
    assert "built-in" in d.source
    fr = demos.run_headless(d, 0.5, 10, keys_at={0.2: "1"})
    assert fr.data["model"].shape == (5, 22, 4, 4)
    snap = d.snapshot(0.1)
    assert snap.drawables[0].positions.shape == (840, 3) and snap.lines is not None


@pytest.mark.shared
@pytest.mark.parametrize("name", NAMES)
def test_book_data_runs_headless(name):
    d = demos.get(name)(shared_path("book", "cd"))
    assert d.source.startswith(f"Chap0{d.chapter}")
    fr = demos.run_headless(d, 0.3, 10)
    assert fr.data["model"].shape == (3, 48, 4, 4)
    assert np.all(np.isfinite(fr.data["model"]))


@pytest.mark.shared
def test_skeletalanim_maps_ms_times_three():
    d = demos.get("skeletalanim")(shared_path("book", "cd"))
    np.testing.assert_allclose(d.pose_at(2.0).model, d.animator.evaluate_ticks(1039).model, atol=1e-12)  # 6000 -> 1039
    rest = d.animator.skeleton.model()
    np.testing.assert_allclose(demos.get("skeletal")(shared_path("book", "cd")).pose_at(1.0).model, rest, atol=1e-12)


@pytest.mark.shared
def test_blend_keys_toggle_sets_and_space_restores():
    d = demos.get("skeletalanimblend")(shared_path("book", "cd"))
    an = d.animator
    full = d.pose_at(1.234)
    # all five sets on, partitioning the bones: the same as playing every set's tracks
    for name in BLEND_SETS:
        c = an.clip(name)
        np.testing.assert_allclose(full.local[c.joints], an.evaluate_ticks(1234, name).local[c.joints], atol=1e-9)
    d.on_key("1")  # left_arm off: the set's bones (Bip01_R_*) hang at their file pose
    assert not d.enabled["left_arm"]
    p = d.pose_at(1.234)
    j = an.skeleton.find("Bip01_R_UpperArm")
    assert j in an.clip("left_arm").joints
    np.testing.assert_allclose(p.local[j], an.skeleton.rest[j], atol=1e-12)
    k = an.skeleton.find("Bip01_L_UpperArm")
    np.testing.assert_allclose(p.local[k], full.local[k], atol=1e-12)
    for key in "2345":
        d.on_key(key)
    np.testing.assert_allclose(d.pose_at(0.5).local, an.skeleton.rest, atol=1e-12)
    d.on_key("space")
    assert all(d.enabled.values())
    np.testing.assert_allclose(d.pose_at(1.234).local, full.local, atol=1e-12)
