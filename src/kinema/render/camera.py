"""Camera controllers (GL-free): automatic framing, orbit/pan/zoom, ``--camera`` arguments.

Every controller produces a :class:`kinema.scene.Camera` (D3DX left-handed look-at plus
perspective FOV). Yaw 0 and pitch 0 look along +Z, D3D's default view direction; positive yaw
turns the eye toward +X, positive pitch raises it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..scene import Camera

__all__ = ["auto_camera", "OrbitCamera", "parse_camera", "DEFAULT_YAW", "DEFAULT_PITCH"]

F64 = NDArray[np.float64]

#: The automatic camera's direction: in front of the model (-Z side), a little toward +X and above.
DEFAULT_YAW = math.radians(28.0)
DEFAULT_PITCH = math.radians(18.0)


def auto_camera(lo: ArrayLike, hi: ArrayLike, aspect: float = 4 / 3, *, yaw: float = DEFAULT_YAW,
                pitch: float = DEFAULT_PITCH, fov_y: float = math.pi / 4, margin: float = 1.05) -> Camera:
    """A camera that sees the whole box ``lo..hi`` from direction (yaw, pitch)."""
    return OrbitCamera.framing(lo, hi, aspect, yaw=yaw, pitch=pitch, fov_y=fov_y, margin=margin).camera()


@dataclass
class OrbitCamera:
    """An eye orbiting ``target`` at ``distance``; the window drives it with the mouse."""

    target: F64 = field(default_factory=lambda: np.zeros(3))
    distance: float = 10.0
    yaw: float = DEFAULT_YAW
    pitch: float = DEFAULT_PITCH
    fov_y: float = math.pi / 4
    radius: float = 1.0  # size of what is looked at: sets the near and far planes

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64).copy()

    @classmethod
    def framing(cls, lo: ArrayLike, hi: ArrayLike, aspect: float = 4 / 3, *, yaw: float = DEFAULT_YAW,
                pitch: float = DEFAULT_PITCH, fov_y: float = math.pi / 4, margin: float = 1.05) -> "OrbitCamera":
        """Distance chosen so the bounding sphere of ``lo..hi`` fits the narrower field of view."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        center = (lo + hi) / 2
        radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
        half = min(fov_y, 2 * math.atan(math.tan(fov_y / 2) * aspect)) / 2
        dist = radius * margin / math.sin(half)
        return cls(center, dist, yaw, pitch, fov_y, radius)

    @property
    def direction(self) -> F64:
        """Unit vector from the target to the eye."""
        cp = math.cos(self.pitch)
        return np.array([cp * math.sin(self.yaw), math.sin(self.pitch), -cp * math.cos(self.yaw)])

    @property
    def eye(self) -> F64:
        return self.target + self.direction * self.distance

    def camera(self) -> Camera:
        near = max(self.distance - 2.5 * self.radius, self.distance * 1e-3, 1e-4)
        far = self.distance + 4.0 * self.radius
        return Camera(eye=self.eye, target=self.target.copy(), fov_y=self.fov_y, near=near, far=far)

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn around the target (radians); pitch stays short of the poles."""
        self.yaw = (self.yaw + d_yaw) % (2 * math.pi)
        self.pitch = float(np.clip(self.pitch + d_pitch, -1.5, 1.5))

    def pan(self, dx: float, dy: float) -> None:
        """Move the target right/up in the view plane by fractions of the view height."""
        f = -self.direction  # eye -> target
        right = np.cross((0.0, 1.0, 0.0), f)
        n = np.linalg.norm(right)
        right = right / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
        up = np.cross(f, right)
        scale = 2 * self.distance * math.tan(self.fov_y / 2)
        self.target = self.target + right * dx * scale + up * dy * scale

    def zoom(self, factor: float) -> None:
        """Multiply the distance (factor < 1 moves closer)."""
        self.distance = float(np.clip(self.distance * factor, self.radius * 1e-3, self.radius * 1e4))


def _vec(text: str, n: int, what: str) -> F64:
    try:
        v = np.array([float(x) for x in text.split(",")])
    except ValueError:
        v = np.zeros(0)
    if v.shape != (n,):
        raise InputError(f"bad camera {what} {text!r}", expected=f"{n} comma-separated numbers")
    return v


def parse_camera(text: str | None, lo: ArrayLike, hi: ArrayLike, aspect: float) -> Camera:
    """A camera from a ``--camera`` value.

    ``auto`` frames the bounds; otherwise ``key=value`` items separated by ``;`` or spaces:
    ``eye=X,Y,Z``, ``target=X,Y,Z`` (default: the bounds' centre), ``up=X,Y,Z``, ``fov=DEG``,
    ``near=N``, ``far=F``, or ``orbit=YAW,PITCH[,DIST]`` (degrees; distance auto-framed if left out).
    """
    if text is None or text.strip().lower() in ("", "auto"):
        return auto_camera(lo, hi, aspect)
    items: dict[str, str] = {}
    for part in text.replace(";", " ").split():
        if "=" not in part:
            raise InputError(f"bad --camera item {part!r}", expected="'auto' or key=value items (eye=, target=, up=, fov=, near=, far=, orbit=)")
        k, v = part.split("=", 1)
        items[k.strip().lower()] = v.strip()
    known = {"eye", "target", "up", "fov", "near", "far", "orbit"}
    unknown = set(items) - known
    if unknown:
        raise InputError(f"unknown --camera key {sorted(unknown)[0]!r}", expected="one of " + ", ".join(sorted(known)))
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)

    def num(key: str, default: float) -> float:
        if key not in items:
            return default
        try:
            return float(items[key])
        except ValueError:
            raise InputError(f"bad camera {key} {items[key]!r}", expected="a number") from None

    fov = math.radians(num("fov", 45.0))
    if not 0.01 < fov < math.pi - 0.01:
        raise InputError(f"bad camera fov {items.get('fov')!r}", expected="degrees between 1 and 179")
    if "orbit" in items:
        parts = items["orbit"].split(",")
        if len(parts) not in (2, 3):
            raise InputError(f"bad camera orbit {items['orbit']!r}", expected="YAW,PITCH or YAW,PITCH,DISTANCE in degrees")
        v = _vec(items["orbit"], len(parts), "orbit")
        orb = OrbitCamera.framing(lo, hi, aspect, yaw=math.radians(v[0]), pitch=math.radians(v[1]), fov_y=fov)
        if "target" in items:
            orb.target = _vec(items["target"], 3, "target")
        if len(v) == 3:
            if v[2] <= 0:
                raise InputError(f"bad camera orbit distance {v[2]}", expected="a positive distance")
            orb.distance = float(v[2])
        cam = orb.camera()
    else:
        target = _vec(items["target"], 3, "target") if "target" in items else (lo + hi) / 2
        if "eye" not in items:
            raise InputError("--camera needs eye=X,Y,Z (or 'auto', or orbit=YAW,PITCH)")
        eye = _vec(items["eye"], 3, "eye")
        if np.allclose(eye, target):
            raise InputError("camera eye and target are the same point")
        radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
        dist = float(np.linalg.norm(eye - target))
        cam = Camera(eye=eye, target=target, fov_y=fov, near=max(dist - 3 * radius, dist * 1e-3), far=dist + 4 * radius)
    if "up" in items:
        cam.up = _vec(items["up"], 3, "up")
    d = cam.target - cam.eye
    if np.linalg.norm(np.cross(cam.up, d)) < 1e-9 * max(np.linalg.norm(d), 1e-300) * max(np.linalg.norm(cam.up), 1e-300):
        raise InputError("the camera looks along its up vector", expected="another eye, or up=X,Y,Z across the view")
    cam.near = num("near", cam.near)
    cam.far = num("far", cam.far)
    if not 0 < cam.near < cam.far:
        raise InputError(f"bad camera near/far {cam.near:g}/{cam.far:g}", expected="0 < near < far")
    return cam
