"""The book's ``Path`` and ``Route`` .X templates (ch01-03 §2 items 37-40): routes in .X files.

``Route`` objects are found by template **GUID** (as the book's parser does, T3.15), anywhere in
the file (the parser always recurses into children), and come back in file order as a
:class:`~kinema.paths.RouteList` (whose ``book_head`` is the route the book's ``Locate`` uses).
Reading and writing go through :mod:`kinema.io.x`; :func:`pack_route` / :func:`unpack_route`
give the book's raw data layout (``DWORD NumPaths`` then per path ``DWORD Type`` and 12 floats
Start, Point1, Point2, End: ``4 + 52·N`` bytes, little-endian, no padding).
"""

from __future__ import annotations

import os
import struct
import uuid
from typing import Any, Iterable, Mapping as TMapping

import numpy as np

from ..errors import InputError
from .route import Route, RouteList
from .segments import Mapping, PathSegment, segment_from_record

__all__ = [
    "PATH_GUID",
    "ROUTE_GUID",
    "PATH_TEMPLATE",
    "ROUTE_TEMPLATE",
    "TEMPLATES",
    "pack_route",
    "unpack_route",
    "route_values",
    "route_from_values",
    "route_from_xobject",
    "route_to_xobject",
    "routes_from_xfile",
    "routes_from_scene",
    "route_objects",
    "route_templates",
    "read_routes",
    "write_routes",
]

#: ``DEFINE_GUID(Path, 0xf8569bed, 0x53b6, 0x4923, 0xaf, 0xb, 0x59, 0xa0, 0x92, 0x71, 0xd5, 0x56)``
PATH_GUID = uuid.UUID("F8569BED-53B6-4923-AF0B-59A09271D556")
#: ``DEFINE_GUID(Route, 0x18aa1c92, 0x16ab, 0x47a3, 0xb0, 0x2, 0x61, 0x78, 0xf9, 0xd2, 0xd1, 0x2f)``
ROUTE_GUID = uuid.UUID("18AA1C92-16AB-47a3-B002-6178F9D2D12F")

PATH_TEMPLATE = """template Path {
   <F8569BED-53B6-4923-AF0B-59A09271D556>
   DWORD Type;       // 0=straight, 1=curved
   Vector Start;  // Start point
   Vector Point1; // Midpoint 1
   Vector Point2; // Midpoint 2
   Vector End;    // End point
}
"""

ROUTE_TEMPLATE = """template Route {
     <18AA1C92-16AB-47a3-B002-6178F9D2D12F>
     DWORD NumPaths;
     array Path Paths[NumPaths];
}
"""

#: Both templates (they need the standard ``Vector`` template, which the .X layer knows).
TEMPLATES = PATH_TEMPLATE + "\n" + ROUTE_TEMPLATE

_PATH_FIELDS = ("Start", "Point1", "Point2", "End")
_PATH_STRUCT = struct.Struct("<I12f")


# -- raw data (the book's GetObjectData view) -----------------------------------------------------
def pack_route(route: Route | Iterable[PathSegment]) -> bytes:
    """The book's raw ``Route`` data: ``NumPaths`` then ``Type`` + 4 float3 per path (float32)."""
    paths = list(route)
    out = [struct.pack("<I", len(paths))]
    for p in paths:
        kind, c = p.record()
        out.append(_PATH_STRUCT.pack(kind, *np.asarray(c, np.float32).reshape(-1).tolist()))
    return b"".join(out)


def unpack_route(data: bytes, name: str = "", mapping: Mapping = "arc") -> Route:
    """Parse raw ``Route`` data as the book's ``cXRouteParser::ParseObject`` does."""
    if len(data) < 4:
        raise InputError("Route data: too short for NumPaths", offset=0, expected="4 bytes", found=f"{len(data)}")
    (n,) = struct.unpack_from("<I", data, 0)
    need = 4 + _PATH_STRUCT.size * n
    if len(data) != need:
        raise InputError(f"Route data: {n} paths need {need} bytes", offset=0, expected=str(need), found=str(len(data)))
    paths = []
    for i in range(n):
        kind, *f = _PATH_STRUCT.unpack_from(data, 4 + i * _PATH_STRUCT.size)
        paths.append(_segment(kind, f, f"path {i}"))
    return Route(paths, name, mapping)


def _segment(kind: int, controls: Any, where: str) -> PathSegment:
    try:
        return segment_from_record(int(kind), controls)
    except InputError as e:
        raise InputError(f"Route {where}: {e.message}", expected="Type 0 (straight) or 1 (curved)", found=str(kind)) from None
    except (ValueError, TypeError) as e:
        raise InputError(f"Route {where}: bad path data ({e})") from None


# -- structured values (the .X layer's XObject.values) --------------------------------------------
def _vector(v: Any, where: str) -> list[float]:
    if isinstance(v, TMapping):
        try:
            return [float(v["x"]), float(v["y"]), float(v["z"])]
        except KeyError:
            raise InputError(f"{where}: Vector without x, y, z members", found=str(sorted(v))) from None
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise InputError(f"{where}: expected a 3-component Vector", found=str(a.shape[0]))
    return a.tolist()


def route_values(route: Route) -> dict[str, Any]:
    """``Route`` template values: ``{"NumPaths": N, "Paths": [{"Type", "Start", ...}, ...]}``,
    vectors as ``{"x", "y", "z"}`` dicts."""
    paths = []
    for p in route.paths:
        kind, c = p.record()
        entry: dict[str, Any] = {"Type": int(kind)}
        for k, name in enumerate(_PATH_FIELDS):
            entry[name] = {"x": float(c[k, 0]), "y": float(c[k, 1]), "z": float(c[k, 2])}
        paths.append(entry)
    return {"NumPaths": len(paths), "Paths": paths}


def route_from_values(values: TMapping[str, Any], name: str = "", mapping: Mapping = "arc") -> Route:
    """A :class:`Route` from ``Route`` template values (member names as in the template)."""
    try:
        n = int(values["NumPaths"])
        items = values["Paths"]
    except KeyError as e:
        raise InputError(f"Route {name!r}: missing member {e.args[0]}") from None
    items = list(items) if not isinstance(items, np.ndarray) or items.dtype.names is None else [dict(zip(items.dtype.names, r)) for r in items]
    if len(items) != n:
        raise InputError(f"Route {name!r}: NumPaths is {n} but {len(items)} paths follow", expected=str(n), found=str(len(items)))
    paths = []
    for i, it in enumerate(items):
        where = f"Route {name!r} path {i}"
        try:
            kind = it["Type"]
            controls = [_vector(it[f], f"{where} {f}") for f in _PATH_FIELDS]
        except KeyError as e:
            raise InputError(f"{where}: missing member {e.args[0]}") from None
        paths.append(_segment(kind, controls, f"{name!r} path {i}"))
    return Route(paths, name, mapping)


# -- through kinema.io.x ----------------------------------------------------------------------------
def _xio():
    try:
        from ..io import x as xio
    except ImportError as e:
        raise InputError(f"the .X reader is not available ({e})") from None
    if not hasattr(xio, "read"):
        raise InputError("the .X reader is not available (kinema.io.x has no read())")
    return xio


_REGISTRY: Any = None


def route_templates() -> Any:
    """A :class:`kinema.io.x.TemplateRegistry`: the standard templates plus the book's Path and
    Route (what the book's parser registers; a file's own definitions still win)."""
    global _REGISTRY
    if _REGISTRY is None:
        reg = _xio().TemplateRegistry.standard()
        reg.register(TEMPLATES)
        _REGISTRY = reg
    return _REGISTRY


def _is_route(obj: Any) -> bool:
    g = getattr(obj, "guid", None)
    if g is not None:
        return g == ROUTE_GUID
    return getattr(obj, "template_name", None) == "Route"


def route_from_xobject(obj: Any, mapping: Mapping = "arc") -> Route:
    """A :class:`Route` from an :class:`kinema.io.x.XObject` whose template has the Route GUID."""
    if not _is_route(obj):
        raise InputError(f"object {getattr(obj, 'name', '')!r} is a {getattr(obj, 'template_name', '?')}, not a Route", expected=f"template GUID {ROUTE_GUID}")
    return route_from_values(obj.values, obj.name or "", mapping)


def route_objects(xfile: Any) -> list[Any]:
    """The ``Route`` data objects of an :class:`~kinema.io.x.XFile` (by template GUID, at any
    depth, file order; references are not visited twice)."""
    return [o for o, _parent, _depth, is_ref in xfile.walk() if not is_ref and _is_route(o)]


def routes_from_xfile(xfile: Any, mapping: Mapping = "arc") -> RouteList:
    """Every ``Route`` object in an :class:`kinema.io.x.XFile` as a :class:`RouteList`."""
    return RouteList(route_from_xobject(o, mapping) for o in route_objects(xfile))


def routes_from_scene(scene: Any, mapping: Mapping = "arc") -> RouteList:
    """The routes of a :class:`kinema.scene.Scene` loaded from an .X file (``kinema.load``): its
    ``extras`` objects whose template has the Route GUID, whatever the template is called."""
    objs = [o for group in scene.extras.values() for o in group if _is_route(o)]
    return RouteList(route_from_xobject(o, mapping) for o in objs)


def read_routes(source: str | os.PathLike[str] | bytes, mapping: Mapping = "arc") -> RouteList:
    """Read the routes of an .X file (a path or the file's bytes) through :func:`kinema.io.x.read`.

    The Path and Route templates are known even if the file does not declare them."""
    return routes_from_xfile(_xio().read(source, templates=route_templates()), mapping)


def route_to_xobject(route: Route) -> Any:
    """An :class:`kinema.io.x.XObject` of the book's ``Route`` template holding ``route``."""
    xio = _xio()
    reg = route_templates()
    values = route_values(route)
    values["Paths"] = xio.StructArray.from_dicts(reg["Path"], values["Paths"])
    return xio.XObject(reg["Route"], route.name or None, values, [])


def write_routes(
    routes: Route | Iterable[Route], path: str | os.PathLike[str] | None = None, *, format: str = "txt", float_size: int = 32
) -> bytes | None:
    """Write routes (declaring the Path and Route templates) through :func:`kinema.io.x.write`.

    Returns the file's bytes when ``path`` is None."""
    xio = _xio()
    rs = [routes] if isinstance(routes, Route) else list(routes)
    return xio.write([route_to_xobject(r) for r in rs], path, format=format, float_size=float_size, templates=route_templates())
