"""Straight and cubic Bezier path segments: position at a scalar, tangent, lengths, travel by distance.

A segment is parameterised by ``s`` in [0, 1] (the book's "scalar"). Two ways map a travelled
distance ``d`` to ``s``:

* ``"arc"`` (kinema's default): arc-length reparametrisation, so equal distances are equal
  lengths *along the curve* and an object moving at a constant speed really does (the true
  arc length comes from Gauss-Legendre quadrature, the inverse from safeguarded Newton steps);
* ``"book"``: the book's ``s = d / length`` with the book's approximate Bezier length
  (ch01-03 §2 items 25, 28, 29): speed along a curve varies and ``d = length`` gives exactly the end.

For straight segments both mappings are the same ``s = d / |end - start|`` (no clamp: the book
extrapolates past the end). For Bezier segments the arc mapping clamps ``s`` to [0, 1].
All functions are vectorised over leading axes of ``s`` / ``d``.
"""

from __future__ import annotations

from functools import cached_property
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "STRAIGHT",
    "CURVED",
    "Mapping",
    "PathSegment",
    "StraightPath",
    "BezierPath",
    "straight_point",
    "bezier_point",
    "bezier_tangent",
    "bezier_book_length",
    "book_loop_scalar",
    "segment_from_record",
]

F64 = NDArray[np.float64]

#: The book's path types (``PATH_STRAIGHT``, ``PATH_CURVED``), as stored in the .X ``Path`` template.
STRAIGHT = 0
CURVED = 1

Mapping = Literal["arc", "book"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_ARC_INTERVALS = 32
_NEWTON_STEPS = 12


def _vec3(x: ArrayLike, what: str) -> F64:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{what}: expected 3 components, got {a.shape[0]}")
    return a


def straight_point(start: ArrayLike, end: ArrayLike, s: ArrayLike) -> F64:
    """The book's straight path point: ``(end - start)·s + start`` (item 24)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    s = np.asarray(s, float)[..., None]
    return (end - start) * s + start


def bezier_point(p0: ArrayLike, p1: ArrayLike, p2: ArrayLike, p3: ArrayLike, s: ArrayLike) -> F64:
    """The book's ``CubicBezierCurve``: ``P0(1-s)³ + 3P1 s(1-s)² + 3P2 s²(1-s) + P3 s³`` (item 27)."""
    p0, p1, p2, p3 = (np.asarray(p, float) for p in (p0, p1, p2, p3))
    s = np.asarray(s, float)[..., None]
    u = 1.0 - s
    return p0 * (u * u * u) + p1 * (3.0 * s * u * u) + p2 * (3.0 * s * s * u) + p3 * (s * s * s)


def bezier_tangent(p0: ArrayLike, p1: ArrayLike, p2: ArrayLike, p3: ArrayLike, s: ArrayLike) -> F64:
    """``dC/ds = 3[(P1-P0)(1-s)² + 2(P2-P1)s(1-s) + (P3-P2)s²]``."""
    p0, p1, p2, p3 = (np.asarray(p, float) for p in (p0, p1, p2, p3))
    s = np.asarray(s, float)[..., None]
    u = 1.0 - s
    return 3.0 * ((p1 - p0) * (u * u) + (p2 - p1) * (2.0 * s * u) + (p3 - p2) * (s * s))


def bezier_book_length(p0: ArrayLike, p1: ArrayLike, p2: ArrayLike, p3: ArrayLike) -> float:
    """The book's approximation (item 28): mean of the control-polygon length and the chord."""
    p0, p1, p2, p3 = (np.asarray(p, float) for p in (p0, p1, p2, p3))
    n = np.linalg.norm
    return float(0.5 * (n(p1 - p0) + n(p2 - p1) + n(p3 - p2)) + 0.5 * n(p3 - p0))


def book_loop_scalar(now_ms: ArrayLike, period_ms: int = 1000) -> F64:
    """The book's looping scalar ``(now mod (period+1)) / period`` (items 26, 30).

    It reaches exactly 1.0, so one loop lasts ``period + 1`` ms: 500 → 0.5, 1000 → 1.0, 1001 → 0.0.
    """
    now = np.asarray(now_ms, dtype=np.float64)
    return np.mod(now, period_ms + 1) / float(period_ms)


class PathSegment:
    """Common interface of :class:`StraightPath` and :class:`BezierPath`.

    ``controls`` is ``(4, 3)`` in the .X template order Start, Point1, Point2, End (for straight
    paths the two middle points are unused but kept, so a file round-trips unchanged).
    """

    type: ClassVar[int]
    controls: F64

    @property
    def start(self) -> F64:
        return self.controls[0]

    @property
    def point1(self) -> F64:
        return self.controls[1]

    @property
    def point2(self) -> F64:
        return self.controls[2]

    @property
    def end(self) -> F64:
        return self.controls[3]

    def point(self, s: ArrayLike) -> F64:
        """Position at scalar ``s`` (``(...,)`` → ``(..., 3)``)."""
        raise NotImplementedError

    def tangent(self, s: ArrayLike) -> F64:
        """Derivative ``dP/ds`` at ``s`` (not normalised)."""
        raise NotImplementedError

    @property
    def book_length(self) -> float:
        """The length the book uses (exact for straight paths, item 28 for curves)."""
        raise NotImplementedError

    @property
    def arc_length(self) -> float:
        """The true length along the path."""
        raise NotImplementedError

    def length(self, mapping: Mapping = "arc") -> float:
        return self.arc_length if mapping == "arc" else self.book_length

    def scalar_at(self, distance: ArrayLike, mapping: Mapping = "arc") -> F64:
        """The scalar ``s`` reached after travelling ``distance`` from the start."""
        raise NotImplementedError

    def point_at(self, distance: ArrayLike, mapping: Mapping = "arc") -> F64:
        """Position after travelling ``distance`` from the start (book: item 25 / 29)."""
        return self.point(self.scalar_at(distance, mapping))

    def direction(self, s: ArrayLike) -> F64:
        """Unit direction of travel at ``s``; where the tangent vanishes (a control point on an end
        point) the direction of a short chord around ``s``; zero for a degenerate (point) path."""
        s = np.asarray(s, dtype=np.float64)
        t = self.tangent(s)
        n = np.linalg.norm(t, axis=-1, keepdims=True)
        scale = max(float(np.abs(self.controls).max()), 1.0)
        bad = (n < 1e-9 * scale)[..., 0]
        if np.any(bad):
            h = 1e-4
            chord = self.point(np.minimum(s + h, 1.0)) - self.point(np.maximum(s - h, 0.0))
            t = np.where(bad[..., None], chord, t)
            n = np.linalg.norm(t, axis=-1, keepdims=True)
        return np.divide(t, n, out=np.zeros_like(t), where=n > 1e-12 * scale)

    def record(self) -> tuple[int, F64]:
        """``(type, controls)``: what the .X ``Path`` template stores."""
        return self.type, self.controls.copy()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PathSegment):
            return NotImplemented
        return self.type == other.type and bool(np.array_equal(self.controls, other.controls))

    def __hash__(self) -> int:
        return hash((self.type, self.controls.tobytes()))

    def __repr__(self) -> str:
        c = np.round(self.controls, 6).tolist()
        return f"{type(self).__name__}(start={c[0]}, point1={c[1]}, point2={c[2]}, end={c[3]})"


class StraightPath(PathSegment):
    """A straight segment from ``start`` to ``end`` (``PATH_STRAIGHT``)."""

    type = STRAIGHT

    def __init__(self, start: ArrayLike, end: ArrayLike, point1: ArrayLike = (0.0, 0.0, 0.0), point2: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        self.controls = np.stack([_vec3(start, "start"), _vec3(point1, "point1"), _vec3(point2, "point2"), _vec3(end, "end")])
        self.controls.flags.writeable = False

    def point(self, s: ArrayLike) -> F64:
        return straight_point(self.start, self.end, s)

    def tangent(self, s: ArrayLike) -> F64:
        s = np.asarray(s, dtype=np.float64)
        return np.broadcast_to(self.end - self.start, s.shape + (3,)).copy()

    @cached_property
    def book_length(self) -> float:  # type: ignore[override]
        return float(np.linalg.norm(self.end - self.start))

    @property
    def arc_length(self) -> float:
        return self.book_length

    def scalar_at(self, distance: ArrayLike, mapping: Mapping = "arc") -> F64:
        d = np.asarray(distance, dtype=np.float64)
        length = self.book_length
        if length == 0.0:
            return np.zeros_like(d)
        return d / length


class BezierPath(PathSegment):
    """A cubic Bezier segment ``start, point1, point2, end`` (``PATH_CURVED``)."""

    type = CURVED

    def __init__(self, start: ArrayLike, point1: ArrayLike, point2: ArrayLike, end: ArrayLike) -> None:
        self.controls = np.stack([_vec3(start, "start"), _vec3(point1, "point1"), _vec3(point2, "point2"), _vec3(end, "end")])
        self.controls.flags.writeable = False

    def point(self, s: ArrayLike) -> F64:
        return bezier_point(*self.controls, s)

    def tangent(self, s: ArrayLike) -> F64:
        return bezier_tangent(*self.controls, s)

    def speed(self, s: ArrayLike) -> F64:
        """``|dC/ds|``."""
        return np.linalg.norm(self.tangent(s), axis=-1)

    @cached_property
    def book_length(self) -> float:  # type: ignore[override]
        return bezier_book_length(*self.controls)

    def _integral(self, a: F64, b: F64) -> F64:
        """∫ₐᵇ |C'(s)| ds by 8-point Gauss-Legendre, vectorised over ``a``/``b``."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        half = (b - a)[..., None] * 0.5
        nodes = (a + b)[..., None] * 0.5 + half * _GL_X
        return np.sum(self.speed(nodes) * _GL_W, axis=-1) * half[..., 0]

    @cached_property
    def _table(self) -> tuple[F64, F64]:
        """Knots ``s_i`` (uniform) and cumulative arc length at each knot."""
        knots = np.linspace(0.0, 1.0, _ARC_INTERVALS + 1)
        pieces = self._integral(knots[:-1], knots[1:])
        return knots, np.concatenate([[0.0], np.cumsum(pieces)])

    @property
    def arc_length(self) -> float:
        return float(self._table[1][-1])

    def arc_length_at(self, s: ArrayLike) -> F64:
        """Arc length from the start to scalar ``s`` (``s`` clipped to [0, 1])."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
        knots, cum = self._table
        i = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, _ARC_INTERVALS - 1)
        return cum[i] + self._integral(knots[i], s)

    def scalar_at(self, distance: ArrayLike, mapping: Mapping = "arc") -> F64:
        d = np.asarray(distance, dtype=np.float64)
        if mapping == "book":
            length = self.book_length
            return np.zeros_like(d) if length == 0.0 else d / length
        if mapping != "arc":
            raise ValueError(f"unknown distance mapping {mapping!r} (expected 'arc' or 'book')")
        knots, cum = self._table
        total = cum[-1]
        if total == 0.0:
            return np.zeros_like(d)
        d = np.clip(d, 0.0, total)
        i = np.clip(np.searchsorted(cum, d, side="right") - 1, 0, _ARC_INTERVALS - 1)
        lo, hi = knots[i].copy(), knots[i + 1].copy()
        a = knots[i]
        r = d - cum[i]
        width = cum[i + 1] - cum[i]
        s = lo + (hi - lo) * np.divide(r, width, out=np.zeros_like(r), where=width > 0)
        for _ in range(_NEWTON_STEPS):
            f = self._integral(a, s) - r
            lo = np.where(f <= 0, s, lo)
            hi = np.where(f > 0, s, hi)
            v = self.speed(s)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = s - f / v
            ok = (v > 0) & (step >= lo) & (step <= hi)
            s = np.where(ok, step, 0.5 * (lo + hi))
        s = np.where(r <= 0.0, knots[i], s)  # exact at knots (Newton cannot start where the speed is 0)
        return np.where(d >= total, 1.0, s)


def segment_from_record(kind: int, controls: ArrayLike) -> PathSegment:
    """Build a segment from the .X ``Path`` data: ``kind`` 0/1 and 4 points Start, P1, P2, End."""
    c = np.asarray(controls, dtype=np.float64).reshape(4, 3)
    if int(kind) == STRAIGHT:
        return StraightPath(c[0], c[3], c[1], c[2])
    if int(kind) == CURVED:
        return BezierPath(c[0], c[1], c[2], c[3])
    raise InputError(f"unknown path type {kind} (the book knows 0 = straight, 1 = curved)")
