"""The book's Path/Route templates and raw Route data layout (T2.9), without the .X reader."""

import struct
import uuid

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.paths import book_example_route
from kinema.paths.xroute import PATH_GUID, PATH_TEMPLATE, ROUTE_GUID, ROUTE_TEMPLATE, pack_route, route_from_values, route_values, unpack_route


def test_guids_exact():
    # DEFINE_GUID(Path, 0xf8569bed, 0x53b6, 0x4923, 0xaf, 0xb, 0x59, 0xa0, 0x92, 0x71, 0xd5, 0x56)
    assert PATH_GUID.fields[:3] == (0xF8569BED, 0x53B6, 0x4923)
    assert PATH_GUID.bytes[8:] == bytes([0xAF, 0x0B, 0x59, 0xA0, 0x92, 0x71, 0xD5, 0x56])
    # DEFINE_GUID(Route, 0x18aa1c92, 0x16ab, 0x47a3, 0xb0, 0x2, 0x61, 0x78, 0xf9, 0xd2, 0xd1, 0x2f)
    assert ROUTE_GUID.fields[:3] == (0x18AA1C92, 0x16AB, 0x47A3)
    assert ROUTE_GUID.bytes[8:] == bytes([0xB0, 0x02, 0x61, 0x78, 0xF9, 0xD2, 0xD1, 0x2F])
    assert str(PATH_GUID).upper() in PATH_TEMPLATE and str(ROUTE_GUID).upper() in ROUTE_TEMPLATE.upper()
    assert uuid.UUID("18aa1c92-16ab-47a3-b002-6178f9d2d12f") == ROUTE_GUID
    # Member order in the file: Start, Point1, Point2, End.
    lines = [ln.split("//")[0].strip() for ln in PATH_TEMPLATE.splitlines()]
    assert [ln for ln in lines if ln.startswith("Vector")] == ["Vector Start;", "Vector Point1;", "Vector Point2;", "Vector End;"]


def test_t2_9_raw_layout():
    data = pack_route(book_example_route())
    assert len(data) == 160 == 4 + 3 * 52
    assert struct.unpack_from("<I", data, 0) == (3,)
    assert struct.unpack_from("<I", data, 4) == (0,)  # path 0 type
    assert struct.unpack_from("<3f", data, 8) == (-50, 0, 0)
    assert struct.unpack_from("<3f", data, 44) == (-50, 0, 25)  # End of path 0
    assert struct.unpack_from("<I", data, 56) == (1,)  # path 1 is curved
    r = unpack_route(data, "MyRoute", mapping="book")
    assert r == book_example_route()
    np.testing.assert_allclose(r.lengths, [25.0, 144.290047, 90.138782], atol=1e-5)


def test_raw_errors():
    data = pack_route(book_example_route())
    with pytest.raises(InputError):
        unpack_route(data[:-4])
    with pytest.raises(InputError):
        unpack_route(b"\x01")
    bad = bytearray(data)
    bad[4:8] = struct.pack("<I", 7)
    with pytest.raises(InputError, match="path 0"):
        unpack_route(bytes(bad))


def test_values_round_trip():
    r = book_example_route()
    v = route_values(r)
    assert v["NumPaths"] == 3 and v["Paths"][1]["Type"] == 1 and v["Paths"][1]["Point1"] == {"x": 0.0, "y": 0.0, "z": 50.0}
    assert route_from_values(v, "MyRoute") == r
    # Vectors given as arrays work too.
    v2 = {"NumPaths": 1, "Paths": [{"Type": 0, "Start": np.zeros(3), "Point1": [0, 0, 0], "Point2": (0, 0, 0), "End": np.array([1.0, 2, 3])}]}
    assert route_from_values(v2).paths[0].end.tolist() == [1, 2, 3]
    with pytest.raises(InputError, match="NumPaths"):
        route_from_values({"NumPaths": 2, "Paths": v2["Paths"]})
    with pytest.raises(InputError, match="missing"):
        route_from_values({"NumPaths": 1, "Paths": [{"Type": 0}]})
