"""Matrix key frames of the TimedAnim demo (T2.2, T2.3) and the rigid option."""

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.math import mat4
from kinema.paths import TIMEDANIM_KEYS, MatrixKeys

TOL = 1e-5
K = TIMEDANIM_KEYS


def test_t2_2_key_lookup_and_lerp():
    np.testing.assert_allclose(K.at(0), np.eye(4), atol=TOL)
    np.testing.assert_allclose(
        K.at(200), [[0.500398, 0.5, 0, 0], [-0.5, 0.500398, 0, 0], [0, 0, 1, 0], [25, 0, 0, 1]], atol=TOL
    )
    np.testing.assert_allclose(K.at(400), K.matrices[1], atol=0)
    np.testing.assert_allclose(
        K.at(600), [[-0.499597, 0.500796, 0, 0], [-0.500796, -0.499597, 0, 0], [0, 0, 1, 0], [37.5, 12.5, 0, 1]], atol=TOL
    )
    np.testing.assert_allclose(K.at(1200), np.eye(4), atol=TOL)
    np.testing.assert_allclose(K.at(1500), np.eye(4), atol=TOL)  # clamped, no loop


def test_float_division_not_the_books_integer_bug():
    k, k2, s = K.lookup(200)
    assert (int(k), int(k2)) == (0, 1)
    assert float(s) == 0.5  # DWORD/DWORD would give 0: the matrix would stay at key 0
    k, k2, s = K.lookup(1300)
    assert int(k) == int(k2) == 3 and 0.0 <= float(s) <= 1.0  # after the last key: k == k2


def test_vectorised_and_loop():
    t = np.array([0, 200, 600, 1000])
    np.testing.assert_allclose(K.at(t), np.stack([K.at(x) for x in t]))
    np.testing.assert_allclose(K.at(1400, loop=True), K.at(200), atol=1e-12)
    np.testing.assert_allclose(K.at(2400 + 600, loop=True), K.at(600), atol=1e-12)


def test_t2_3_lerp_degeneracy_at_1000ms():
    m = K.at(1000)
    np.testing.assert_allclose(m[:2, :2], [[5e-6, 7.965e-4], [-7.965e-4, 5e-6]], atol=1e-6)
    np.testing.assert_allclose(m[3, :3], (12.5, 12.5, 0), atol=TOL)
    assert abs(np.linalg.det(m[:3, :3])) < 1e-5  # the object all but vanishes in the XY plane


def test_rigid_option_stays_rigid():
    t = np.linspace(0, 1200, 241)
    m = K.at(t, rigid=True)
    r = m[:, :3, :3]
    # The book's keys are rotations up to their 6-digit rounding (scale 0.99999..1.0000003).
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=3e-5)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=3e-5)
    m1000 = K.at(1000, rigid=True)
    np.testing.assert_allclose(m1000[3, :3], (12.5, 12.5, 0), atol=TOL)  # same path for the translation
    # Half way between a ~π turn about Z and the identity: a ~π/2 turn.
    np.testing.assert_allclose(m1000[:3, :3], mat4.rotation_z(1.57)[:3, :3], atol=2e-3)
    np.testing.assert_allclose(K.at([0, 400, 800, 1200], rigid=True), K.matrices, atol=TOL)


def test_key_validation():
    with pytest.raises(InputError):
        MatrixKeys([0, 400, 200], np.tile(np.eye(4), (3, 1, 1)))
    with pytest.raises(InputError):
        MatrixKeys([0, 1], np.eye(4)[None])
    one = MatrixKeys([100], np.eye(4)[None] * 2)
    np.testing.assert_allclose(one.at([0, 100, 900]), np.broadcast_to(np.eye(4) * 2, (3, 4, 4)))
    same_time = MatrixKeys([0, 0], np.stack([np.eye(4), 2 * np.eye(4)]))  # zero gap: Δ := 1
    np.testing.assert_allclose(same_time.at(0), 2 * np.eye(4))
