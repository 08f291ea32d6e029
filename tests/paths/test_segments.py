"""Straight and Bezier segments: the spec's ch. 2 numbers (T2.4-T2.7) and arc-length travel."""

import numpy as np
import pytest
from kinema.paths import BezierPath, StraightPath, bezier_book_length, bezier_point, book_loop_scalar, segment_from_record, straight_point
from kinema.errors import InputError
from kinema.timing import calc_movement

TOL = 1e-5
P = [(-50, 25, 0), (0, 50, 0), (50, 0, 0), (25, -50, 0)]


def test_t2_1_calc_movement():
    assert calc_movement(16, 64.0) == pytest.approx(1.024, abs=TOL)
    assert calc_movement(1000, 64) == pytest.approx(64, abs=TOL)


def test_t2_4_straight_path():
    p = StraightPath((0, 0, 0), (10, 20, 30))
    np.testing.assert_allclose(p.point(0.5), (5, 10, 15), atol=TOL)
    np.testing.assert_allclose(straight_point((0, 0, 0), (10, 20, 30), 0.5), (5, 10, 15), atol=TOL)
    assert p.book_length == pytest.approx(37.416574, abs=TOL)
    assert p.arc_length == p.book_length
    assert p.scalar_at(32, "book") == pytest.approx(0.855236, abs=TOL)
    np.testing.assert_allclose(p.point_at(32, "book"), (8.552360, 17.104719, 25.657079), atol=TOL)
    # A straight line is already arc-length parameterised: both mappings agree.
    np.testing.assert_allclose(p.point_at(32, "arc"), p.point_at(32, "book"), atol=1e-12)
    # No clamp: the book extrapolates past End.
    np.testing.assert_allclose(p.point_at(2 * p.book_length), (20, 40, 60), atol=TOL)


def test_t2_5_timed_straight_loop():
    np.testing.assert_allclose(book_loop_scalar([500, 1000, 1001, 1501]), [0.5, 1.0, 0.0, 0.5], atol=TOL)


def test_t2_6_bezier_points():
    b = BezierPath(*P)
    np.testing.assert_allclose(b.point(0), P[0], atol=TOL)
    np.testing.assert_allclose(b.point(1), P[3], atol=TOL)
    np.testing.assert_allclose(b.point(0.25), (-13.671875, 30.859375, 0), atol=TOL)
    np.testing.assert_allclose(b.point(0.5), (15.625, 15.625, 0), atol=TOL)
    np.testing.assert_allclose(b.point(0.75), (30.859375, -13.671875, 0), atol=TOL)
    # the batched function: the same hand-worked values (spec T2.6), not b.point again
    np.testing.assert_allclose(bezier_point(*P, [0.25, 0.5]), [(-13.671875, 30.859375, 0), (15.625, 15.625, 0)], atol=TOL)


def test_t2_7_bezier_book_length_and_distance():
    b = BezierPath(*P)
    assert b.book_length == pytest.approx(144.290047, abs=TOL)
    assert bezier_book_length(*P) == pytest.approx(144.290047, abs=TOL)
    assert b.scalar_at(50, "book") == pytest.approx(0.346524, abs=TOL)
    np.testing.assert_allclose(b.point_at(50, "book"), (-1.142136, 27.092304, 0), atol=TOL)
    np.testing.assert_allclose(b.point_at(b.book_length, "book"), P[3], atol=TOL)  # item 29


def test_true_arc_length_matches_adaptive_quadrature():
    b = BezierPath(*P)
    # Independent reference: composite Simpson on 200 000 intervals (error ~1e-15 here).
    s = np.linspace(0.0, 1.0, 200_001)
    f = np.linalg.norm(b.tangent(s), axis=1)
    ref = (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()) * (s[1] - s[0]) / 3
    assert b.arc_length == pytest.approx(ref, abs=1e-9)
    assert b.arc_length == pytest.approx(141.956, abs=1e-3)  # spec: "true arc length ≈ 141.956"
    assert b.book_length / b.arc_length - 1 == pytest.approx(0.0164, abs=5e-4)


def test_arc_mapping_inverts_arc_length():
    b = BezierPath(*P)
    d = np.random.default_rng(1).uniform(0, b.arc_length, 2000)
    s = b.scalar_at(d, "arc")
    np.testing.assert_allclose(b.arc_length_at(s), d, atol=1e-9)
    assert b.scalar_at(0.0) == 0.0 and b.scalar_at(b.arc_length) == 1.0
    assert np.all(np.diff(b.scalar_at(np.linspace(0, b.arc_length, 500))) > 0)


@pytest.mark.parametrize("mapping, varies", [("arc", False), ("book", True)])
def test_constant_speed_travel(mapping, varies):
    """Equal-time samples are equally spaced (< 1 %) with arc length; the book's mapping is not."""
    b = BezierPath(*P)
    length = b.length(mapping)
    t = np.linspace(0.0, 1.0, 401)  # 1 s at length units/s
    p = b.point_at(t * length, mapping)
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    spread = step.max() / step.min() - 1
    if varies:
        assert spread > 0.2
    else:
        assert spread < 0.01
        assert spread < 1e-4  # in fact far better than the acceptance bound


def test_degenerate_curves():
    # Control points on the end points: the tangent vanishes at both ends.
    c = BezierPath((0, 0, 0), (0, 0, 0), (10, 0, 0), (10, 0, 0))
    assert c.arc_length == pytest.approx(10.0, abs=1e-9)
    np.testing.assert_allclose(c.point_at([0, 5, 10]), [(0, 0, 0), (5, 0, 0), (10, 0, 0)], atol=1e-6)
    np.testing.assert_allclose(c.direction([0, 0.5, 1]), np.tile([1.0, 0, 0], (3, 1)), atol=1e-9)
    # A point: length 0, no direction, no division by zero.
    z = BezierPath((1, 1, 1), (1, 1, 1), (1, 1, 1), (1, 1, 1))
    assert z.arc_length == 0 and z.book_length == 0
    assert z.scalar_at(3.0) == 0.0
    np.testing.assert_array_equal(z.direction(0.3), 0.0)
    assert StraightPath((1, 2, 3), (1, 2, 3)).scalar_at(5.0) == 0.0


def test_segment_records():
    c = [(0, 10, 0), (1, 2, 3), (4, 5, 6), (0, 10, 150)]
    s = segment_from_record(0, c)
    assert isinstance(s, StraightPath)
    np.testing.assert_array_equal(s.controls, c)  # unused middle points are kept for round trips
    assert s.record()[0] == 0
    b = segment_from_record(1, c)
    assert isinstance(b, BezierPath) and b.end.tolist() == [0, 10, 150]
    with pytest.raises(InputError):
        segment_from_record(2, c)
