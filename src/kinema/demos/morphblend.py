"""The book's chapter-10 demos, BlendMorph and BlendMorphVS: four morph channels blended on a face.

``Chap10/Data/Base.x`` is the base face, ``Mesh1..4.x`` four shapes of it; each channel's weight is
a triangle wave (``f = (t % P) / D`` ping-pong with ``P`` = 501, 1001, 2001, 3001 ms and ``D`` =
250, 500, 1000, 1500), the blended face ``B + Σ w_k (T_k − B)``. ``morphblend`` blends on the CPU
(:func:`kinema.morph.blend_positions`, renormalised normals; light (0, 0, 1)); ``morphblendvs`` in
the vertex shader (the four targets as vertex streams, the book's ``MorphBlend.vsh``; light
(0.5, −0.5, 1)). Keys ``1``–``4`` toggle a channel off (weight 0) and on, ``space`` turns all on.
``Guide.bmp`` is drawn at the top left with black transparent. Camera ``(−5, 4, −12) → 0``.
Without the CD: a sphere 'face' with four built-in shapes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..morph import blend_normals, blend_positions
from ..scene import Camera, Drawable, Mesh, Snapshot, Sprite, vertex_normals, with_targets
from ..scene.mesh import mesh_vertex_normals
from . import Demo, book_file, register
from ._morph import cd_morph_mesh, triangle_wave, uv_sphere

__all__ = ["BlendMorph", "BlendMorphVS", "channel_weights", "PERIODS_MS", "HALF_MS"]

PERIODS_MS = (501.0, 1001.0, 2001.0, 3001.0)
HALF_MS = (250.0, 500.0, 1000.0, 1500.0)


def channel_weights(t_ms: float, enabled: tuple[bool, ...] = (True, True, True, True)) -> np.ndarray:
    """The four channels' weights at ``t_ms`` (0 for a channel toggled off)."""
    return np.array([triangle_wave(t_ms, p, h) if on else 0.0 for p, h, on in zip(PERIODS_MS, HALF_MS, enabled)], np.float32)


def _fallback() -> Mesh:
    s = uv_sphere("face", 20, 28, 1.5, color=(0.85, 0.7, 0.6, 1.0))
    p = s.positions
    shapes = []
    mouth = np.exp(-((p[:, 0]) ** 2 + (p[:, 1] + 0.6) ** 2) / 0.15) * (p[:, 2] < 0)
    shapes.append(p + np.outer(mouth, [0.0, -0.5, 0.0]))  # mouth open
    shapes.append(p + np.outer(mouth, [0.0, 0.25, 0.0]) * np.sign(p[:, 0])[:, None] ** 2 + np.outer(mouth * p[:, 0], [0.6, 0, 0]))  # smile
    for side in (-1, 1):  # eyes closing
        eye = np.exp(-((p[:, 0] - 0.5 * side) ** 2 + (p[:, 1] - 0.4) ** 2) / 0.06) * (p[:, 2] < 0)
        shapes.append(p + np.outer(eye, [0.0, -0.15, 0.2]))
    targets = [Mesh(f"Mesh{k + 1}", q, s.face_sizes, s.face_indices, None, s.materials, None, vertex_normals(q, s.triangles), None, s.uvs)
               for k, q in enumerate(shapes)]
    return with_targets(s, targets)


class _BlendDemo(Demo):
    chapter = 10
    duration = 6.0
    gpu = False
    keys = {"1": "channel 1 on/off", "2": "channel 2 on/off", "3": "channel 3 on/off", "4": "channel 4 on/off", "space": "all channels on"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        found = cd_morph_mesh(self.data_dir, 10, "Base.x", ["Mesh1.x", "Mesh2.x", "Mesh3.x", "Mesh4.x"])
        if found is not None:
            self.mesh, scene = found
            self.world = scene.mesh_world(self.mesh)
            self.source = "Chap10/Data"
        else:
            self.mesh, self.world = _fallback(), np.eye(4)
        self.base_normals = mesh_vertex_normals(self.mesh).astype(np.float32)
        self.enabled = [True, True, True, True]
        self.camera = Camera(eye=np.array([-5.0, 4.0, -12.0]), target=np.zeros(3), near=0.5, far=200.0)
        self.guide = None
        g = book_file(self.data_dir, 10, "Guide.bmp")
        if g is not None:
            from PIL import Image

            with Image.open(g) as im:
                self.guide = Sprite.from_color_key(np.asarray(im.convert("RGB")), y=44)  # below the text box

    def on_key(self, key: str) -> None:
        if key in ("1", "2", "3", "4"):
            self.enabled[int(key) - 1] = not self.enabled[int(key) - 1]
        elif key == "space":
            self.enabled = [True, True, True, True]

    def weights(self, t: float) -> np.ndarray:
        return channel_weights(t * 1000.0, tuple(self.enabled))

    def snapshot(self, t: float) -> Snapshot:
        w = self.weights(t)
        if self.gpu:
            d = Drawable(self.mesh, world=self.world, morph_weights=w)
            light = np.array([0.5, -0.5, 1.0])
        else:
            assert self.mesh.morph_deltas is not None and self.mesh.morph_normal_deltas is not None
            p = blend_positions(self.mesh.positions, self.mesh.morph_deltas, w)
            n = blend_normals(self.base_normals, self.mesh.morph_normal_deltas, w)
            d = Drawable(self.mesh, world=self.world, positions=p, normals=n)
            light = np.array([0.0, 0.0, 1.0])
        how = "vertex shader, 4 streams" if self.gpu else "CPU"
        text = f"{self.title}\n" + "  ".join(f"w{k + 1} = {x:.2f}" for k, x in enumerate(w)) + f"  ({how})"
        return Snapshot([d], self.camera, background=(0.0, 0.0, 64 / 255), light_direction=light, ambient=(0.3, 0.3, 0.3),
                        sprites=[self.guide] if self.guide is not None else [], text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"morph_weights": self.weights(t)}


@register
class BlendMorph(_BlendDemo):
    name = "morphblend"
    title = "BlendMorph (ch. 10): four morph channels blended on the CPU"
    description = "Base.x plus Mesh1..4.x blended with triangle-wave weights on the CPU; keys 1-4 toggle channels."


@register
class BlendMorphVS(_BlendDemo):
    name = "morphblendvs"
    title = "BlendMorphVS (ch. 10): four morph channels blended in the vertex shader"
    description = "The same blend in the vertex shader, the four targets bound as vertex streams; keys 1-4 toggle channels."
    gpu = True
