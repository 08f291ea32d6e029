"""The default demo: the built-in character walking a circle around the textured crate.

GL-free like every demo: it builds a :class:`~kinema.scene.Snapshot` per moment. The character
(``kinema.assets.character()``) plays its ``walk`` set while its root moves along a circle
centred on the crate, facing where it goes; ground and crate are static. Posing comes from
``kinema.anim`` (the rest pose slides around the circle when that package is not installed).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..assets import crate, ground
from ..assets.character import character
from ..math import mat4
from ..scene import Camera, Drawable, Material, Mesh, Scene, Snapshot
from . import Demo, register

__all__ = ["Walk"]

CRATE_AT = np.array([1.2, 0.0, 0.6])


def _animator(scene: Scene) -> Any | None:
    try:
        from ..anim import SceneAnimator  # type: ignore[attr-defined]
    except ImportError:
        return None
    return SceneAnimator(scene)


def _blob_shadow(radius: float = 0.38, sides: int = 24) -> Mesh:
    """A dark, half-transparent disc just above the ground (drawn blended, after opaque meshes)."""
    a = -np.arange(sides) * (2 * math.pi / sides)  # clockwise seen from above: front face up
    ring = np.stack([radius * np.cos(a), np.full(sides, 0.004), radius * 0.8 * np.sin(a)], axis=1)
    mat = Material("Shadow", (0.05, 0.07, 0.05, 0.45))
    return Mesh("Shadow", ring, [sides], np.arange(sides), None, [mat], normals=np.tile([0.0, 1.0, 0.0], (sides, 1)))


@register
class Walk(Demo):
    name = "walk"
    title = "kinema: walking around the crate"
    chapter = 0
    description = "The built-in skinned character walks a circle around a textured crate on a checkered ground."
    radius = 1.8        # metres from the crate's centre
    speed = 1.6         # metres per second: the walk cycle's mean stance-foot speed (no sliding on average)
    duration = 2 * math.pi * 1.8 / 1.6  # one lap
    keys = {"r": "reverse direction", "f": "follow / fixed camera"}
    specular = True  # the built-in materials have real highlights (power 5-40)

    def __init__(self, data_dir=None) -> None:
        super().__init__(data_dir)
        self.character = character()
        self.props = Scene.merged([ground(size=40.0, tiles=32), crate(position=tuple(CRATE_AT))])
        self.animator = _animator(self.character)
        self.source = "built-in assets" + ("" if self.animator is not None else " (rest pose: kinema.anim not installed)")
        self.skinning = "gpu"
        self.direction = 1.0
        self.follow = False
        self._t0, self._a0, self._now = 0.0, 0.0, 0.0  # angle a0 at time t0, then a0 + dir*w*(t - t0)
        self._prop_drawables = [Drawable(m, world=self.props.mesh_world(m)) for m in self.props.meshes]
        self._shadow = _blob_shadow()
        self._bones = {i: np.array([self.character.frames.find(n) for n in m.skin.bone_names])
                       for i, m in enumerate(self.character.meshes) if m.skin is not None}
        self._last: dict[str, np.ndarray] = {}

    # -- motion -----------------------------------------------------------------------------
    def root(self, t: float) -> np.ndarray:
        """The character's world matrix at ``t``: on the circle, facing along it."""
        a = self._angle(t)
        pos = CRATE_AT + self.radius * np.array([math.cos(a), 0.0, math.sin(a)])
        vel = self.direction * np.array([-math.sin(a), 0.0, math.cos(a)])
        # The character faces -Z; rotation_y(yaw) takes (0, 0, -1) to (-sin yaw, 0, -cos yaw).
        yaw = math.atan2(-vel[0], -vel[2])
        return mat4.rotation_y(yaw) @ mat4.translation(pos)

    def _angle(self, t: float) -> float:
        if t < self._t0:  # time went back (a restarted run): start over
            self._t0, self._a0 = 0.0, 0.0
        return self._a0 + self.direction * self.speed / self.radius * (t - self._t0)

    def camera(self, t: float) -> Camera:
        if self.follow:
            p = self.root(t)[3, :3]
            target = p + np.array([0.0, 0.9, 0.0])
            eye = target + np.array([2.2, 1.1, -3.6])
            return Camera(eye=eye, target=target, near=0.1, far=60.0)
        r = self.radius + 0.45
        lo = CRATE_AT + np.array([-r, 0.0, -r])
        hi = CRATE_AT + np.array([r, 1.9, r])
        center = (lo + hi) / 2
        eye = center + np.array([1.7, 2.2, -6.3])
        return Camera(eye=eye, target=center - np.array([0.0, 0.25, 0.0]), near=0.1, far=60.0)

    # -- Demo API ---------------------------------------------------------------------------
    def snapshot(self, t: float) -> Snapshot:
        self._now = t
        world = self.root(t)
        drawables = list(self._prop_drawables)
        drawables.append(Drawable(self._shadow, world=mat4.translation(world[3, :3] * (1, 0, 1))))
        if self.animator is not None:
            pose = self.animator.evaluate(t, set_name="walk", loop=True)
            drawables += list(self.animator.drawables(pose, world=world, skinning=self.skinning))
            lines = np.asarray(self.animator.skeleton_lines(pose), dtype=np.float64).reshape(-1, 2, 3)
            model = np.asarray(pose.model)
        else:
            model = self.character.rest_model()
            for i, m in enumerate(self.character.meshes):
                if i in self._bones:
                    assert m.skin is not None
                    drawables.append(Drawable(m, bones=m.skin.offsets @ model[self._bones[i]] @ world))
                else:
                    drawables.append(Drawable(m, world=self.character.mesh_world(m, model) @ world))
            parents = self.character.frames.parents
            child = np.flatnonzero(parents >= 0)
            lines = np.stack([model[parents[child], 3, :3], model[child, 3, :3]], axis=1)
        lines = mat4.transform_points(lines.reshape(-1, 3), world).reshape(-1, 2, 3)
        self._last = {"model": model @ world, "root": world}
        return Snapshot(
            drawables, self.camera(t), background=(0.46, 0.60, 0.78), light_direction=np.array([-0.45, -1.0, 0.55]),
            ambient=(0.42, 0.42, 0.45), lines=lines,
        )

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return dict(self._last)

    def on_key(self, key: str) -> None:
        if key == "r":
            self._a0, self._t0 = self._angle(self._now), self._now
            self.direction = -self.direction
        elif key == "f":
            self.follow = not self.follow
