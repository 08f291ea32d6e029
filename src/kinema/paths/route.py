"""Routes: sequences of straight / Bezier paths, connected or not, travelled by distance or time.

A :class:`Route` holds its paths, each path's length and the cumulative distance at which it
starts (the book's ``sPath.Start``/``Length``, ch01-03 §2 items 31-36). A distance ``d`` lies in
path ``i`` when ``start_i <= d < start_i + length_i`` -- so with end-to-end paths the end of path
``i`` is never located, ``d`` lands in path ``i+1`` at ``s = 0``, and zero-length paths are never
located (§6 item 8). Outside ``[0, total)`` the behaviour is a *policy*:

* ``"wrap"`` (default): ``d mod total``, a looping route (the demos' "runs continuously");
* ``"clamp"``: hold the first / last point;
* ``"book"``: nothing is located -- :meth:`Route.locate` returns the caller's position unchanged,
  the vectorised methods give ``fill`` (NaN unless told).

``mapping`` picks how lengths and in-path scalars are measured: ``"arc"`` (true arc length,
constant speed; kinema's default) or ``"book"`` (the book's approximate Bezier length and
``s = (d - start) / length``), see :mod:`kinema.paths.segments`.
"""

from __future__ import annotations

from typing import Iterable, Iterator, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .orientation import yaw_from_direction
from .segments import BezierPath, Mapping, PathSegment, StraightPath

__all__ = ["Policy", "POLICIES", "Route", "RouteList", "book_example_route"]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

Policy = Literal["wrap", "clamp", "book"]
POLICIES = ("wrap", "clamp", "book")


class Route:
    """A named sequence of path segments with cumulative starts and lengths."""

    def __init__(self, paths: Iterable[PathSegment], name: str = "", mapping: Mapping = "arc") -> None:
        if mapping not in ("arc", "book"):
            raise ValueError(f"unknown distance mapping {mapping!r} (expected 'arc' or 'book')")
        self.paths: tuple[PathSegment, ...] = tuple(paths)
        for p in self.paths:
            if not isinstance(p, PathSegment):
                raise TypeError(f"Route paths must be PathSegment objects, got {type(p).__name__}")
        self.name = name
        self.mapping: Mapping = mapping
        self.lengths: F64 = np.array([p.length(mapping) for p in self.paths], dtype=np.float64)
        # Start_0 = 0, Start_i = Start_{i-1} + Length_{i-1} (item 33), accumulated in order.
        starts = np.zeros(len(self.paths))
        for i in range(1, len(self.paths)):
            starts[i] = starts[i - 1] + self.lengths[i - 1]
        self.starts: F64 = starts
        self.total_length = float(starts[-1] + self.lengths[-1]) if len(self.paths) else 0.0
        for a in (self.lengths, self.starts):
            a.flags.writeable = False

    # -- container ------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.paths)

    def __iter__(self) -> Iterator[PathSegment]:
        return iter(self.paths)

    def __getitem__(self, i: int) -> PathSegment:
        return self.paths[i]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Route):
            return NotImplemented
        return self.name == other.name and self.paths == other.paths

    def __hash__(self) -> int:
        return hash((self.name, self.paths))

    def __repr__(self) -> str:
        kinds = "".join("S" if isinstance(p, StraightPath) else "C" for p in self.paths)
        return f"Route({self.name!r}, {len(self)} paths [{kinds}], length {self.total_length:.6g}, mapping={self.mapping!r})"

    def with_mapping(self, mapping: Mapping) -> "Route":
        """The same paths measured with another distance mapping."""
        return Route(self.paths, self.name, mapping)

    @property
    def book_lengths(self) -> F64:
        return np.array([p.book_length for p in self.paths])

    @property
    def arc_lengths(self) -> F64:
        return np.array([p.arc_length for p in self.paths])

    def connected(self, tol: float = 1e-6) -> bool:
        """Whether every path starts where the previous one ends (the book does not require it)."""
        return all(np.allclose(a.end, b.start, atol=tol) for a, b in zip(self.paths, self.paths[1:]))

    def closed(self, tol: float = 1e-6) -> bool:
        """Connected and ending where it starts."""
        return bool(len(self.paths)) and self.connected(tol) and bool(np.allclose(self.paths[-1].end, self.paths[0].start, atol=tol))

    # -- lookup -----------------------------------------------------------------------------------
    def find(self, distance: ArrayLike) -> tuple[I64, F64]:
        """The book's lookup: ``(path index, scalar s)`` for each distance; index -1 (and s NaN)
        where no path has ``start <= d < start + length``."""
        d = np.asarray(distance, dtype=np.float64)
        n = len(self.paths)
        if n == 0:
            return np.full(d.shape, -1, np.int64), np.full(d.shape, np.nan)
        idx = np.searchsorted(self.starts, d, side="right").astype(np.int64) - 1
        safe = np.clip(idx, 0, n - 1)
        found = (idx >= 0) & (d < self.starts[safe] + self.lengths[safe])
        idx = np.where(found, idx, -1)
        return idx, self._scalars(idx, d)

    def _scalars(self, idx: I64, d: F64) -> F64:
        s = np.full(d.shape, np.nan)
        for i, p in enumerate(self.paths):
            m = idx == i
            if np.any(m):
                local = d[m] - self.starts[i]
                if self.mapping == "book":
                    s[m] = local / self.lengths[i] if self.lengths[i] > 0 else 0.0
                else:
                    s[m] = p.scalar_at(local, "arc")
        return s

    def wrap_distance(self, distance: ArrayLike, policy: Policy = "wrap") -> F64:
        """Apply the out-of-range policy to a distance (``"book"`` leaves it as it is)."""
        d = np.asarray(distance, dtype=np.float64)
        if policy == "book":
            return d
        total = self.total_length
        if policy == "wrap":
            if total <= 0:
                return np.zeros_like(d)
            w = np.mod(d, total)
            return np.where(w >= total, 0.0, w)
        if policy == "clamp":
            return np.clip(d, 0.0, total)
        raise ValueError(f"unknown route policy {policy!r} (expected one of {', '.join(POLICIES)})")

    def resolve(self, distance: ArrayLike, policy: Policy = "wrap") -> tuple[I64, F64]:
        """``(path index, scalar)`` after the policy; index -1 only under ``"book"`` (or an empty /
        zero-length route)."""
        d = self.wrap_distance(distance, policy)
        idx, s = self.find(d)
        if policy in ("wrap", "clamp"):
            miss = idx < 0
            if np.any(miss):  # d == total (clamp) or rounding at the seam: the end of the last real path
                nz = np.flatnonzero(self.lengths > 0)
                if len(nz):
                    last = int(nz[-1]) if policy == "clamp" else int(nz[0])
                    idx = np.where(miss, last, idx)
                    s = np.where(miss, 1.0 if policy == "clamp" else 0.0, s)
                    if policy == "clamp":
                        first = int(nz[0])
                        low = miss & (d <= 0.0)
                        idx = np.where(low, first, idx)
                        s = np.where(low, 0.0, s)
        return idx, s

    def _eval(self, idx: I64, s: F64, what: str, fill: float) -> F64:
        out = np.full(idx.shape + (3,), fill, dtype=np.float64)
        for i, p in enumerate(self.paths):
            m = idx == i
            if np.any(m):
                out[m] = p.point(s[m]) if what == "point" else p.direction(s[m])
        return out

    def position(self, distance: ArrayLike, policy: Policy = "wrap", fill: float = np.nan) -> F64:
        """Position(s) at ``distance`` along the route (``(...)`` → ``(..., 3)``)."""
        idx, s = self.resolve(distance, policy)
        return self._eval(idx, s, "point", fill)

    def direction(self, distance: ArrayLike, policy: Policy = "wrap", fill: float = np.nan) -> F64:
        """Unit direction of travel at ``distance`` (the path tangent)."""
        idx, s = self.resolve(distance, policy)
        return self._eval(idx, s, "direction", fill)

    def yaw(self, distance: ArrayLike, policy: Policy = "wrap", previous: ArrayLike = 0.0) -> F64:
        """Heading angle about +Y, ``atan2(dir.x, dir.z)`` (spec §6 item 6); ``previous`` where the
        direction is vertical, zero or not located."""
        return yaw_from_direction(np.nan_to_num(self.direction(distance, policy), nan=0.0), previous)

    def locate(self, distance: float, position: ArrayLike | None = None) -> F64 | None:
        """The book's ``Locate``: the point at ``distance``, or ``position`` unchanged when no path
        contains it (``d < 0`` or ``d >= total``). Returns a new array, never writes to ``position``."""
        idx, s = self.find(np.asarray(float(distance)))
        if int(idx) < 0:
            return None if position is None else np.asarray(position, dtype=np.float64)
        return self.paths[int(idx)].point(float(s))

    # -- time ---------------------------------------------------------------------------------------
    @staticmethod
    def distance_at(t: ArrayLike, speed: float) -> F64:
        """Distance covered after ``t`` seconds at ``speed`` units/s (book item 35 in ms: ``speed/1000 · ms``)."""
        return np.asarray(t, dtype=np.float64) * float(speed)

    def position_at_time(self, t: ArrayLike, speed: float, policy: Policy = "wrap", fill: float = np.nan) -> F64:
        return self.position(self.distance_at(t, speed), policy, fill)

    def direction_at_time(self, t: ArrayLike, speed: float, policy: Policy = "wrap", fill: float = np.nan) -> F64:
        return self.direction(self.distance_at(t, speed), policy, fill)

    def period(self, speed: float) -> float:
        """Seconds for one trip along the whole route at ``speed``."""
        return self.total_length / float(speed)

    # -- drawing --------------------------------------------------------------------------------------
    def polyline(self, samples_per_path: int = 32) -> F64:
        """``(L, 2, 3)`` line segments tracing every path (for :attr:`kinema.scene.Snapshot.lines`)."""
        segs = []
        for p in self.paths:
            n = 1 if isinstance(p, StraightPath) else max(1, samples_per_path)
            pts = p.point(np.linspace(0.0, 1.0, n + 1))
            segs.append(np.stack([pts[:-1], pts[1:]], axis=1))
        return np.concatenate(segs) if segs else np.zeros((0, 2, 3))


class RouteList(list):
    """Routes in file order, with the book's lookup conventions.

    The book's ``cXRouteParser`` *prepends* each route, so its list head -- the route ``Locate``
    uses -- is the **last** route in the file (:attr:`book_head`, T2.10). :meth:`find` picks one by
    name (the Tip in item 34): case-sensitive like ``strcmp``; an empty name never matches.
    """

    def find(self, name: str | None) -> Route | None:
        if not name:
            return None
        for r in self:
            if r.name == name:
                return r
        return None

    def get(self, name: str) -> Route:
        r = self.find(name)
        if r is None:
            names = ", ".join(repr(x.name) for x in self) or "none"
            raise KeyError(f"no route called {name!r} (routes: {names})")
        return r

    @property
    def book_head(self) -> Route | None:
        """The route the book's ``Locate`` would use: the last one read."""
        return self[-1] if self else None

    def book_order(self) -> list[Route]:
        """The book's linked-list order (``m_Route``, ``m_Next``, ...): file order reversed."""
        return list(reversed(self))

    def with_mapping(self, mapping: Mapping) -> "RouteList":
        return RouteList(r.with_mapping(mapping) for r in self)


def book_example_route(mapping: Mapping = "book") -> Route:
    """The route of the book's Fig 2.7 / item 39 (``MyRoute``), closed, in the XZ plane."""
    return Route(
        [
            StraightPath((-50, 0, 0), (-50, 0, 25)),
            BezierPath((-50, 0, 25), (0, 0, 50), (50, 0, 0), (25, 0, -50)),
            StraightPath((25, 0, -50), (-50, 0, 0)),
        ],
        name="MyRoute",
        mapping=mapping,
    )

