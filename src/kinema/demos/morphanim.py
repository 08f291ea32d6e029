"""The book's chapter-9 demo, MorphAnim: a music-box ballerina dancing by key-framed morphing.

``Chap09/Data/dummy.x`` holds the dancer's meshes and the ``MorphAnimationSet Dance`` (keys every
500 ms over Figure1..4 and back); ``base.X`` the music box. Per frame the set is sampled at ``t``
(looping, :mod:`kinema.morph.keys`) and drawn with the weights ``(1 - s, s)`` of its segment by
the GPU morph; box and dancer turn about Y by ``t`` radians (the CD's ``t / 1000`` in ms). Camera
``(1100, 600, -1200) → (0, 400, 0)``, a world-fixed light along +Z (the CD transforms (0, 0, 1)
into object space every frame), ``Backdrop.bmp`` behind, ``dance.wav`` as the sound track.
Without the CD: a built-in figure with four key shapes and the same key layout.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..math import mat4
from ..morph import MorphAnimator
from ..scene import Camera, Drawable, Mesh, MorphAnimationSet, Scene, Snapshot, with_targets
from ..scene.morph import BASE
from . import Demo, book_file, register
from ._morph import backdrop, load_cd, uv_sphere

__all__ = ["MorphAnim"]


def _fallback() -> Scene:
    """A stretched sphere 'dancer' with four poses, keyed like the CD's Dance set."""
    s = uv_sphere("Figure1", 16, 20, 1.0, color=(0.6, 0.4, 0.25, 1.0))
    p0 = s.positions * np.array([60.0, 200.0, 60.0]) + np.array([0.0, 200.0, 0.0])
    shapes = []
    for k in range(1, 4):
        q = p0.copy()
        h = (q[:, 1] - 200.0) / 200.0
        q[:, 0] += 80.0 * k / 3 * np.sin(np.pi * h * k)  # sway more in each pose
        q[:, 2] += 40.0 * np.cos(np.pi * h) * (k - 2)
        shapes.append(q)
    from ..scene import vertex_normals

    base = Mesh("Figure1", p0, s.face_sizes, s.face_indices, None, s.materials, None, vertex_normals(p0, s.triangles), None, s.uvs)
    targets = [Mesh(f"Figure{k + 2}", q, s.face_sizes, s.face_indices, None, s.materials, None, vertex_normals(q, s.triangles), None, s.uvs)
               for k, q in enumerate(shapes)]
    base = with_targets(base, targets)
    names = ["Figure1", "Figure2", "Figure3", "Figure4", "Figure3", "Figure2", "Figure1"]
    dance = MorphAnimationSet("Dance", 0, [0, 500, 1000, 1500, 2000, 2500, 3000], [BASE, 0, 1, 2, 1, 0, BASE], names)
    box = uv_sphere("box", 6, 24, 1.0, color=(0.7, 0.55, 0.2, 1.0))
    box = Mesh("box", box.positions * np.array([600.0, 60.0, 600.0]) - np.array([0, 60.0, 0]), box.face_sizes, box.face_indices, None,
               box.materials, None, box.normals, None, box.uvs)
    return Scene(meshes=[base, box], morph_sets=[dance], name="dancer")


@register
class MorphAnim(Demo):
    name = "morphanim"
    title = "MorphAnim (ch. 9): key-framed morphing, the music-box dancer"
    description = "dummy.x's MorphAnimationSet 'Dance' played in a loop on the GPU, on the turning music box, with dance.wav."
    chapter = 9
    duration = 9.0

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        dancer = load_cd(self.data_dir, 9, "dummy.x")
        box = load_cd(self.data_dir, 9, "base.X")
        if dancer is not None and dancer.morph_sets:
            self.scene = dancer
            self.box = box.meshes if box is not None else []
            self.source = "Chap09/Data"
        else:
            self.scene = _fallback()
            self.box = [self.scene.meshes[1]]
        self.morph = MorphAnimator(self.scene)
        self.set = self.morph.find("Dance") or self.morph.sets[0]
        self.camera = Camera(eye=np.array([1100.0, 600.0, -1200.0]), target=np.array([0.0, 400.0, 0.0]), far=10000.0)
        bd = book_file(self.data_dir, 9, "Backdrop.bmp")
        self.backdrop = backdrop(self.camera, None, bd) if bd is not None else None

    def weights(self, t: float) -> np.ndarray:
        return self.morph.weights(t, self.set.name, loop=True)[self.set.mesh]

    def snapshot(self, t: float) -> Snapshot:
        turn = mat4.rotation_y(t)
        mesh = self.scene.meshes[self.set.mesh]
        drawables = [Drawable(self.backdrop)] if self.backdrop is not None else []
        drawables += [Drawable(m, world=turn) for m in self.box if m is not mesh]
        drawables.append(Drawable(mesh, world=turn, morph_weights=self.weights(t)))
        from ..morph import segment

        k1, k2, s = segment(self.set, t * self.set.ticks_per_second, loop=True)
        text = f"{self.title}\nset {self.set.name!r}: {self.set.key_names[int(k1)]} -> {self.set.key_names[int(k2)]}, s = {float(s):.2f}"
        return Snapshot(drawables, self.camera, background=(0.0, 0.0, 64 / 255), light_direction=np.array([0.0, 0.0, 1.0]),
                        ambient=(0.35, 0.35, 0.35), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"morph_weights": self.weights(t)}

    def audio_track(self) -> Path | None:
        return book_file(self.data_dir, 9, "dance.wav")
