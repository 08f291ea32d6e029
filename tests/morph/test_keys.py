"""Spec ch08-11 §4 items 3, 12-18: key lookup, segment scalar, looping, the book's NaN fixed."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.morph import find_set, segment, set_weights, update
from kinema.scene.morph import BASE, MorphAnimationSet


def _sets() -> list[MorphAnimationSet]:
    # MyAnimation1 {0: MyMesh1, 500: MyMesh2}; MyAnimation2 {0:1, 500:2, 1000:3, 1500:2}; base = MyMesh1
    a1 = MorphAnimationSet("MyAnimation1", 0, [0, 500], [BASE, 0], ["MyMesh1", "MyMesh2"])
    a2 = MorphAnimationSet("MyAnimation2", 0, [0, 500, 1000, 1500], [BASE, 0, 1, 0], ["MyMesh1", "MyMesh2", "MyMesh3", "MyMesh2"])
    return [a1, a2]


def test_scalar_time_over_length() -> None:
    # §4.3: scalar(250, 1000) = 0.25 -- a one-segment set 0 -> 1000
    ms = MorphAnimationSet("s", 0, [0, 1000], [BASE, 0])
    assert segment(ms, 250)[2] == pytest.approx(0.25, abs=0)


@pytest.mark.parametrize(
    "t, src, tgt, s",
    [
        (700, "MyMesh2", "MyMesh3", 0.4),  # §4.12
        (0, "MyMesh1", "MyMesh2", 0.0),  # §4.13
        (499, "MyMesh1", "MyMesh2", 0.998),
        (500, "MyMesh2", "MyMesh3", 0.0),
        (1499, "MyMesh3", "MyMesh2", 0.998),  # §4.14
        (1500, "MyMesh2", "MyMesh2", 0.0),  # fixed rule; the book gives NaN
        (1501, "MyMesh1", "MyMesh2", 0.0),  # §4.15: 1501 % 1501 = 0
        (1600, "MyMesh1", "MyMesh2", 0.198),  # 1600 % 1501 = 99
    ],
)
def test_update_book_examples(t: float, src: str, tgt: str, s: float) -> None:
    got = update(_sets(), "MyAnimation2", t, loop=True)
    assert got[:2] == (src, tgt)
    assert got[2] == pytest.approx(s, abs=1e-12)


def test_book_nan_at_length_documented() -> None:
    # the CD code at Time == Length: k1 = k2 = last, scalar = (1/(1500-1500)) * (1500-1500)
    with np.errstate(divide="ignore", invalid="ignore"):
        book = (np.float32(1.0) / np.float32(0.0)) * np.float32(0.0)
    assert np.isnan(book)
    assert update(_sets(), "MyAnimation2", 1500, loop=False) == ("MyMesh2", "MyMesh2", 0.0)


def test_clamp_and_lookup() -> None:
    sets = _sets()
    # §4.15: non-loop 1600 -> clamped to 1500
    assert update(sets, "MyAnimation2", 1600, loop=False) == ("MyMesh2", "MyMesh2", 0.0)
    # §4.16: length 500, case-insensitive names, unknown -> (None, None, 0)
    assert sets[0].length == 500
    assert update(sets, "myanimation2", 700)[:2] == ("MyMesh2", "MyMesh3")
    assert update(sets, "nope", 700) == (None, None, 0.0)
    # kinema's default set is the first in file order (the book's is the last parsed)
    assert find_set(sets, None) is sets[0]


def test_before_first_key_and_duplicate_times() -> None:
    ms = MorphAnimationSet("late", 0, [100, 200, 200, 300], [BASE, 0, 1, 0])
    k1, k2, s = segment(ms, 50, loop="clamp")
    assert (int(k1), int(k2), float(s)) == (0, 1, 0.0)  # the book underflows a DWORD here
    k1, k2, s = segment(ms, 200, loop="clamp")
    assert (int(k1), int(k2), float(s)) == (2, 3, 0.0)  # no zero-length segment
    assert np.all(np.isfinite(segment(ms, np.linspace(0, 400, 101), loop="clamp")[2]))


def test_segment_vectorised_matches_scalar() -> None:
    ms = _sets()[1]
    ts = np.array([0, 123, 499, 500, 777, 1499, 1500, 2000, 3003.5])
    k1, k2, s = segment(ms, ts, loop="repeat")
    for i, t in enumerate(ts):
        a, b, c = segment(ms, t, loop="repeat")
        assert (int(a), int(b)) == (k1[i], k2[i]) and float(c) == pytest.approx(s[i])


def test_weights_cross_fade() -> None:
    # at t = 700: 0.6 on MyMesh2 (target 0) and 0.4 on MyMesh3 (target 1); base keys add nothing
    ms = _sets()[1]
    np.testing.assert_allclose(set_weights(ms, 2, 700), [0.6, 0.4], atol=1e-7)
    np.testing.assert_allclose(set_weights(ms, 2, 250), [0.5, 0.0], atol=1e-7)
    np.testing.assert_allclose(set_weights(ms, 2, 1200), [0.4, 0.6], atol=1e-7)
    # one weight row per time
    assert set_weights(ms, 2, np.array([0, 700, 1200])).shape == (3, 2)


def test_key_weights_interpolate_to_the_segment_weights() -> None:
    # one-hot rows per key, linearly interpolated between key times == set_weights (glTF LINEAR weights)
    ms = _sets()[1]
    kw = ms.key_weights(2)
    np.testing.assert_array_equal(kw, [[0, 0], [1, 0], [0, 1], [1, 0]])
    for t in (0, 250, 700, 1200, 1499):
        lin = np.array([np.interp(t, ms.times, kw[:, j]) for j in range(2)])
        np.testing.assert_allclose(set_weights(ms, 2, t), lin, atol=1e-6)
