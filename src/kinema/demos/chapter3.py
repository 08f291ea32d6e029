"""The book's chapter-3 demos, ParseFrame and ParseMesh, as pictures instead of dialog boxes.

The CD programs open an .X file and list, in a list box, every frame indented by its depth
(ParseFrame) or every mesh with its type, vertex, face and bone counts (ParseMesh). Here the same
listing (``kinema info``'s text) scrolls over the model, drawn in its bind pose and turning slowly.
Input: ``Chap03/Data/tiny.x`` when the book data is present, the built-in character otherwise.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..anim import SceneAnimator
from ..assets.character import character
from ..math import mat4
from ..scene import Camera, Scene, Snapshot
from . import Demo, book_file, register

__all__ = ["ParseFrame", "ParseMesh", "frame_listing", "mesh_listing"]

VISIBLE_LINES = 16
LINES_PER_SECOND = 4.0


def frame_listing(scene: Scene) -> list[str]:
    """ParseFrame's list box: each frame's name indented two spaces per level ("No Name" if unnamed)."""
    return scene.frames.tree_text().split("\n") if len(scene.frames) else []


def mesh_listing(scene: Scene) -> list[str]:
    """ParseMesh's list box: one entry per mesh -- name, type (standard/skinned), vertices, faces, bones."""
    out = []
    for m in scene.meshes:
        kind = "Skinned" if m.is_skinned else "Standard"
        line = f"{m.name or 'No Name'}: {kind} mesh, {m.n_vertices} vertices, {m.n_faces} faces"
        if m.is_skinned and m.skin is not None:
            line += f", {m.skin.n_bones} bones"
        out.append(line)
    return out


class _ListingDemo(Demo):
    chapter = 3
    duration = 12.0
    heading = ""

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        from .. import load

        p = book_file(self.data_dir, 3, "tiny.x")
        self.scene = load(p) if p is not None else character()
        self.source = "Chap03/Data/tiny.x" if p is not None else "built-in character"
        self.animator = SceneAnimator(self.scene, warn=False)
        self.pose = self.animator.rest_pose()
        lo, hi = self.animator.bounds(self.pose)
        self.center = (lo + hi) / 2
        self.radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
        # Models exported Z-up (like Chap03's tiny.x) are viewed with +Z up; others with +Y up.
        ext = hi - lo
        self.up_axis = 2 if ext[2] > 1.3 * ext[1] else 1
        self.lines = self.listing()

    def listing(self) -> list[str]:
        raise NotImplementedError

    def visible(self, t: float) -> list[str]:
        """The lines shown at ``t``: the listing scrolls by one line every 1/4 s, then starts over."""
        if len(self.lines) <= VISIBLE_LINES:
            return self.lines
        first = int(t * LINES_PER_SECOND) % (len(self.lines) - VISIBLE_LINES + 1)
        return self.lines[first : first + VISIBLE_LINES]

    def snapshot(self, t: float) -> Snapshot:
        # The model turns about its vertical axis through its centre (0.3 rad/s).
        up = np.eye(3)[self.up_axis]
        spin = mat4.rotation_y(0.3 * t) if self.up_axis == 1 else mat4.rotation_z(0.3 * t)
        turn = mat4.translation(-self.center) @ spin @ mat4.translation(self.center)
        side = np.array([0.0, 0.0, -3.0]) if self.up_axis == 1 else np.array([0.0, -3.0, 0.0])
        eye = self.center + (side + 0.3 * up) * self.radius
        cam = Camera(eye=eye, target=self.center, up=up, near=self.radius * 0.05, far=self.radius * 20)
        text = f"{self.heading} {self.source}: {len(self.lines)} entries\n" + "\n".join(self.visible(t))
        return Snapshot(self.animator.drawables(self.pose, world=turn), cam, background=(0.0, 0.0, 64 / 255), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"first_line": np.array(self.lines.index(self.visible(t)[0]) if self.lines else -1)}


@register
class ParseFrame(_ListingDemo):
    name = "parseframe"
    title = "ParseFrame (ch. 3): the frame hierarchy of an .X file"
    description = "Lists every frame of tiny.x indented by its depth in the hierarchy, over the model."
    heading = "Frames of"

    def listing(self) -> list[str]:
        return frame_listing(self.scene)


@register
class ParseMesh(_ListingDemo):
    name = "parsemesh"
    title = "ParseMesh (ch. 3): the meshes of an .X file"
    description = "Lists every mesh of tiny.x with its type, vertex, face and bone counts, over the model."
    heading = "Meshes of"

    def listing(self) -> list[str]:
        return mesh_listing(self.scene)
