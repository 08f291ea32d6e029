"""The book's skeletal demos (chapters 4-6), GL-free: Skeletal, SkeletalAnim, SkeletalAnimBlend.

Each loads the CD's ``tiny.x`` of its chapter when the book data is present and falls back to the
built-in character otherwise. Skinning runs on the CPU (as the CD demos do); ``poses(t)``
returns the combined frame matrices the headless runner records.

* ``skeletal`` (Chap04 ``Skeletal``): the bind pose; camera orbits at radius ``3r``, height ``r``
  (``r`` the largest bounding-sphere radius), one radian every two seconds, clear colour (0,0,64).
* ``skeletalanim`` (Chap05 ``SkeletalAnim``): the first set via ``Update(NULL, ms·3, TRUE)``
  (3000 ticks per second, book looping); same camera.
* ``skeletalanimblend`` (Chap06 ``SkeletalAnimBlend``): ``Reset``, then ``Blend`` of each enabled
  set at ``T = ms`` with weight 1, the book's difference blending. Keys 1-5 toggle ``left_arm``,
  ``right_arm``, ``left_leg``, ``right_leg``, ``body`` (the file's names, which drive the opposite
  side's bones, spec §6.3); space turns all five on. Fixed camera at (600, 200, -600).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..anim import Pose, SceneAnimator
from ..assets.character import character
from ..scene import AnimationSet, Camera, Scene, Snapshot, Sprite
from . import Demo, book_file, register

__all__ = ["Skeletal", "SkeletalAnim", "SkeletalAnimBlend", "split_sets", "BLEND_SETS"]

#: The Chap06 sets in key order: key "1" toggles ``BLEND_SETS[0]`` ...
BLEND_SETS = ("left_arm", "right_arm", "left_leg", "right_leg", "body")
BACKGROUND = (0.0, 0.0, 64 / 255)


def _load(data_dir: Path | None, chapter: int) -> tuple[Scene, str]:
    from .. import load

    p = book_file(data_dir, chapter, "tiny.x")
    if p is not None:
        return load(p), f"Chap{chapter:02d}/Data/{p.name}"
    return character(), "built-in character"


def _bounding_radius(scene: Scene) -> float:
    """The largest ``D3DXComputeBoundingSphere`` radius (about the vertex centroid) of the meshes."""
    r = 0.0
    for m in scene.meshes:
        if m.n_vertices:
            c = m.positions.mean(axis=0)
            r = max(r, float(np.linalg.norm(m.positions - c, axis=1).max()))
    return r or 1.0


def split_sets(scene: Scene, groups: dict[str, list[str]], source: str | None = None) -> Scene:
    """A copy of ``scene`` whose sets are ``source``'s animations partitioned by bone name prefix.

    The built-in stand-in for the hand-split Chap06 ``tiny.x``: ``groups`` maps a new set name to
    the frame-name prefixes it takes; bones matched by no group go to the last set.
    """
    base = scene.animation_set(source)
    sets: dict[str, list] = {k: [] for k in groups}
    last = list(groups)[-1]
    for a in base.animations:
        name = next((k for k, pre in groups.items() if any((a.target or "").startswith(p) for p in pre)), last)
        sets[name].append(a)
    out = Scene(scene.frames, scene.meshes, [AnimationSet(k, v, base.ticks_per_second) for k, v in sets.items()], scene.ticks_per_second, name=scene.name)
    return out


class _SkeletalDemo(Demo):
    chapter = 4
    duration = 6.0
    book_chapter = 4

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.scene, self.source = self._scene()
        self.animator = SceneAnimator(self.scene, warn=False)
        self.radius = _bounding_radius(self.scene)
        # The CD demos look at the origin (Tiny stands around it); the built-in character stands
        # on the ground, so look at its middle instead.
        lo, hi = self.animator.bounds()
        self.center = np.zeros(3) if self.source.startswith("Chap") else (lo + hi) / 2
        self._pose: Pose | None = None

    def _scene(self) -> tuple[Scene, str]:
        return _load(self.data_dir, self.book_chapter)

    def pose_at(self, t: float) -> Pose:
        return self.animator.rest_pose()

    def camera(self, t: float) -> Camera:
        r = self.radius
        a = t / 2.0  # the CD: angle = ms / 2000 radians
        eye = self.center + np.array([math.cos(a) * 3 * r, r, math.sin(a) * 3 * r])
        return Camera(eye=eye, target=self.center, near=max(r / 100, 0.01), far=r * 20)

    def snapshot(self, t: float) -> Snapshot:
        pose = self.pose_at(t)
        self._pose = pose
        return Snapshot(
            self.animator.drawables(pose, skinning="cpu"),
            self.camera(t),
            background=BACKGROUND,
            lines=self.animator.skeleton_lines(pose),
            text=self.help_line(),
        )

    def poses(self, t: float) -> dict[str, np.ndarray]:
        pose = self._pose if self._pose is not None else self.pose_at(t)
        return {"model": pose.model.copy()}


@register
class Skeletal(_SkeletalDemo):
    name = "skeletal"
    title = "Skeletal (ch. 4): a skinned mesh in its bind pose"
    chapter = 4
    description = "Loads tiny.x's frame hierarchy and skinned mesh, maps bones to frames and skins on the CPU; orbiting camera."


@register
class SkeletalAnim(_SkeletalDemo):
    name = "skeletalanim"
    title = "SkeletalAnim (ch. 5): key-framed skeletal animation"
    chapter = 5
    book_chapter = 5
    description = "Plays tiny.x's first animation set (Update(NULL, ms*3, loop)); orbiting camera."

    def pose_at(self, t: float) -> Pose:
        if not self.animator.clips:
            return self.animator.rest_pose()
        if self.source.startswith("Chap"):
            return self.animator.evaluate_ticks(t * 3000.0, None, loop=True)  # elapsed ms x 3
        return self.animator.evaluate(t, None, loop=True)


@register
class SkeletalAnimBlend(_SkeletalDemo):
    name = "skeletalanimblend"
    title = "SkeletalAnimBlend (ch. 6): blending per-limb animation sets"
    chapter = 6
    book_chapter = 6
    description = "Blends tiny.x's five per-limb sets with the book's difference blending; keys 1-5 toggle them."
    keys = {"1": "left_arm", "2": "right_arm", "3": "left_leg", "4": "right_leg", "5": "body", "space": "all on"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.enabled = {name: True for name in BLEND_SETS}
        self._names = {n: n for n in BLEND_SETS if any((c.name or "").lower() == n for c in self.animator.clips)}
        self.guide = self._guide_sprite()

    def _guide_sprite(self) -> Sprite | None:
        """The CD's ``Guide.bmp`` help card, drawn at (0, 0) with black colour-keyed out (as the book)."""
        p = book_file(self.data_dir, self.book_chapter, "Guide.bmp")
        if p is None:
            return None
        from PIL import Image

        with Image.open(p) as im:
            return Sprite.from_color_key(np.asarray(im.convert("RGB")), (0, 0, 0), y=40)  # below the help text

    def snapshot(self, t: float) -> Snapshot:
        snap = super().snapshot(t)
        if self.guide is not None:
            snap.sprites.append(self.guide)
        return snap

    def _scene(self) -> tuple[Scene, str]:
        scene, source = _load(self.data_dir, self.book_chapter)
        if source.startswith("Chap") and len(scene.animation_sets) >= 5:
            return scene, source
        # Built-in stand-in: the walk split per limb. As in the CD file, "left_arm" drives R_* bones.
        groups = {"left_arm": ["R_Clavicle", "R_UpperArm", "R_Forearm", "R_Hand"], "right_arm": ["L_Clavicle", "L_UpperArm", "L_Forearm", "L_Hand"],
                  "left_leg": ["R_Thigh", "R_Shin", "R_Foot", "R_Toe"], "right_leg": ["L_Thigh", "L_Shin", "L_Foot", "L_Toe"], "body": [""]}
        return split_sets(character(), groups, "walk"), "built-in character (walk split per limb)"

    def camera(self, t: float) -> Camera:
        if self.source.startswith("Chap"):
            return Camera(eye=np.array([600.0, 200.0, -600.0]), target=np.zeros(3))
        return super().camera(0.0)

    def pose_at(self, t: float) -> Pose:
        on = {self._names[n]: 1.0 for n, flag in self.enabled.items() if flag and n in self._names}
        ticks = t * 1000.0 if self.source.startswith("Chap") else t * (self.animator.clips[0].ticks_per_second if self.animator.clips else 1.0)
        return self.animator.blend_ticks(ticks, on, mode="book", loop=True)

    def on_key(self, key: str) -> None:
        if key in ("space", " "):
            for n in self.enabled:
                self.enabled[n] = True
        elif key in {"1", "2", "3", "4", "5"}:
            n = BLEND_SETS[int(key) - 1]
            self.enabled[n] = not self.enabled[n]

    def help_line(self) -> str:
        state = " ".join(f"{i + 1}:{n}={'on' if self.enabled[n] else 'off'}" for i, n in enumerate(BLEND_SETS))
        return f"{self.title}  ({self.source})   {state}   [space] all on"

    def poses(self, t: float) -> dict[str, np.ndarray]:
        out = super().poses(t)
        out["enabled"] = np.array([self.enabled[n] for n in BLEND_SETS])
        return out
