"""Chapter 2 demos: TimedAnim, TimedMovement, Route and Cinematic (GL-free).

They use the CD's ``Chap02/Data`` (``robot.x``, ``ground.x``, ``route.x``) when the book data is
present and kinema's own geometry and routes otherwise. The robot faces its direction of travel
with the book's method: the movement since the previous update gives ``yaw = atan2(dx, dz)``
about +Y (the previous yaw is kept while it does not move sideways). The book's robot looks
along +X (its eye), so its model forward axis is +X.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..assets import ground as builtin_ground
from ..errors import InputError
from ..math import mat4
from ..paths import (
    TIMEDANIM_KEYS,
    BezierPath,
    CinematicCamera,
    PathSegment,
    Route,
    RouteList,
    StraightPath,
    facing_matrix,
    yaw_from_direction,
)
from ..scene import Camera, Drawable, FrameHierarchy, Material, Mesh, Scene, Snapshot
from . import Demo, book_file, register

__all__ = ["TimedAnimDemo", "TimedMovementDemo", "RouteDemo", "CinematicDemo", "builtin_robot", "builtin_routes"]

F64 = NDArray[np.float64]

#: The robot's model-space forward axis (robot.x: the eye sits at +X).
ROBOT_FORWARD = (1.0, 0.0, 0.0)
#: "Since the last update": the step used for the movement vector (one 60 Hz frame).
MOVE_DT = 1.0 / 60.0
BACKGROUND = (0.0, 0.0, 0.25)


# -- built-in content ---------------------------------------------------------------------------------
def _sphere(center, radius: float, nu: int = 16, nv: int = 10) -> tuple[F64, F64, list[list[int]]]:
    """A UV sphere: positions, normals and quads wound clockwise seen from outside (D3D front)."""
    c = np.asarray(center, float)
    th = np.linspace(0, math.pi, nv + 1)
    ph = np.linspace(0, 2 * math.pi, nu + 1)
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], axis=-1).reshape(-1, 3)
    p = c + radius * n
    quads = []
    for i in range(nv):
        for j in range(nu):
            a, b = i * (nu + 1) + j, i * (nu + 1) + j + 1
            quads.append([a, b, b + nu + 1, a + nu + 1])
    q = quads[len(quads) // 2]
    if np.dot(np.cross(p[q[1]] - p[q[0]], p[q[2]] - p[q[0]]), n[q[0]]) < 0:
        quads = [f[::-1] for f in quads]
    return p, n, quads


def builtin_robot() -> Scene:
    """A small robot like the book's: a metal orb (radius 7) with a red eye at +X and four pods at -X."""
    parts = [((0, 0, 0), 7.0, 0, 20, 12), ((5.2, 0, 0), 2.6, 1, 12, 8)]
    for y in (-4.2, 4.2):
        for z in (-4.6, 4.6):
            parts.append(((-4.0, y, z), 2.2, 2, 10, 6))
    pos, nrm, faces, mats = [], [], [], []
    base = 0
    for center, radius, mat, nu, nv in parts:
        p, n, quads = _sphere(center, radius, nu, nv)
        pos.append(p)
        nrm.append(n)
        faces += [[base + k for k in f] for f in quads]
        mats += [mat] * len(quads)
        base += len(p)
    materials = [
        Material("metal", (0.75, 0.78, 0.82, 1.0), 20.0, (0.4, 0.4, 0.4), (0, 0, 0)),
        Material("eye", (1.0, 0.15, 0.1, 1.0), 40.0, (0.6, 0.6, 0.6), (0.3, 0.0, 0.0)),
        Material("pod", (0.2, 0.35, 0.9, 1.0), 10.0, (0.2, 0.2, 0.2), (0, 0, 0)),
    ]
    mesh = Mesh(
        "Robot", np.concatenate(pos), np.full(len(faces), 4), np.concatenate(faces), np.array(mats), materials,
        frame=0, normals=np.concatenate(nrm),
    )
    frames = FrameHierarchy(["Robot"], np.array([-1]), mat4.identity()[None])
    return Scene(frames, [mesh], name="builtin-robot")


def _quarter(a, b, center) -> BezierPath:
    """A Bezier approximating the quarter circle from ``a`` to ``b`` around ``center`` (XZ plane)."""
    a, b, c = (np.asarray(v, float) for v in (a, b, center))
    k = 4.0 / 3.0 * math.tan(math.pi / 8)  # 0.5523: the classic circle fit
    # Tangent at a is perpendicular to (a - c), pointing toward b.
    ta = b - c
    tb = a - c
    return BezierPath(a, a + k * ta, b + k * tb, b)


def builtin_routes() -> RouteList:
    """kinema's own routes for the Route / Cinematic demos (used without the book data):
    ``Robot`` (a racetrack at y = 10: two straights, four curves), ``Camera`` (a circle of radius
    260 at y = 90) and ``Target`` (the Robot route)."""
    y = 10.0
    pts = dict(
        a=(-60, y, -120), b=(60, y, -120), c=(120, y, -60), d=(120, y, 60), e=(60, y, 120), f=(-60, y, 120), g=(-120, y, 60), h=(-120, y, -60)
    )
    robot: list[PathSegment] = [
        StraightPath(pts["a"], pts["b"]),
        _quarter(pts["b"], pts["c"], (60, y, -60)),
        StraightPath(pts["c"], pts["d"]),
        _quarter(pts["d"], pts["e"], (60, y, 60)),
        StraightPath(pts["e"], pts["f"]),
        _quarter(pts["f"], pts["g"], (-60, y, 60)),
        StraightPath(pts["g"], pts["h"]),
        _quarter(pts["h"], pts["a"], (-60, y, -60)),
    ]
    R, cy = 260.0, 90.0
    ring = [(0, cy, -R), (R, cy, 0), (0, cy, R), (-R, cy, 0)]
    camera = [_quarter(ring[i], ring[(i + 1) % 4], (0, cy, 0)) for i in range(4)]
    return RouteList([Route(robot, "Robot"), Route(camera, "Camera"), Route(robot, "Target")])


# -- loading ------------------------------------------------------------------------------------------
class _Stage:
    """Robot and ground (book files or built-in) plus how to draw them."""

    def __init__(self, data_dir: Path | None, ground_size: float = 400.0) -> None:
        self.notes: list[str] = []
        self.robot = self._load(data_dir, "robot.x")
        self.ground = self._load(data_dir, "ground.x")
        self.book_robot = self.robot is not None
        if self.robot is None:
            self.robot = builtin_robot()
        if self.ground is None:
            self.ground = builtin_ground(size=ground_size, tiles=16)
        self._robot_rest = [self.robot.mesh_world(m) for m in self.robot.meshes]
        self._ground_rest = [self.ground.mesh_world(m) for m in self.ground.meshes]

    def _load(self, data_dir: Path | None, name: str) -> Scene | None:
        path = book_file(data_dir, 2, name)
        if path is None:
            return None
        from ..scene.loading import load

        try:
            return load(path)
        except InputError as e:
            self.notes.append(f"{name}: {e}")
            return None

    @property
    def source(self) -> str:
        if self.book_robot:
            return "book data (Chap02)"
        return "built-in assets" + (f" ({'; '.join(self.notes)})" if self.notes else "")

    def robot_drawables(self, world: F64) -> list[Drawable]:
        return [Drawable(m, rest @ world) for m, rest in zip(self.robot.meshes, self._robot_rest)]

    def ground_drawables(self) -> list[Drawable]:
        return [Drawable(m, rest) for m, rest in zip(self.ground.meshes, self._ground_rest)]


def _load_routes(data_dir: Path | None, notes: list[str]) -> tuple[RouteList, bool]:
    path = book_file(data_dir, 2, "route.x")
    if path is not None:
        try:
            from ..paths.xroute import read_routes

            routes = read_routes(path)
            if routes.find("Robot") is not None:
                return routes, True
            notes.append("route.x has no route called Robot")
        except (InputError, ImportError) as e:
            notes.append(f"route.x: {e}")
    return builtin_routes(), False


class _Heading:
    """The book's facing rule for a position function of time: the movement over the last
    update (``MOVE_DT``) gives the yaw; still or vertical moves keep the last yaw."""

    def __init__(self, position: Callable[[float], F64], yaw: float = 0.0) -> None:
        self.position = position
        self.yaw = yaw

    def __call__(self, t: float) -> float:
        move = self.position(t) - self.position(t - MOVE_DT)
        if np.all(np.isfinite(move)):
            self.yaw = float(yaw_from_direction(move, self.yaw))
        return self.yaw


# -- demos ------------------------------------------------------------------------------------------------
@register
class TimedAnimDemo(Demo):
    """The robot driven by the book's four matrix keys (Fig 2.1), looping every 1.2 s."""

    name = "timedanim"
    title = "TimedAnim: matrix key frames over time"
    chapter = 2
    description = "The robot rotates and moves by interpolating 4 matrix keys (400 ms apart) element-wise, looping."
    duration = 4.8
    keys = {"r": "toggle rigid interpolation (decompose + slerp) / the book's element-wise lerp"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.stage = _Stage(self.data_dir)
        self.source = self.stage.source
        self.anim_keys = TIMEDANIM_KEYS
        self.rigid = False
        # The key translations span (0..50, 0..25); look at them from -Z.
        self.camera = Camera(eye=np.array([25.0, 12.5, -130.0]), target=np.array([25.0, 12.5, 0.0]))

    def on_key(self, key: str) -> None:
        if key == "r":
            self.rigid = not self.rigid

    def world(self, t: float) -> F64:
        return self.anim_keys.at(t * 1000.0, rigid=self.rigid, loop=True)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        w = self.world(t)
        return {"robot": w, "det": np.array(np.linalg.det(w[:3, :3])), "rigid": np.array(self.rigid)}

    def snapshot(self, t: float) -> Snapshot:
        w = self.world(t)
        k, k2, s = self.anim_keys.lookup(t * 1000.0, loop=True)
        keys = self.anim_keys.matrices[:, 3, :3]
        lines = np.stack([keys[:-1], keys[1:]], axis=1)
        text = (
            f"{self.title}\nt = {t * 1000.0 % self.anim_keys.duration_ms:6.1f} ms  keys {int(k)}->{int(k2)}  s = {float(s):.3f}  "
            f"{'rigid (slerp)' if self.rigid else 'element-wise lerp (book)'}  det = {np.linalg.det(w[:3, :3]):.4f}   [r] toggle"
        )
        return Snapshot(self.stage.robot_drawables(w), self.camera, BACKGROUND, guides=lines, text=text)


@register
class TimedMovementDemo(Demo):
    """Robots travelling up and down straight and curved paths, each facing its way."""

    name = "timedmovement"
    title = "TimedMovement: straight and curved paths over time"
    chapter = 2
    description = "Three robots move back and forth along straight and Bezier paths at a set speed, facing their direction of travel."
    duration = 8.0
    keys = {"m": "toggle arc-length (constant speed) / the book's linear distance mapping", "l": "toggle there-and-back / the book's 1-second wrap loop"}

    SPEED = 60.0  # units per second

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.stage = _Stage(self.data_dir)
        self.source = self.stage.source
        y = 10.0
        self.paths: list[PathSegment] = [
            StraightPath((-120, y, -100), (-120, y, 100)),
            BezierPath((-50, y, -100), (50, y, -60), (-50, y, 60), (50, y, 100)),
            BezierPath((80, y, -100), (200, y, 0), (160, y, 100), (80, y, 100)),
        ]
        self.mapping = "arc"
        self.bounce = True
        self.headings = [_Heading(lambda t, i=i: self.position(i, t), yaw=0.0) for i in range(len(self.paths))]
        self.camera = Camera(eye=np.array([0.0, 230.0, -260.0]), target=np.array([0.0, 0.0, 0.0]))

    def on_key(self, key: str) -> None:
        if key == "m":
            self.mapping = "book" if self.mapping == "arc" else "arc"
        elif key == "l":
            self.bounce = not self.bounce

    def position(self, i: int, t: float) -> F64:
        p = self.paths[i]
        if not self.bounce:  # the book's loop (items 26, 30): s = (ms mod (P+1)) / P, P = the path's time at SPEED
            period_ms = max(1.0, round(p.length(self.mapping) / self.SPEED * 1000.0))
            s = np.mod(t * 1000.0, period_ms + 1) / period_ms
            return p.point_at(s * p.length(self.mapping), self.mapping)
        length = p.length(self.mapping)
        d = np.mod(t * self.SPEED, 2 * length)
        d = np.where(d > length, 2 * length - d, d)  # there and back
        return p.point_at(d, self.mapping)

    def worlds(self, t: float) -> F64:
        return np.stack([facing_matrix(self.position(i, t), self.headings[i](t), ROBOT_FORWARD) for i in range(len(self.paths))])

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"robots": self.worlds(t)}

    def snapshot(self, t: float) -> Snapshot:
        drawables = self.stage.ground_drawables()
        for w in self.worlds(t):
            drawables += self.stage.robot_drawables(w)
        lines = np.concatenate([Route([p]).polyline(48) for p in self.paths])
        text = (
            f"{self.title}\n{'arc length: constant speed' if self.mapping == 'arc' else 'book: s = distance / approximate length'}, "
            f"{'there and back' if self.bounce else 'book 1 s wrap'}   [m] [l]"
        )
        return Snapshot(drawables, self.camera, BACKGROUND, guides=lines, text=text)


class _RouteScene(Demo):
    """Shared by Route and Cinematic: the robot going round the ``Robot`` route."""

    LAP = 12.0  # seconds per lap of the robot route

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.stage = _Stage(self.data_dir)
        notes = self.stage.notes
        self.routes, book_routes = _load_routes(self.data_dir, notes)
        self.source = self.stage.source + (", route.x" if book_routes else ", built-in routes")
        self.robot_route = self.routes.get("Robot")
        self.mapping = "arc"
        self._set_speed()
        self.heading = _Heading(self.robot_position, yaw=float(self.robot_route.yaw(0.0)))

    def _set_speed(self) -> None:
        self.robot_route = self.robot_route.with_mapping(self.mapping)
        self.speed = self.robot_route.total_length / self.LAP

    def on_key(self, key: str) -> None:
        if key == "m":
            self.mapping = "book" if self.mapping == "arc" else "arc"
            self._set_speed()

    def robot_position(self, t: float) -> F64:
        return self.robot_route.position_at_time(t, self.speed, "wrap")

    def robot_world(self, t: float) -> F64:
        return facing_matrix(self.robot_position(t), self.heading(t), ROBOT_FORWARD)

    def _hud(self) -> str:
        return f"{self.title}\n{self.robot_route!r}, {self.speed:.1f} units/s ({self.source})   [m] arc/book mapping"


@register
class RouteDemo(_RouteScene):
    """One robot going round a route of straight and curved paths (route.x's ``Robot``)."""

    name = "route"
    title = "Route: a robot following straight and curved paths"
    chapter = 2
    description = "The robot moves around route.x's Robot route at a constant time-based speed, facing its direction of travel."
    duration = 12.0
    keys = {"m": "toggle arc-length (constant speed) / the book's linear distance mapping"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.camera = Camera(eye=np.array([0.0, 260.0, -330.0]), target=np.array([0.0, -20.0, 0.0]))

    def poses(self, t: float) -> dict[str, np.ndarray]:
        w = self.robot_world(t)
        return {"robot": w, "position": w[3, :3].copy()}

    def snapshot(self, t: float) -> Snapshot:
        drawables = self.stage.ground_drawables() + self.stage.robot_drawables(self.robot_world(t))
        return Snapshot(drawables, self.camera, BACKGROUND, guides=self.robot_route.polyline(48), text=self._hud())


@register
class CinematicDemo(_RouteScene):
    """The Route scene seen through a camera whose eye and target follow routes."""

    name = "cinematic"
    title = "Cinematic: a camera on routes"
    chapter = 2
    description = "The Route demo seen through a moving camera: route.x's Camera route gives the eye, its Target route the look-at point."
    duration = 12.0
    keys = {"m": "toggle arc-length (constant speed) / the book's linear distance mapping"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self._make_camera()

    def _make_camera(self) -> None:
        eye = self.routes.find("Camera")
        target = self.routes.find("Target") or self.robot_route
        if eye is None:  # a route.x without a camera route: circle the scene
            eye = builtin_routes().get("Camera")
        self.cinematic = CinematicCamera.with_period(eye.with_mapping(self.mapping), target.with_mapping(self.mapping), self.LAP)

    def on_key(self, key: str) -> None:
        super().on_key(key)
        if key == "m":
            self._make_camera()

    def poses(self, t: float) -> dict[str, np.ndarray]:
        cam = self.cinematic.camera(t)
        return {"robot": self.robot_world(t), "eye": cam.eye, "target": cam.target, "view": cam.view()}

    def snapshot(self, t: float) -> Snapshot:
        drawables = self.stage.ground_drawables() + self.stage.robot_drawables(self.robot_world(t))
        return Snapshot(drawables, self.cinematic.camera(t), BACKGROUND, text=self._hud())
