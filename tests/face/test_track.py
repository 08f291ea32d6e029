"""Phoneme track lookups and weight schedules (spec ch08-11 §4 items 25-35)."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.face import (
    BlinkSchedule, Expression, ExpressionLayer, FaceRig, HeadMotion, PhonemeTrack, blink_book, blink_demo,
    coarticulated_weights, crossfade_weights, yaw_pitch_roll,
)
from kinema.face.tables import (
    CORRECTED_VISEME, DEMO_CODE_BY_NAME, DEMO_CODES, DEMO_VISEME, FACE_MESHES, IPA_BY_NAME, IPA_PHONEMES, NAME_BY_IPA,
    RHUBARB_OF_CODE, RHUBARB_SHAPES, arpabet_codes, phoneme_codes,
)
from kinema.math import mat4

PSEQ = ([2, 3, 6, 2, 0], [0, 30, 200, 230, 270], [30, 200, 230, 270, 468])

# spec §4 item 27, (code1, w1, code2, w2), worked by hand from GetAnimData
EXPECTED = {
    0: (2, 1.0, 3, 0.0), 15: (2, 0.5, 3, 0.5), 30: (2, 0.0, 3, 1.0), 115: (3, 0.5, 6, 0.5),
    250: (2, 0.5, 0, 0.5), 400: (0, 1 - 130 / 198, 0, 130 / 198), 468: (0, 0.0, 0, 1.0), 469: (0, 1.0, 0, 0.0),
}


@pytest.mark.parametrize("rule", ["book", "fixed"])
def test_get_anim_data_spec_numbers(rule):
    tr = PhonemeTrack.from_arrays(*PSEQ, rule=rule)
    assert tr.length == 469
    times = np.array(sorted(EXPECTED))
    d = tr.anim_data(times)
    for k, t in enumerate(times):
        c1, w1, c2, w2 = EXPECTED[t]
        assert (d.code1[k], d.code2[k]) == (c1, c2), t
        assert d.w1[k] == pytest.approx(w1, abs=1e-6) and d.w2[k] == pytest.approx(w2, abs=1e-6), t
    assert abs(EXPECTED[400][1] - 0.343434) < 1e-6
    assert tr.find(30) == 0  # first inclusive match
    assert tr.find([0, 31, 200, 201, 469]).tolist() == [0, 1, 1, 2, 0]


def test_zero_length_and_gaps():
    tr = PhonemeTrack.from_arrays([5, 7, 9], [0, 100, 200], [100, 100, 300])
    d = tr.anim_data([100, 150])
    assert d.code1[0] == 5 and d.w1[0] == 0.0  # t=100 is key 0's end (first match)
    fixed = PhonemeTrack.from_arrays([5, 7, 9], [0, 50, 200], [50, 50, 300])
    d = fixed.anim_data([50.0])
    assert np.isfinite(d.w1).all()
    gap = PhonemeTrack.from_arrays([5, 9], [0, 200], [100, 300])
    d = gap.anim_data([150.0])
    assert (d.code1[0], d.w1[0], d.w2[0]) == (0, 1.0, 0.0)  # fixed: silence in a gap
    book = PhonemeTrack.from_arrays([5, 9], [0, 200], [100, 300], rule="book")
    d = book.anim_data([150.0])
    assert (d.code1[0], d.w2[0]) == (5, 1.5)  # book: falls back to key 0, u runs past 1
    z = PhonemeTrack.from_arrays([4, 6], [0, 10], [10, 10])
    assert np.isfinite(z.anim_data(np.arange(0, 12)).w1).all()


def test_overlapping_keys_first_match():
    tr = PhonemeTrack.from_arrays([1, 2], [0, 50], [100, 150])
    assert tr.find([60, 120]).tolist() == [0, 1]


def test_tables():
    assert len(IPA_PHONEMES) == 37
    assert NAME_BY_IPA[0x014B] == "nx" and NAME_BY_IPA[0x03B8] == "th" and NAME_BY_IPA[0x02A4] == "jh"
    assert NAME_BY_IPA[116] == "t" and NAME_BY_IPA[603] == "eh" and NAME_BY_IPA[115] == "s"
    hello = phoneme_codes("hh ah l ow ae n d w eh l k ah m")
    assert len(hello) == 13 and hello[0] == 0x0068 and hello[-1] == 0x006D
    assert DEMO_CODES[0] == "sil" and DEMO_CODES[1] == "aa" and DEMO_CODES[37] == "zh" and len(DEMO_CODES) == 38
    m = {n: i for i, n in enumerate(FACE_MESHES)}
    # spec §2.5 spot checks (odd entries included)
    for name, mesh in [("b", "fff"), ("d", "iii"), ("s", "iii"), ("uw", "consonant"), ("y", "uuu"), ("ow", "ooo"), ("eh", "eee"), ("sil", "neutral")]:
        assert DEMO_VISEME[DEMO_CODE_BY_NAME[name]] == m[mesh], name
    assert CORRECTED_VISEME[DEMO_CODE_BY_NAME["m"]] == m["consonant"] and CORRECTED_VISEME[DEMO_CODE_BY_NAME["uw"]] == m["ooo"]
    assert RHUBARB_SHAPES[RHUBARB_OF_CODE[DEMO_CODE_BY_NAME["p"]]] == "A" and RHUBARB_SHAPES[RHUBARB_OF_CODE[0]] == "X"
    assert arpabet_codes("AY1") == (DEMO_CODE_BY_NAME["aa"], DEMO_CODE_BY_NAME["ih"]) and arpabet_codes("NG") == (DEMO_CODE_BY_NAME["nx"],)
    assert IPA_BY_NAME["jh"] == 0x02A4


def test_crossfade_identity_and_channel_mixer():
    """B + (1-u)(A-B) + u(C-B) == (1-u)A + uC, and the mixer sums w1 D1 + w2 D2 + smile + blink (items 25, 35)."""
    rng = np.random.default_rng(3)
    B, A, C, S, K = (rng.normal(size=(50, 3)) for _ in range(5))
    deltas = np.stack([A - B, C - B, S - B, K - B])
    u = 0.37
    tr = PhonemeTrack.from_arrays([1, 2], [0, 100], [100, 200])
    w = crossfade_weights(tr, [-1, 0, 1], 4, [37.0])[0].astype(np.float64)
    w[2], w[3] = 0.25, 0.8
    P = B + np.tensordot(w, deltas, axes=1)
    assert np.allclose(P - 0.25 * (S - B) - 0.8 * (K - B), (1 - u) * A + u * C, atol=1e-6)


def test_coarticulation():
    # "ma": M (closure) 0-100, AA 100-300, silence 300-600
    m, aa = DEMO_CODE_BY_NAME["m"], DEMO_CODE_BY_NAME["aa"]
    tr = PhonemeTrack.from_arrays([m, aa, 0], [0, 100, 300], [100, 300, 600])
    vis = np.full(38, -1)
    vis[m], vis[aa] = 0, 1
    t = np.arange(0, 601, 5.0)
    w = coarticulated_weights(tr, vis, 2, t, attack=80, release=100)
    assert w[t == 50][0, 0] == 1.0 and w[t == 50][0, 1] == 0.0  # closure hits 1.0 mid-key
    assert (w.sum(axis=1) <= 1.0 + 1e-6).all()
    assert w[t == 200][0, 1] == pytest.approx(1.0)  # mid-vowel, neighbours faded out
    assert w[t == 600][0].max() == 0.0  # silence returns to neutral
    # the vowel starts rising before its key (attack): anticipation
    assert w[t == 90][0, 1] > 0.0
    assert np.abs(np.diff(w[:, 1])).max() < 0.35  # no jumps beyond the closure core edges


def test_blinks():
    assert blink_demo([0, 2999, 3075, 3150, 3225, 3300, 3301]).tolist() == [0, 0, 0.5, 1.0, 0.5, 0.0, 0]
    b = blink_book([0, 1000 / 6, 1000 / 3, 3000 + 1000 / 6, 1500])
    assert b == pytest.approx([0, 1, 0, 1, 0])
    sched = BlinkSchedule(rate=15, seed=1)
    s = sched.starts
    assert 14 * 10 <= len(s) <= 16 * 10 + 2  # ~15/min over the 10-minute horizon
    gaps = np.diff(s)
    assert gaps.min() >= 2000 and gaps.max() <= 6000 and gaps.std() > 200  # jittered around 4 s
    w = sched(s[3] + np.array([0, 50, 100, 200, 300, 301]))
    assert w == pytest.approx([0, 0.5, 1.0, 0.5, 0.0, 0.0])
    assert BlinkSchedule.for_emotion("nervous").rate == 2 * BlinkSchedule.for_emotion("neutral").rate


def test_head_motion_bounded_and_smooth():
    h = HeadMotion(seed=2)
    a = h.angles(np.arange(0, 60000, 33.0))
    dev = np.abs(a - np.array(h.base))
    assert (dev <= np.array(h.amplitude) + 1e-12).all() and (dev.max(axis=0) > 0.3 * np.array(h.amplitude)).all()
    assert np.abs(np.diff(a, axis=0)).max() < 0.005  # smooth: < 0.3 degree per frame
    # D3DX YawPitchRoll: roll, then pitch, then yaw -- a +Z vector pitched down then yawed
    r = yaw_pitch_roll(0.5, 0.0, 0.0)
    assert np.allclose(mat4.transform_coords(np.array([0.0, 0.0, 1.0]), r), [np.sin(0.5), 0, np.cos(0.5)])


def test_expressions_and_rig():
    e = Expression.pulse("smile", 1000, 500, 0.8, ease_ms=200)
    assert e([0, 1000, 1100, 1200, 1500, 1700, 1800, 5000]) == pytest.approx([0, 0, 0.4, 0.8, 0.8, 0.8, 0.4, 0])
    names = ["aaa", "eee", "iii", "ooo", "uuu", "fff", "consonant", "blink", "smile"]
    tr = PhonemeTrack.from_arrays([1, 10, 0], [0, 100, 200], [100, 200, 400])  # AA -> aaa, EH -> eee
    rig = FaceRig(names, tr, expressions=ExpressionLayer().set_emotion("happy", names=names))
    w = rig.weights([50.0, 3150.0 + 401 * 7], idle_ms=[3150.0, 3150.0])
    assert w.shape == (2, 9)
    assert w[0, 0] == pytest.approx(0.5) and w[0, 1] == pytest.approx(0.5)
    assert w[0, 7] == pytest.approx(1.0)  # blink peak on the idle clock
    assert w[1, 8] == pytest.approx(1.0)  # smile eased in
    lead = FaceRig(names, tr, lead_ms=50, blink=None)
    assert np.allclose(lead.weights([0.0]), FaceRig(names, tr, blink=None).weights([50.0]))
    assert np.allclose(FaceRig(names, tr, lead_ms=0, blink=None).weights([20.0]), FaceRig(names, tr, blink=None).weights([20.0]))


def test_rig_with_other_viseme_sets():
    """Any number and naming of targets: a face whose targets are Rhubarb's shapes."""
    names = list("ABCDEFGH")
    aa, m = DEMO_CODE_BY_NAME["aa"], DEMO_CODE_BY_NAME["m"]
    tr = PhonemeTrack.from_arrays([aa, m, 0], [0, 100, 200], [100, 200, 300])
    rig = FaceRig(names, tr, viseme_mesh=RHUBARB_OF_CODE, viseme_names=tuple(RHUBARB_SHAPES), blink=None)
    w = rig.weights([0.0, 150.0, 250.0])
    assert w[0, names.index("D")] == 1.0 and w[0].sum() == 1.0  # AA: wide open
    assert w[1, names.index("A")] == pytest.approx(0.5)  # M (closed) half-way into silence (X: no target)
    assert w[2].sum() == 0.0  # silence (X) has no target: the base face
