"""Chapter 14, animated textures: the waterfall over a mountainside, in the book's two demos.

``transformations`` scrolls the water's texture with a texture matrix (the book's
``Translation(0, −t_ms/500, 0)`` → ``Matrix4x4To3x3`` → TEXTURE0: two texture heights a second).
``textureanim`` shows ``waterfall.avi`` on the water instead (a looping video texture: the renderer
plays any material whose texture file is a video). Both play ``waterfall.wav`` on a loop (the window
follows its position; ``--headless`` muxes it into the MP4), with the CD's camera, light and sky.

Without the CD data both show a built-in cliff and fall: scrolled stripes, or frames generated per
moment and handed over as ``Drawable.texture_images`` (and no sound).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..math import texmat
from ..scene import Camera, Drawable, Material, Mesh, Snapshot
from . import Demo, book_file, register

__all__ = ["Transformations", "TextureAnim", "WATER_SCROLL"]

WATER_SCROLL = (0.0, -2.0)  # texture units per second: v' = v − t_ms / 500
LIGHT = np.array([-1.0, -1.0, 0.5]) / np.linalg.norm([-1.0, -1.0, 0.5])
BOOK_EYE, BOOK_TARGET = np.array([360.0, -170.0, -430.0]), np.array([65.0, 70.0, -15.0])


def _noise_image(h: int, w: int, base, spread: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = rng.integers(-spread, spread + 1, (h // 8, w // 8, 1))
    n = np.kron(n, np.ones((8, 8, 1), int))
    img = np.clip(np.asarray(base)[None, None, :] + n, 0, 255).astype(np.uint8)
    return np.concatenate([img, np.full((h, w, 1), 255, np.uint8)], axis=2)


def _stripes(h: int = 128, w: int = 64, phase: float = 0.0) -> np.ndarray:
    """Foaming water: bright streaks running down (v), shifted by ``phase`` in texture heights."""
    v = (np.arange(h)[:, None] / h + phase) % 1.0
    u = np.arange(w)[None, :] / w
    wave = 0.5 + 0.5 * np.sin(2 * math.pi * (6 * v + 0.7 * np.sin(2 * math.pi * 3 * u)))
    rgb = np.stack([60 + 160 * wave, 110 + 130 * wave, 200 + 55 * wave], axis=2)
    return np.concatenate([rgb.astype(np.uint8), np.full((h, w, 1), 255, np.uint8)], axis=2)


def _quad(name: str, corners, material: Material) -> Mesh:
    """Corners TL, TR, BR, BL (clockwise from the front, D3D), uv (0,0) top-left."""
    p = np.asarray(corners, float)
    n = np.cross(p[1] - p[0], p[3] - p[0])
    n = -n / np.linalg.norm(n)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return Mesh(name, p, [4], [0, 1, 2, 3], None, [material], normals=np.tile(n, (4, 1)), uvs=uv)


def _builtin() -> tuple[list[Mesh], list[Mesh], Camera]:
    rock = Material("rock", emissive=(0.25, 0.25, 0.25), image=_noise_image(64, 64, (120, 110, 95), 25, 1))
    grass = Material("grass", emissive=(0.25, 0.25, 0.25), image=_noise_image(64, 64, (60, 120, 50), 20, 2))
    cliff = _quad("cliff", [[-150, 300, 120], [150, 300, 120], [150, 0, 40], [-150, 0, 40]], rock)
    ground = _quad("ground", [[-300, 0, 40], [300, 0, 40], [300, 0, -300], [-300, 0, -300]], grass)
    water = _quad("falls", [[-40, 300, 115], [40, 300, 115], [40, 0, 35], [-40, 0, 35]], Material("water", image=_stripes()))
    return [cliff, ground], [water], Camera(eye=np.array([0.0, 150.0, -420.0]), target=np.array([0.0, 140.0, 60.0]))


def _sky(camera: Camera, image: np.ndarray, aspect: float = 4 / 3) -> Mesh:
    """The book's 640×480 pre-transformed sky quad as a camera-facing quad near the far plane."""
    d = camera.far * 0.9
    f = camera.target - camera.eye
    f = f / np.linalg.norm(f)
    r = np.cross(camera.up, f)
    r = r / np.linalg.norm(r)
    u = np.cross(f, r)
    hh = d * math.tan(camera.fov_y / 2) * 1.02
    hw = hh * max(aspect, 16 / 9)
    c = camera.eye + f * d
    corners = [c - r * hw + u * hh, c + r * hw + u * hh, c + r * hw - u * hh, c - r * hw - u * hh]
    mat = Material("sky", diffuse=(0, 0, 0, 1), emissive=(1, 1, 1), image=image)  # full-bright: colour = texture
    return _quad("sky", corners, mat)


class _Waterfall(Demo):
    chapter = 14
    duration = 6.0
    audio_loop = True

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        land, water = book_file(self.data_dir, 14, "land.x"), book_file(self.data_dir, 14, "water.x")
        self.book = False
        self.notes: list[str] = []
        if land is not None and water is not None:
            try:
                from ..scene.loading import load

                self.land_scene, self.water_scene = load(land), load(water)
                self.land = list(self.land_scene.meshes)
                self.water = list(self.water_scene.meshes)
                self.camera = Camera(eye=BOOK_EYE, target=BOOK_TARGET)
                self.book = True
                self.source = "book data (Chap14)"
            except InputError as e:
                self.notes.append(str(e))
        if not self.book:
            self.land, self.water, self.camera = _builtin()
            self.source = "built-in assets" + (f" ({'; '.join(self.notes)})" if self.notes else "")
        self.sky = None
        sky = book_file(self.data_dir, 14, "Sky.bmp") if self.book else None
        if sky is not None:
            from PIL import Image

            with Image.open(sky) as im:
                self.sky = _sky(self.camera, np.asarray(im.convert("RGBA")).copy())
        self._land_d = [Drawable(m) for m in self.land] + ([Drawable(self.sky)] if self.sky is not None else [])

    def audio_track(self) -> Path | None:
        return book_file(self.data_dir, 14, "waterfall.wav") if self.book else None

    def water_drawables(self, t: float) -> list[Drawable]:
        raise NotImplementedError

    def snapshot(self, t: float) -> Snapshot:
        return Snapshot(self._land_d + self.water_drawables(t), self.camera, background=(0.0, 0.0, 0.25),
                        light_direction=LIGHT)



@register
class Transformations(_Waterfall):
    name = "transformations"
    title = "Transformations: texture-matrix waterfall (ch. 14)"
    description = "the water texture scrolls down by a texture matrix, two texture heights a second; waterfall sound"

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.scroll = texmat.TextureAnimation(scroll=WATER_SCROLL, pivot=(0.0, 0.0))

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"water_texture": self.scroll.matrix(t)}

    def water_drawables(self, t: float) -> list[Drawable]:
        m = self.scroll.matrix(t)
        return [Drawable(w, texture_matrices={i: m for i in range(len(w.material_list()))}) for w in self.water]


@register
class TextureAnim(_Waterfall):
    name = "textureanim"
    title = "TextureAnim: video-textured waterfall (ch. 14)"
    description = "the water shows waterfall.avi, a looping video texture; waterfall sound"

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        avi = book_file(self.data_dir, 14, "waterfall.avi") if self.book else None
        self.video = avi
        if avi is not None:  # every water material shows the video (the renderer plays it at the frame's time)
            for w in self.water:
                w.materials = [replace(m, texture=avi.name, texture_path=avi) for m in w.materials]
            self.source = "book data (Chap14, waterfall.avi)"

    def water_drawables(self, t: float) -> list[Drawable]:
        if self.video is not None:
            return [Drawable(w) for w in self.water]
        frame = _stripes(phase=math.floor(t * 15) / 15 * 0.6)  # a 15 fps flipbook, generated per moment
        return [Drawable(w, texture_images={0: frame}) for w in self.water]
