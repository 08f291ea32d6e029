"""Locomotion for many characters: a blend space, root motion and feet on the ground, in one step.

:class:`Locomotion` keeps, for ``N`` characters, a blended phase and a world matrix. Each
:meth:`Locomotion.step` advances the phase by the blend space's cycle, moves the characters by the
blended root motion (the clips drive the travel, so the feet do not slide), blends the pose in
place and, given a ground ``height(x, z)``, plants the feet with two-bone IK (the pelvis drops
when a foot is downhill). Steering (a path, a controller) changes the heading with
:meth:`Locomotion.turn` or sets ``world`` directly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .animator import Pose, SceneAnimator
from .blendspace import BlendSpace
from .ik import Leg, place_feet
from .rootmotion import motion_matrix

__all__ = ["Locomotion", "legs_of"]

F64 = NDArray[np.float64]


def legs_of(animator: SceneAnimator, sides: Sequence[str] = ("L", "R"), forward: tuple[float, float, float] = (0.0, 0.0, -1.0)) -> list[Leg]:
    """The legs of a skeleton by canonical names (thigh, shin, foot per side): built-in, Biped, Mixamo..."""
    from .retarget import canonical_name

    sk = animator.skeleton
    found: dict[str, int] = {}
    for j, n in enumerate(sk.names):
        c = canonical_name(n)
        if c is not None and c not in found:
            found[c] = j
    legs = []
    for s in sides:
        s = s.lower()
        try:
            legs.append(Leg(found[f"{s}_thigh"], found[f"{s}_shin"], found[f"{s}_foot"], forward))
        except KeyError as e:
            raise KeyError(f"no {e.args[0]} bone in the skeleton") from None
    return legs


class Locomotion:
    """``n`` characters moving through ``space`` (built with ``root_motion=True``)."""

    def __init__(
        self,
        space: BlendSpace,
        n: int = 1,
        *,
        legs: Sequence[Leg] | None = None,
        height: Callable[[F64, F64], F64] | None = None,
        pelvis: str | None = "Hips",
        world: ArrayLike | None = None,
        soft: float = 0.02,
    ) -> None:
        if not space.root_motion:
            raise ValueError("Locomotion needs a blend space built with root_motion=True")
        self.space = space
        self.animator = space.animator
        self.n = n
        self.phase = np.zeros(n)
        self.world = np.broadcast_to(np.eye(4) if world is None else np.asarray(world, dtype=np.float64), (n, 4, 4)).copy()
        self.legs = list(legs) if legs is not None else (legs_of(self.animator) if height is not None else [])
        self.height = height
        self.pelvis = None if pelvis is None else self.animator.skeleton.index(pelvis)
        self.soft = soft
        self.travelled = np.zeros(n)

    def turn(self, yaw: ArrayLike) -> None:
        """Turn every character about its own position by ``yaw`` radians (RotationY sense)."""
        R = motion_matrix(np.broadcast_to(np.asarray(yaw, dtype=np.float64), (self.n,)), 0.0, 0.0)
        pos = self.world[:, 3, :3].copy()
        self.world[:, 3, :3] = 0.0
        self.world = R @ self.world
        self.world[:, 3, :3] = pos

    def step(self, params: ArrayLike, dt: float) -> Pose:
        """Advance ``dt`` seconds at ``params`` (speed ``(n,)`` or velocity ``(n, 2)``); the new pose."""
        p0 = self.phase
        p1 = self.space.advance(p0, params, dt)
        D = self.space.root_delta(p0, p1, params)
        self.travelled += np.hypot(D[:, 3, 0], D[:, 3, 2])
        self.world = D @ self.world
        self.phase = p1
        return self.pose(params)

    def pose(self, params: ArrayLike) -> Pose:
        """The pose at the current phase (feet placed when a ground ``height`` was given)."""
        pose = self.space.pose(self.phase, params)
        if self.height is None or not self.legs:
            return pose
        ground = self.height
        local, model, _ = place_feet(self.animator.skeleton, pose.local, pose.model, self.legs, ground, world=self.world, pelvis=self.pelvis, soft=self.soft)
        return Pose(local, model, pose.ticks, pose.weight_sum)
