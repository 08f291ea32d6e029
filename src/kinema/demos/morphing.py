"""The book's chapter-8 demos, Morphing and MorphingVS: a dolphin jumping over morphing sea waves.

Both show the same picture (Fig 8.4); ``morph`` morphs on the CPU (:func:`kinema.morph.lerp`,
the book's vertex-buffer manipulation: the drawable carries the morphed vertices), ``morphvs``
in the vertex shader (the drawable carries the weight; source and target are vertex streams).
Parameters as the CD demo: water scalar ``(sin(t_ms / 1000) + 1) / 2``; dolphin scalar the
ping-pong ``f = (t % 501) / 250``; dolphin path ``a = (t % 6280) / 1000 · 3``, world
``RotZ(a − 1.57) · T(X + 256 cos a, 512 sin a, Z)``, a new ``X, Z`` each time it dives
(deterministic here: a seeded draw per jump; the first jump at ``X = 0, Z = 256``); camera
``(0, 170, −1000) → (0, 150, 0)``; light ``(0, −1, 0)``; the sky dome; ``ocean.wav``.
Input: ``Chap08/Data`` (Water1/2.x, Dolphin1/3.x, Sky.x); built-in sine waves and a bending
ellipsoid without it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..math import mat4
from ..morph import lerp, lerp_normals
from ..scene import Camera, Drawable, Mesh, Snapshot, with_targets
from . import Demo, book_file, register
from ._morph import cd_morph_mesh, lit_by_itself, load_cd, triangle_wave, uv_sphere, wave_grid

__all__ = ["Morphing", "MorphingVS", "water_scalar", "dolphin_scalar", "dolphin_world"]


def water_scalar(t_ms: float) -> float:
    """``(sin(t / 1000) + 1) / 2``: period 2π s."""
    return (math.sin(t_ms * 0.001) + 1.0) / 2.0


def dolphin_scalar(t_ms: float) -> float:
    """The tail beat: ``f = (t % 501) / 250``, ping-pong."""
    return triangle_wave(t_ms, 501.0, 250.0)


def _jump_xz(jump: int) -> tuple[float, float]:
    if jump == 0:
        return 0.0, 256.0
    rng = np.random.default_rng(jump)
    return float(rng.integers(0, 1400) - 700), float(rng.integers(0, 1500))


def dolphin_world(t_ms: float) -> np.ndarray:
    """The dolphin's world matrix at ``t_ms`` (the CD demo's circle through the surface)."""
    a = (t_ms % 6280.0) / 1000.0 * 3.0
    # the CD code redraws X, Z every frame while sin(a) < -0.7 (under water): one draw per dive here
    jump = int((t_ms * 0.003 + math.pi / 2 - math.asin(0.7)) // (2 * math.pi)) if t_ms > 0 else 0
    x, z = _jump_xz(jump)
    return mat4.rotation_z(a - 1.57) @ mat4.translation([x + math.cos(a) * 256.0, math.sin(a) * 512.0, z])


def _fallback_dolphin() -> Mesh:
    body = uv_sphere("dolphin", 10, 16, 1.0, color=(0.55, 0.6, 0.7, 1.0))
    p = body.positions * np.array([220.0, 60.0, 60.0])
    base = Mesh("dolphin", p, body.face_sizes, body.face_indices, None, body.materials, None, body.normals, None, body.uvs)
    bent = p.copy()
    bent[:, 1] += 0.004 * (np.maximum(-p[:, 0], 0.0) ** 2) / 2  # tail up
    from ..scene import vertex_normals

    tgt = Mesh("dolphin2", bent, body.face_sizes, body.face_indices, None, body.materials, None, vertex_normals(bent, base.triangles), None, body.uvs)
    return with_targets(base, [tgt], ["tail"])


def _fallback_water() -> Mesh:
    a = wave_grid("water", 2500.0, 21, 0.0, 22.0)
    b = wave_grid("water2", 2500.0, 21, math.pi, 22.0)
    return with_targets(a, [b], ["Water2"])


class _MorphingDemo(Demo):
    chapter = 8
    duration = 8.0
    gpu = False
    #: the 5000-unit sea seen at a grazing angle: 8x anisotropic filtering costs seconds a frame on llvmpipe
    anisotropy = 1.0

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        water = cd_morph_mesh(self.data_dir, 8, "Water1.x", ["Water2.x"])
        dolphin = cd_morph_mesh(self.data_dir, 8, "Dolphin1.x", ["Dolphin3.x"])
        sky = load_cd(self.data_dir, 8, "Sky.x")
        if water is not None and dolphin is not None:
            self.water, self.dolphin = water[0], dolphin[0]
            self.source = "Chap08/Data"
        else:
            self.water, self.dolphin = _fallback_water(), _fallback_dolphin()
        self.sky = lit_by_itself(sky.meshes[0]) if sky is not None and sky.meshes else None
        self._base = {}
        for m in (self.water, self.dolphin):
            from ..scene.mesh import mesh_vertex_normals

            tgt = m.positions + m.morph_deltas[0]
            n0 = mesh_vertex_normals(m)
            n1 = n0 + m.morph_normal_deltas[0] if m.morph_normal_deltas is not None else n0
            self._base[m.name] = (m.positions, tgt, n0, n1)
        self.camera = Camera(eye=np.array([0.0, 170.0, -1000.0]), target=np.array([0.0, 150.0, 0.0]), far=10000.0)

    def scalars(self, t: float) -> dict[str, float]:
        t_ms = t * 1000.0
        return {"water": water_scalar(t_ms), "dolphin": dolphin_scalar(t_ms)}

    def _drawable(self, mesh: Mesh, s: float, world: np.ndarray) -> Drawable:
        if self.gpu:  # the vertex shader lerps source and target streams
            return Drawable(mesh, world=world, morph_weights=np.array([s], np.float32))
        src, tgt, n0, n1 = self._base[mesh.name]
        return Drawable(mesh, world=world, positions=lerp(src, tgt, s), normals=lerp_normals(n0, n1, s))

    def snapshot(self, t: float) -> Snapshot:
        s = self.scalars(t)
        drawables = []
        if self.sky is not None:
            drawables.append(Drawable(self.sky))
        drawables.append(self._drawable(self.water, s["water"], mat4.identity()))
        drawables.append(self._drawable(self.dolphin, s["dolphin"], dolphin_world(t * 1000.0)))
        how = "vertex shader" if self.gpu else "CPU"
        text = f"{self.title}\nwater s = {s['water']:.2f}, dolphin s = {s['dolphin']:.2f} ({how} morph)"
        return Snapshot(drawables, self.camera, background=(0.0, 0.0, 64 / 255), light_direction=np.array([0.0, -1.0, 0.0]),
                        ambient=(0.25, 0.25, 0.25), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        s = self.scalars(t)
        return {"water_scalar": np.array(s["water"]), "dolphin_scalar": np.array(s["dolphin"]), "dolphin_world": dolphin_world(t * 1000.0)}

    def audio_track(self) -> Path | None:
        return book_file(self.data_dir, 8, "ocean.wav")


@register
class Morphing(_MorphingDemo):
    name = "morph"
    title = "Morphing (ch. 8): a dolphin over morphing waves, CPU morph"
    description = "Water1 -> Water2 and Dolphin1 -> Dolphin3 morphed on the CPU (lerp of vertex buffers), the dolphin jumping."


@register
class MorphingVS(_MorphingDemo):
    name = "morphvs"
    title = "MorphingVS (ch. 8): a dolphin over morphing waves, vertex-shader morph"
    description = "The same scene morphed in the vertex shader: source and target meshes as two vertex streams."
    gpu = True
