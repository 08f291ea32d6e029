"""Routes: the book's example (T2.8), the 0.90625 boundary (T2.11), policies, constant speed."""

import math

import numpy as np
import pytest

from kinema.paths import BezierPath, Route, RouteList, StraightPath, book_example_route

TOL = 1e-5

LOCATE = {
    0: (-50, 0, 0),
    12.5: (-50, 0, 12.5),
    25: (-50, 0, 25),
    50: (-24.400778, 0, 31.630309),
    100: (17.435348, 0, 13.726565),
    200: (-0.552225, 0, -32.965183),
    259: (-49.643193, 0, -0.237872),
}


def test_t2_8_lengths_and_starts():
    r = book_example_route("book")
    np.testing.assert_allclose(r.lengths, [25.0, 144.290047, 90.138782], atol=TOL)
    np.testing.assert_allclose(r.starts, [0, 25.0, 169.290047], atol=TOL)
    assert r.total_length == pytest.approx(259.428829, abs=TOL)
    assert r.closed()


@pytest.mark.parametrize("d", sorted(LOCATE))
def test_t2_8_locate(d):
    r = book_example_route("book")
    np.testing.assert_allclose(r.locate(d), LOCATE[d], atol=TOL)
    np.testing.assert_allclose(r.position(d, "book"), LOCATE[d], atol=TOL)


def test_t2_8_locate_at_path_start_lands_in_next_path():
    idx, s = book_example_route("book").find(25.0)
    assert int(idx) == 1 and float(s) == 0.0


@pytest.mark.parametrize("d", [259.43, 300.0, -1.0])
def test_t2_8_outside_leaves_position_unchanged(d):
    r = book_example_route("book")
    before = np.array([7.0, 8.0, 9.0])
    after = r.locate(d, before)
    np.testing.assert_array_equal(after, before)
    np.testing.assert_array_equal(before, [7, 8, 9])
    assert r.locate(d) is None
    assert np.all(np.isnan(r.position(d, "book")))
    np.testing.assert_array_equal(r.position(d, "book", fill=0.0), 0.0)


def test_policies():
    r = book_example_route("book")
    total = r.total_length
    np.testing.assert_allclose(r.position(total + 50, "wrap"), LOCATE[50], atol=TOL)
    np.testing.assert_allclose(r.position(-total + 100, "wrap"), LOCATE[100], atol=TOL)
    np.testing.assert_allclose(r.position(300, "clamp"), r.paths[-1].end, atol=TOL)
    np.testing.assert_allclose(r.position(total, "clamp"), (-50, 0, 0), atol=TOL)
    np.testing.assert_allclose(r.position(-5, "clamp"), (-50, 0, 0), atol=TOL)
    # vectorised, mixed
    p = r.position([0, 12.5, 300, -1], "book", fill=-7)
    np.testing.assert_allclose(p[:2], [LOCATE[0], LOCATE[12.5]], atol=TOL)
    np.testing.assert_array_equal(p[2:], -7)
    with pytest.raises(ValueError):
        r.position(1, "bounce")


def test_t2_11_locate_boundary_code_not_prose():
    r = Route([StraightPath((0, 0, 0), (400, 0, 0)), StraightPath((400, 0, 0), (528, 0, 0))], mapping="book")
    assert r.starts[1] == 400 and r.lengths[1] == 128
    idx, s = r.find(516)
    assert int(idx) == 1
    assert float(s) == pytest.approx(0.90625, abs=1e-12)  # (d - Start) / Length, not (End - d) / Length


def test_disconnected_and_zero_length_paths():
    # Fig 2.6: paths need not connect. A zero-length path is never located (§6 item 8).
    r = Route([StraightPath((0, 0, 0), (10, 0, 0)), StraightPath((5, 5, 5), (5, 5, 5)), StraightPath((100, 0, 0), (100, 0, 10))])
    assert not r.connected()
    np.testing.assert_allclose(r.lengths, [10, 0, 10])
    np.testing.assert_allclose(r.starts, [0, 10, 10])
    idx, _ = r.find([0, 9.99, 10, 15])
    assert idx.tolist() == [0, 0, 2, 2]
    np.testing.assert_allclose(r.position(12), (100, 0, 2))
    empty = Route([])
    assert empty.total_length == 0 and empty.locate(1.0) is None


def test_arc_mapping_route_default_and_lengths():
    r = book_example_route("arc")
    assert r.mapping == "arc" and Route([]).mapping == "arc"
    np.testing.assert_allclose(r.lengths, r.arc_lengths)
    assert r.lengths[1] == pytest.approx(r.paths[1].arc_length)
    assert r.lengths[1] < r.book_lengths[1]
    # End points are the same whichever mapping.
    for mapping in ("arc", "book"):
        rr = r.with_mapping(mapping)
        np.testing.assert_allclose(rr.position(rr.starts[2]), (25, 0, -50), atol=1e-9)


def test_route_constant_speed_across_paths():
    """A robot at constant speed along a connected route (straight and curved paths) moves
    equal distances in equal times: spacing varies by < 1 % (the book's mapping: much more)."""
    r = book_example_route("arc")
    speed = 40.0
    t = np.arange(0, r.period(speed), 1 / 60)
    p = r.position_at_time(t, speed)
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    corner = np.zeros(len(step), bool)  # chord across a corner between paths is shorter than the arc
    for start in r.starts[1:]:
        k = int(start / speed * 60)
        corner[max(k - 1, 0) : k + 2] = True
    assert step[~corner].max() / step[~corner].min() - 1 < 0.01
    rb = r.with_mapping("book")
    pb = rb.position_at_time(np.arange(0, rb.period(speed), 1 / 60), speed)
    sb = np.linalg.norm(np.diff(pb, axis=0), axis=1)
    assert sb.max() / sb.min() - 1 > 0.1


def test_direction_and_yaw():
    r = book_example_route("arc")
    np.testing.assert_allclose(r.direction(10), (0, 0, 1), atol=1e-12)  # path 0 heads +Z
    assert float(r.yaw(10)) == pytest.approx(0.0)
    d = r.direction(r.starts[2] + 1)
    np.testing.assert_allclose(d, np.array([-75, 0, 50]) / math.hypot(75, 50), atol=1e-12)
    assert float(r.yaw(r.starts[2] + 1)) == pytest.approx(math.atan2(-75, 50))
    # Bezier tangent direction at the start of path 1 is toward P1.
    np.testing.assert_allclose(r.direction(r.starts[1]), np.array([50, 0, 25]) / math.hypot(50, 25), atol=1e-9)
    assert np.isnan(r.direction(-1, "book")).all()
    assert float(r.yaw(-1, "book", previous=1.25)) == 1.25


def test_route_list_book_order():
    a = Route([StraightPath((0, 0, 0), (1, 0, 0))], "A")
    b = Route([StraightPath((0, 0, 0), (0, 0, 2))], "B")
    routes = RouteList([a, b])
    assert routes.book_head is b  # T2.10: the book prepends, Locate uses the last route read
    assert routes.book_order() == [b, a]
    assert routes.find("A") is a and routes.find("a") is None and routes.find("") is None
    with pytest.raises(KeyError):
        routes.get("C")


def test_polyline_traces_route():
    r = book_example_route()
    lines = r.polyline(16)
    assert lines.shape == (1 + 16 + 1, 2, 3)
    np.testing.assert_allclose(lines[0, 0], (-50, 0, 0))
    np.testing.assert_allclose(lines[1:, 0], lines[:-1, 1], atol=1e-12)  # closed chain
