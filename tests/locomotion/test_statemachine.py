"""State machines: conditions, events, cross-fade and frozen fades, exit phases, layers, files, batches."""

import json

import numpy as np
import pytest

from kinema.anim import SceneAnimator
from kinema.anim.statemachine import Condition, MachineDef, Machines
from kinema.assets.gaits import locomotion_character
from kinema.errors import InputError

DESC = {
    "parameters": {"speed": 0.0},
    "states": [
        {"name": "idle", "clip": "idle"},
        {"name": "move", "blend": {"parameter": "speed", "root_motion": True,
                                   "motions": [["walk_forward", 1.2, [0.0, 0.5]], ["run", 3.6, [0.15, 0.65]]]}},
        {"name": "wave", "clip": "wave", "loop": False},
    ],
    "transitions": [
        {"from": "idle", "to": "move", "when": "speed > 0.1", "fade": 0.4},
        {"from": "move", "to": "idle", "when": "speed <= 0.1", "fade": 0.2, "mode": "frozen"},
        {"from": "*", "to": "wave", "event": "greet", "fade": 0.0},
        {"from": "wave", "to": "idle", "exit_phase": 0.99, "fade": 0.3},
    ],
}


@pytest.fixture(scope="module")
def animator():
    return SceneAnimator(locomotion_character(), warn=False)


def test_condition_parser():
    c = Condition.parse("speed > 2.5 and turn <= -0.1")
    assert [(x.parameter, x.op, x.value) for x in c] == [("speed", ">", 2.5), ("turn", "<=", -0.1)]
    with pytest.raises(InputError, match="condition"):
        Condition.parse("speed >> 2")


def test_transitions_on_conditions_with_crossfade(animator):
    d = MachineDef.from_dict(DESC, animator)
    m = Machines(d, animator, 3)
    m.set("speed", [0.0, 2.0, 3.6])
    m.update(0.0)
    assert m.state_names() == ["idle", "move", "move"]
    # half way through the 0.4 s fade the two states weigh half each
    m.update(0.2)
    np.testing.assert_allclose(m.weight(), [1.0, 0.5, 0.5])
    ref_idle = animator.evaluate(0.2, "idle").local
    bs = d.states[1].blend
    ref_move = bs.pose(m.clock[1:2], np.array([2.0])).local[0]
    from kinema.anim.blending import Layer, blend_normalized
    joints = np.arange(len(animator.skeleton))
    want, _ = blend_normalized(animator.skeleton.rest, [Layer(joints, ref_move[None], np.array([0.5])), Layer(joints, ref_idle[None], np.array([0.5]))])
    np.testing.assert_allclose(m.locals()[1], want[0], atol=1e-9)
    np.testing.assert_allclose(m.locals()[0], ref_idle, atol=1e-9)
    m.update(0.25)
    np.testing.assert_allclose(m.weight(), 1.0)
    assert (m.previous == -1).all()


def test_frozen_fade_holds_the_old_pose(animator):
    d = MachineDef.from_dict(DESC, animator)
    m = Machines(d, animator, 1)
    m.set("speed", 2.0)
    m.update(0.0)
    m.update(1.0)
    m.set("speed", 0.0)
    m.update(0.0)
    assert m.state_names() == ["idle"]
    held = m.prev_clock.copy()
    m.update(0.1)
    np.testing.assert_allclose(m.prev_clock, held)  # frozen: the old state's clock stopped
    np.testing.assert_allclose(m.weight(), 0.5)


def test_events_and_exit_phase(animator):
    d = MachineDef.from_dict(DESC, animator)
    m = Machines(d, animator, 4)
    m.fire("greet", [False, True, False, True])
    m.update(0.0)
    assert m.state_names() == ["idle", "wave", "idle", "wave"]
    np.testing.assert_allclose(m.locals()[1], animator.evaluate(0.0, "wave").local, atol=1e-9)  # fade 0: at once
    m.update(1.0)
    assert m.state_names()[1] == "wave"  # exit phase 0.99 of a 2 s clip not reached
    m.update(1.0)
    assert m.state_names() == ["idle"] * 4


def test_layers_mask_and_additive(animator):
    sk = animator.skeleton
    desc = dict(DESC)
    desc["layers"] = [{"states": [{"name": "w", "clip": "wave"}], "transitions": [], "mask": ["R_Clavicle"]}]
    d = MachineDef.from_dict(desc, animator)
    m = Machines(d, animator, 1)
    m.update(0.5)
    loc = m.locals()[0]
    arm = sk.descendants("R_Clavicle")
    other = np.setdiff1d(np.arange(len(sk)), arm)
    np.testing.assert_allclose(loc[arm], animator.evaluate(0.5, "wave").local[arm], atol=1e-9)
    np.testing.assert_allclose(loc[other], animator.evaluate(0.5, "idle").local[other], atol=1e-9)
    desc["layers"][0]["additive"] = True
    d2 = MachineDef.from_dict(desc, animator)
    m2 = Machines(d2, animator, 1)
    m2.update(0.5)
    from kinema.anim.blending import Layer, blend_additive
    want = blend_additive(animator.evaluate(0.5, "idle").local, [Layer(np.arange(len(sk)), animator.evaluate(0.5, "wave").local, 1.0, sk.mask(["R_Clavicle"]))], sk.rest)
    np.testing.assert_allclose(m2.locals()[0], want, atol=1e-9)


def test_files_and_errors(tmp_path, animator):
    p = tmp_path / "m.json"
    p.write_text(json.dumps(DESC))
    assert [s.name for s in MachineDef.load(p, animator).states] == ["idle", "move", "wave"]
    t = tmp_path / "m.toml"
    t.write_text('parameters = { speed = 0.0 }\n[[states]]\nname = "idle"\nclip = "idle"\n[[states]]\nname = "go"\nclip = "walk_forward"\n'
                 '[[transitions]]\nfrom = "idle"\nto = "go"\nwhen = "speed > 1"\nfade = 0.1\n')
    d = MachineDef.load(t, animator)
    m = Machines(d, animator, 2)
    m.set("speed", [0.0, 2.0])
    m.update(0.0)
    assert m.state_names() == ["idle", "go"]
    bad = dict(DESC, transitions=[{"from": "idle", "to": "nowhere"}])
    with pytest.raises(InputError, match="unknown state"):
        MachineDef.from_dict(bad, animator)
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="x.json"):
        MachineDef.load(tmp_path / "x.json", animator)
