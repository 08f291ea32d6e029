"""Routes through the .X layer: route.x (Chap02), the book's MyRoute text, GUID dispatch, round trips."""

import numpy as np
import pytest

from conftest import shared_path
from kinema.errors import InputError

from kinema.io import x  # noqa: E402  (kinema's own module: it imports or the test fails)
from kinema.paths import BezierPath, StraightPath  # noqa: E402
from kinema.paths.xroute import (  # noqa: E402
    PATH_GUID,
    ROUTE_GUID,
    pack_route,
    read_routes,
    route_objects,
    route_templates,
    route_to_xobject,
    routes_from_scene,
    write_routes,
)

TOL = 1e-5

# The book's item-39 instance (ASCII minus), without template declarations: the parser knows them.
MY_ROUTE = b"""xof 0303txt 0032
Route MyRoute {
   3; // 3 paths
   0; // Straight path type
   -50.0, 0.0, 0.0;
   0.0, 0.0, 0.0;
   0.0, 0.0, 0.0;
   -50.0, 0.0, 25.0;,
   1; // Curved path type
   -50.0, 0.0, 25.0;
   0.0, 0.0, 50.0;
   50.0, 0.0, 0.0;
   25.0, 0.0, -50.0;,
   0; // Straight path type
   25.0, 0.0, -50.0;
   0.0, 0.0, 0.0;
   0.0, 0.0, 0.0;
   -50.0, 0.0, 0.0;;
}
"""


def _route_x():
    return shared_path("book", "cd", "Chap02", "Data", "route.x")


def test_route_x_loads():
    routes = read_routes(_route_x())
    assert [r.name for r in routes] == ["Robot", "Camera", "Target"]
    assert routes.book_head.name == "Target"  # the book prepends: its Locate uses the last route
    robot = routes.get("Robot")
    assert [p.type for p in robot] == [0, 1, 1, 0, 0]
    assert robot.closed()
    np.testing.assert_array_equal(robot[0].point1, (0, 10, 0))  # "Unused" points kept as stored
    np.testing.assert_allclose(robot.position(0.0), (0, 10, 0))
    assert robot.paths == routes.get("Target").paths  # the Target route is the Robot route
    np.testing.assert_allclose(robot.with_mapping("book").lengths[:2], [150.0, 0.5 * (75 + 75 * 2**0.5 + 75) + 0.5 * 150 * 2**0.5], atol=TOL)
    cam = routes.get("Camera")
    assert all(isinstance(p, BezierPath) for p in cam) and cam.closed()
    np.testing.assert_allclose(cam.position(0.0), (0, 80, 300))


def test_route_x_round_trips_unchanged():
    src = _route_x()
    xf = x.read(src)
    # Through the .X writer alone, every format.
    for fmt in ("txt", "bin", "tzip", "bzip"):
        again = x.read(x.write(xf, None, format=fmt))
        assert again.equals(xf), fmt
    # Through Route objects: the same objects and values come back, templates with exact GUIDs.
    routes = read_routes(src)
    data = write_routes(routes)
    back = x.read(data)
    assert back.declared_templates == ["Path", "Route"]
    assert back.templates["Path"].guid == PATH_GUID and back.templates["Route"].guid == ROUTE_GUID
    assert len(back.objects) == len(xf.objects)
    for a, b in zip(back.objects, xf.objects):
        assert a.equals(b), a.name
    assert read_routes(data) == routes
    # And a 64-bit binary copy reads back to the same routes.
    assert read_routes(write_routes(routes, format="bin", float_size=64)) == routes


def test_write_to_file(tmp_path):
    routes = read_routes(MY_ROUTE)
    out = tmp_path / "my.x"
    write_routes(routes, out)
    assert out.read_bytes().startswith(b"xof 0303txt 0032")
    assert read_routes(out) == routes


def test_my_route_as_parsed_t2_8_t2_9():
    (r,) = read_routes(MY_ROUTE, mapping="book")
    assert r.name == "MyRoute"
    assert isinstance(r[0], StraightPath) and isinstance(r[1], BezierPath)
    np.testing.assert_allclose(r.lengths, [25.0, 144.290047, 90.138782], atol=TOL)
    np.testing.assert_allclose(r.starts, [0, 25.0, 169.290047], atol=TOL)
    np.testing.assert_allclose(r.locate(100), (17.435348, 0, 13.726565), atol=TOL)
    np.testing.assert_allclose(r.locate(200), (-0.552225, 0, -32.965183), atol=TOL)
    assert len(pack_route(r)) == 160


def test_t2_10_route_list_order():
    data = MY_ROUTE.replace(b"MyRoute", b"A") + MY_ROUTE.split(b"\n", 1)[1].replace(b"MyRoute", b"B")
    routes = read_routes(data)
    assert [r.name for r in routes] == ["A", "B"]
    assert routes.book_head.name == "B"


def test_t3_15_dispatch_by_guid_and_nested():
    text = b"""xof 0303txt 0032
template Itinerary {
  <18AA1C92-16AB-47a3-B002-6178F9D2D12F>
  DWORD NumPaths;
  array Path Paths[NumPaths];
}
Frame Holder {
  Itinerary Trip {
    1;
    0; 1.0, 2.0, 3.0; 0.0, 0.0, 0.0; 0.0, 0.0, 0.0; 4.0, 6.0, 3.0;;
  }
}
"""
    (r,) = read_routes(text)
    assert r.name == "Trip" and r.total_length == pytest.approx(5.0)
    (obj,) = route_objects(x.read(text, templates=route_templates()))
    assert obj.template_name == "Itinerary" and obj.guid == ROUTE_GUID


def test_scene_extras_and_xobject():
    import kinema

    scene = kinema.load(_route_x())
    routes = routes_from_scene(scene)
    assert [r.name for r in routes] == ["Robot", "Camera", "Target"]
    obj = route_to_xobject(routes[1])
    assert obj.template_name == "Route" and obj.guid == ROUTE_GUID and obj.name == "Camera"
    assert obj.equals(route_objects(x.read(_route_x()))[1])


def test_bad_route_data_is_input_error():
    bad = MY_ROUTE.replace(b"   1; // Curved", b"   7; // Curved")
    with pytest.raises(InputError, match="path 1"):
        read_routes(bad)
    short = MY_ROUTE.replace(b"   3; // 3 paths", b"   4; // 4 paths")
    with pytest.raises(InputError):
        read_routes(short)
