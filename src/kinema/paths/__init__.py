"""Time-based motion (chapter 2): matrix key frames, straight / Bezier paths, routes, facing the
direction of travel, the cinematic camera, and the book's ``Path`` / ``Route`` .X templates.

Distances along curves are true arc lengths by default (constant speed); ``mapping="book"``
gives the book's approximate length and linear distance mapping. See docs/differences.md.
"""

from .camera import CinematicCamera
from .keyframes import TIMEDANIM_KEYS, MatrixKeys, timedanim_keys
from .orientation import Facing, facing_matrix, forward_yaw, yaw_from_direction, yaws_along
from .route import POLICIES, Policy, Route, RouteList, book_example_route
from .segments import (
    CURVED,
    STRAIGHT,
    BezierPath,
    Mapping,
    PathSegment,
    StraightPath,
    bezier_book_length,
    bezier_point,
    bezier_tangent,
    book_loop_scalar,
    segment_from_record,
    straight_point,
)

__all__ = [
    "BezierPath",
    "CURVED",
    "CinematicCamera",
    "Facing",
    "Mapping",
    "MatrixKeys",
    "POLICIES",
    "PathSegment",
    "Policy",
    "Route",
    "RouteList",
    "STRAIGHT",
    "StraightPath",
    "TIMEDANIM_KEYS",
    "bezier_book_length",
    "bezier_point",
    "bezier_tangent",
    "book_example_route",
    "book_loop_scalar",
    "facing_matrix",
    "forward_yaw",
    "segment_from_record",
    "straight_point",
    "timedanim_keys",
    "yaw_from_direction",
    "yaws_along",
]
