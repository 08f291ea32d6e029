"""Mixer/actions: loop modes and events, time scale, fades, cross-fades, additive actions, masks."""

import math

import numpy as np
import pytest

from kinema.anim import SceneAnimator
from kinema.anim.mixer import Mixer
from kinema.assets import character
from kinema.math import mat4
from kinema.scene import Animation

from .scenes import chain, scene, set_of, track


def _ramp_scene(tps=1000.0):
    """One bone whose x translation equals the clip time in ticks over 0..1000 (1 s)."""
    fr = chain([np.eye(4)], names=["b"])
    s = set_of("ramp", Animation("b", position=track([0, 1000], [[0, 0, 0], [1000, 0, 0]])), tps=tps)
    s2 = set_of("up", Animation("b", position=track([0, 1000], [[0, 0, 0], [0, 1000, 0]])), tps=tps)
    return SceneAnimator(scene(fr, [], [s, s2]))


def x_of(mixer):
    return mixer.pose().local[0, 3, 0]


def test_repeat_loop_events_and_time_scale():
    m = Mixer(_ramp_scene())
    a = m.clip_action("ramp").play()
    ev = m.update(0.25)
    assert x_of(m) == pytest.approx(250) and ev == []
    ev = m.update(1.0)
    assert [e.type for e in ev] == ["loop"] and x_of(m) == pytest.approx(250)
    a.time_scale = 2.0
    ev = m.update(1.0)
    assert [e.loop for e in ev] == [2, 3] and x_of(m) == pytest.approx(250)


def test_once_finishes_and_drops_out_unless_clamped():
    m = Mixer(_ramp_scene())
    a = m.clip_action("ramp", loop="once").play()
    ev = m.update(1.5)
    assert [e.type for e in ev] == ["finished"] and not a.running
    assert x_of(m) == 0.0  # dropped out: rest pose
    m2 = Mixer(_ramp_scene())
    b = m2.clip_action("ramp", loop="clamp").play()
    m2.update(1.5)
    assert b.finished and x_of(m2) == pytest.approx(1000)


def test_pingpong_and_repetitions():
    m = Mixer(_ramp_scene())
    a = m.clip_action("ramp", loop="pingpong").play()
    m.update(1.25)
    assert x_of(m) == pytest.approx(750)
    m.update(1.0)
    assert x_of(m) == pytest.approx(250)
    m3 = Mixer(_ramp_scene())
    r = m3.clip_action("ramp").play().set_loop("repeat", repetitions=2)
    ev = m3.update(2.5)
    assert [e.type for e in ev] == ["loop", "finished"] and r.finished


def test_book_loop_period_is_length_plus_one():
    m = Mixer(_ramp_scene())
    a = m.clip_action("ramp", loop="book").play()
    m.update(1.0)
    assert x_of(m) == pytest.approx(1000)  # 1000 ticks = length: unchanged
    m.update(0.039 + 0.001)  # 1040 ticks -> 1040 mod 1001 = 39
    assert x_of(m) == pytest.approx(39)
    assert a.loops_done == 1


def test_fades_and_cross_fade():
    an = _ramp_scene()
    m = Mixer(an)
    a = m.clip_action("ramp").play()
    b = m.clip_action("up")
    m.update(0.5)
    a.cross_fade_to(b, 0.5)
    m.update(0.25)  # half way: weights 0.5 / 0.5
    assert a.effective_weight == pytest.approx(0.5) and b.effective_weight == pytest.approx(0.5)
    p = m.pose().local[0, 3, :3]
    np.testing.assert_allclose(p, [0.5 * 750, 0.5 * 250, 0], atol=1e-9)
    m.update(0.3)
    assert not a.running and b.effective_weight == 1.0
    np.testing.assert_allclose(m.pose().local[0, 3, :3], [0, 550, 0], atol=1e-9)
    c = m.clip_action("ramp")
    c.fade_in(1.0)
    m.update(0.5)
    assert c.effective_weight == pytest.approx(0.5)


def test_cross_fade_warp_ramps_time_scales():
    fr = chain([np.eye(4)], names=["b"])
    s1 = set_of("short", Animation("b", position=track([0, 1000], [[0, 0, 0], [1, 0, 0]])))
    s2 = set_of("long", Animation("b", position=track([0, 2000], [[0, 0, 0], [1, 0, 0]])))
    m = Mixer(SceneAnimator(scene(fr, [], [s1, s2])))
    a = m.clip_action("short").play()
    b = m.clip_action("long")
    a.cross_fade_to(b, 1.0, warp=True)
    assert b.effective_time_scale == pytest.approx(0.5)
    m.update(0.5)
    assert a.effective_time_scale == pytest.approx(1.5) and b.effective_time_scale == pytest.approx(0.75)
    m.update(0.6)
    assert b.time_scale == pytest.approx(1.0)


def test_weights_masks_additive_and_listeners():
    an = SceneAnimator(character())
    m = Mixer(an)
    seen = []
    m.add_listener(seen.append)
    upper = an.skeleton.mask(["Spine"])
    walk = m.clip_action("walk").play()
    wave = m.clip_action("wave", mask=upper).play()
    m.update(0.3)
    pose = m.pose()
    exp = an.evaluate_blend({"walk": walk.time, "wave": wave.time}, {"walk": 1.0, "wave": 1.0}, masks={"wave": upper})
    np.testing.assert_allclose(pose.model, exp.model, atol=1e-9)
    m.update(1.0)
    assert any(e.type == "loop" and e.action is walk for e in seen)
    # additive action relative to the rest pose
    m2 = Mixer(an)
    m2.clip_action("walk").play()
    m2.clip_action("wave", blend="additive", weight=0.5).play()
    m2.update(0.4)
    exp2 = an.evaluate_blend(0.4, {"walk": 1.0}, additive={"wave": 0.5})
    np.testing.assert_allclose(m2.pose().model, exp2.model, atol=1e-9)


def test_nothing_playing_is_rest_pose_and_bad_loop_rejected():
    an = _ramp_scene()
    m = Mixer(an)
    np.testing.assert_array_equal(m.pose().local, an.skeleton.rest)
    with pytest.raises(ValueError):
        m.clip_action("ramp", loop="sometimes")
    with pytest.raises(KeyError):
        m.clip_action("nope")
