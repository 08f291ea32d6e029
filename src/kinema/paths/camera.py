"""The in-game cinematic camera (ch01-03 §2 item 41): eye and target each follow a route over time.

Each frame the eye position and the look-at target are found on their routes from the elapsed
time and a speed (units per second), and the view is ``LookAt(eye, target, up)``. The book gives
no up vector, speeds or timing (§6 item 5): kinema uses +Y, and :meth:`CinematicCamera.with_period`
sets both speeds so the two routes take the same time per lap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import Camera
from .route import Policy, Route

__all__ = ["CinematicCamera"]

F64 = NDArray[np.float64]


@dataclass
class CinematicCamera:
    """A camera whose eye and target travel along two routes.

    ``eye_speed``/``target_speed`` are in route units per second; ``start`` shifts both clocks
    (seconds); ``policy`` is the routes' out-of-range policy ("wrap" loops the sequence).
    """

    eye_route: Route
    target_route: Route
    eye_speed: float
    target_speed: float
    up: F64 = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    policy: Policy = "wrap"
    start: float = 0.0
    fov_y: float = math.pi / 4
    near: float = 1.0
    far: float = 10000.0

    def __post_init__(self) -> None:
        self.up = np.asarray(self.up, dtype=np.float64)
        self._last_forward = np.array([0.0, 0.0, 1.0])

    @classmethod
    def with_period(cls, eye_route: Route, target_route: Route, period: float, **kw) -> "CinematicCamera":
        """Both routes travelled once every ``period`` seconds."""
        if not period > 0:
            raise ValueError(f"CinematicCamera.with_period: period must be > 0, got {period}")
        return cls(eye_route, target_route, eye_route.total_length / period, target_route.total_length / period, **kw)

    def eye(self, t: ArrayLike) -> F64:
        """Eye position(s) at ``t`` seconds."""
        return self.eye_route.position_at_time(np.asarray(t, float) - self.start, self.eye_speed, self.policy)

    def target(self, t: ArrayLike) -> F64:
        """Look-at point(s) at ``t`` seconds."""
        return self.target_route.position_at_time(np.asarray(t, float) - self.start, self.target_speed, self.policy)

    def camera(self, t: float) -> Camera:
        """A :class:`kinema.scene.Camera` for time ``t`` (what a :class:`~kinema.scene.Snapshot` takes).

        If the eye reaches the target or looks straight along ``up`` (no valid look-at), the last
        good viewing direction is kept so the view never breaks.
        """
        eye, target = self.eye(t), self.target(t)
        forward = target - eye
        n = float(np.linalg.norm(forward))
        ok = n > 1e-9 and float(np.linalg.norm(np.cross(self.up, forward / n if n else forward))) > 1e-6
        if ok and np.all(np.isfinite(forward)):
            self._last_forward = forward / n
        else:
            target = eye + self._last_forward
        return Camera(eye=eye, target=target, up=self.up.copy(), fov_y=self.fov_y, near=self.near, far=self.far)

    def view(self, t: float) -> F64:
        """The LH look-at view matrix at ``t``."""
        return self.camera(t).view()
