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
    _book_property(d, fr)


def _book_property(d, fr):
    """What the book states for each demo: Skeletal shows the bind pose under a camera orbiting at
    3r, height r, looking at the model; SkeletalAnim plays (the pose changes); SkeletalAnimBlend's
    key 1 (pressed at 0.2 s) leaves its set's bones in the file pose while the others play."""
    model = fr.data["model"]
    if d.name == "skeletal":
        np.testing.assert_allclose(model, np.broadcast_to(d.animator.skeleton.model(), model.shape), atol=1e-9)
        for t in (0.0, 1.0, 2.5):
            cam = d.camera(t)
            off = np.asarray(cam.eye) - d.center
            assert off[1] == pytest.approx(d.radius) and np.hypot(off[0], off[2]) == pytest.approx(3 * d.radius)
            clip = np.r_[d.center, 1.0] @ cam.view() @ cam.projection(4 / 3)
            np.testing.assert_allclose(clip[:2] / clip[3], 0, atol=1e-9)  # the model's centre is mid-screen
    elif d.name == "skeletalanim":
        assert np.abs(model[-1] - model[0]).max() > 1e-3 * max(1.0, d.radius)
    else:
        arm = d.animator.clip(d._names["left_arm"]).joints  # the joints key 1's set drives
        assert len(arm) > 0
        late = np.flatnonzero(fr.times > 0.2)
        for i in late:  # key 1 turned left_arm off: those bones keep the file's rest pose
            np.testing.assert_allclose(d.pose_at(float(fr.times[i])).local[arm], d.animator.skeleton.rest[arm], atol=1e-12)
        d.on_key("1")  # on again: the blended arm differs from the unblended one
        t = float(fr.times[late[-1]])
        assert np.abs(d.pose_at(t).local[arm] - d.animator.skeleton.rest[arm]).max() > 1e-3


@pytest.mark.shared
@pytest.mark.parametrize("name", NAMES)
def test_book_data_runs_headless(name):
    d = demos.get(name)(shared_path("book", "cd"))
    assert d.source.startswith(f"Chap0{d.chapter}")
    fr = demos.run_headless(d, 0.5, 10, keys_at={0.2: "1"})
    assert fr.data["model"].shape == (5, 48, 4, 4)
    assert np.all(np.isfinite(fr.data["model"]))
    _book_property(d, fr)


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
