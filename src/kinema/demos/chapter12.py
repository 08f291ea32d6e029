"""Chapter 12's demos, Particles and ParticlesVS: "an Apache buzzes the heads of some tree-loving
bystanders".

The CD scene (``Chap12/Data``): the helicopter (``chopper.X``) flies a circle of radius 5000/30
at 50 units, its rotor (``Rotor.X``) spinning, its shadow (``Shadow.X``) on the dirt
(``backdrop.x``); 50 trees and 50 people are immortal particles at the book's random places
(``Particle_Tree1..3.dds``, ``Particle_People1.bmp``); people within 40 units (xz) of the
helicopter duck (``Particle_People2.bmp``), and the rotor wash blows dust out of a ring under it
(``Particle_Smoke.bmp``, additive). The camera follows from ``(x, 80, z − 150)``.

``particles`` draws every particle as quads built on the CPU from the view matrix (the book's
method A, batched), ``particlesvs`` builds them in the vertex shader from one instance record
(method C); key ``m`` cycles through instanced / point sprites / CPU quads, ``u`` keeps trees and
people upright (cylindrical billboards) instead of tilting them toward the camera. Beyond the book the
dust rises, grows and fades, and the simulation runs at a fixed 60 Hz whatever the frame rate
(the book's 66 ms smoke timer emits at 15.15 puffs per second here). Without the CD data the
demo builds its own helicopter, ground and particle images.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..math import mat4
from ..particles import Emitter, Kind, Look, ParticleSystem, Proximity, RingShape, book
from ..scene import Camera, Drawable, Material, Mesh, Snapshot
from . import Demo, book_file, register

__all__ = ["ParticlesDemo", "ParticlesVSDemo", "bystanders", "builtin_images"]

U8 = NDArray[np.uint8]
METHODS = ("instanced", "points", "cpu")
SMOKE, TREE1, TREE2, TREE3, PEOPLE1, PEOPLE2 = range(6)
HEIGHT = 50.0                  # the helicopter's altitude
DUCK_RADIUS = 40.0


def bystanders(seed: int = 0, count: int = 50) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int32]]:
    """The CD's setup loop: ``count`` trees (size 50, types cycling TREE1..3) and ``count`` people
    (size 15), each at a random angle ``rand() % 628 / 100`` and distance ``rand() % 400``, bottoms on
    y = 0. Returns ``(positions (2·count, 3), sizes, types)``, tree and person interleaved."""
    rng = np.random.default_rng(seed)
    pos, size, kind = [], [], []
    for i in range(count):
        for y, s, k in ((25.0, 50.0, TREE1 + i % 3), (7.5, 15.0, PEOPLE1)):
            a = rng.integers(0, 628) / 100
            d = float(rng.integers(0, 400))
            pos.append((math.cos(a) * d, y, math.sin(a) * d))
            size.append(s)
            kind.append(k)
    return np.array(pos), np.array(size), np.array(kind, np.int32)


def _load_rgb(path: Path) -> U8:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"), np.uint8).copy()


def builtin_images(size: int = 64) -> list[U8]:
    """Stand-ins for the six CD particle textures, on opaque black (the colour key removes it)."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    out = []
    r = np.hypot(x - 0.5, y - 0.5)
    smoke = np.clip(1 - r / 0.5, 0, 1) ** 1.5
    out.append(np.dstack([smoke * 200, smoke * 190, smoke * 170]))
    for k in range(3):  # trees: a cone of foliage on a trunk, three shades
        trunk = (np.abs(x - 0.5) < 0.05) & (y > 0.75)
        crown = (y < 0.8) & (np.abs(x - 0.5) < (y - 0.05) * (0.45 - 0.07 * k)) & (y > 0.05)
        img = np.zeros((size, size, 3))
        img[crown] = (30 + 25 * k, 120 + 30 * k, 40)
        img[trunk] = (100, 70, 40)
        out.append(img)
    for duck in (False, True):  # people: head and body, crouched when ducking
        img = np.zeros((size, size, 3))
        top = 0.45 if duck else 0.05
        head = np.hypot(x - 0.5, y - (top + 0.1)) < 0.09
        body = (np.abs(x - 0.5) < 0.12) & (y > top + 0.2) & (y < (0.95 if not duck else 0.8))
        legs = (np.abs(np.abs(x - 0.5) - 0.08) < 0.04) & (y >= (0.95 if not duck else 0.8))
        img[body] = (40, 60, 200)
        img[legs] = (60, 50, 40)
        img[head] = (230, 190, 150)
        out.append(img)
    return [np.dstack([np.clip(i, 0, 255).astype(np.uint8), np.full((size, size), 255, np.uint8)]) for i in out]


def _box(name: str, lo, hi, color) -> Mesh:
    """An axis-aligned box, 24 vertices (flat normals), clockwise front faces (LH)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c, h = (lo + hi) / 2, (hi - lo) / 2
    pos, nrm, faces = [], [], []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sgn
            u, v = np.zeros(3), np.zeros(3)
            u[(axis + 1) % 3], v[(axis + 2) % 3] = 1, 1
            quad = [c + h * (n + a * u + b * v) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            f = [len(pos) + i for i in range(4)]
            # Clockwise seen from outside (left-handed): the corners' cross product points outward.
            if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), n) < 0:
                f = f[::-1]
            pos += quad
            nrm += [n] * 4
            faces.append(f)
    mat = Material(name, (*color, 1.0), 0.0, (0, 0, 0), (0, 0, 0))
    return Mesh(name, np.array(pos), np.full(6, 4), np.concatenate(faces), None, [mat], frame=0, normals=np.array(nrm))


def _builtin_meshes() -> dict[str, list[Mesh]]:
    olive = (0.30, 0.34, 0.20)
    body = [_box("Body", (-14, -6, -6), (14, 5, 6), olive), _box("Tail", (-33, -1, -1.2), (-14, 3, 1.2), olive),
            _box("Cockpit", (8, -3, -4), (20, 2, 4), (0.2, 0.3, 0.4)), _box("Skid", (-10, -8, -5), (10, -7, 5), (0.2, 0.2, 0.2))]
    rotor = [_box("Blade1", (-30, 4.1, -1.5), (30, 4.5, 1.5), (0.15, 0.15, 0.15)), _box("Blade2", (-1.5, 4.1, -30), (1.5, 4.5, 30), (0.15, 0.15, 0.15))]
    shadow = [_box("Shadow", (-12, -0.01, -12), (12, 0.0, 12), (0.05, 0.05, 0.05))]
    from ..assets.props import ground

    g = ground(1200.0, 12).meshes[0]
    g.materials[0].diffuse = np.array([0.55, 0.45, 0.30, 1.0])
    return {"chopper": body, "rotor": rotor, "shadow": shadow, "backdrop": [g]}


class _ChopperDemo(Demo):
    chapter = 12
    duration = 12.0
    method = "instanced"
    keys = {"m": "particle drawing: instanced / point sprites / CPU quads",
            "u": "trees and people upright (turning about the vertical only) / facing the camera (the book)"}
    audio_loop = True  # the CD loops Chopper.wav

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.meshes, self.images, found = self._assets()
        self.source = "Chap12/Data" if found else "built-in assets"
        self.seed = 0
        self.upright = False
        self._reset()

    def _assets(self) -> tuple[dict[str, list[Mesh]], list[U8], bool]:
        files = {"chopper": "chopper.X", "rotor": "Rotor.X", "shadow": "Shadow.X", "backdrop": "backdrop.x"}
        paths = {k: book_file(self.data_dir, 12, f) for k, f in files.items()}
        tex = [book_file(self.data_dir, 12, f) for f in book.TEXTURES]
        if all(p is not None for p in paths.values()) and all(p is not None for p in tex):
            try:
                from .. import load

                meshes = {k: list(load(p).meshes) for k, p in paths.items()}  # type: ignore[arg-type]
                return meshes, [_load_rgb(p) for p in tex], True  # type: ignore[arg-type]
            except Exception:  # a reader problem must not break the demo: use the built-in scene
                pass
        return _builtin_meshes(), builtin_images(), False

    def _reset(self) -> None:
        kinds = [
            # Dust: the CD's smoke (0xFF222222, 1 s, 20 units/s outward), rising and fading beyond the book.
            Kind("SMOKE", accel=(0.0, 6.0, 0.0), drag=0.8, color_ramp=((0.133, 0.133, 0.133, 1.0), (0.0, 0.0, 0.0, 1.0)), size_ramp=(10.0, 18.0)),
            Kind("TREE1"), Kind("TREE2"), Kind("TREE3"), Kind("PEOPLE1"), Kind("PEOPLE2"),
        ]
        axis = (0.0, 1.0, 0.0) if self.upright else None
        looks = {k: Look(self.images[k], blend="alpha", color_key=True, axis=axis) for k in range(1, 6)}
        # Soft depth (beyond the book): the dust fades where it meets the ground instead of cutting it.
        looks[SMOKE] = Look(self.images[SMOKE], blend="additive", color_key=True, soft_depth=4.0)
        ps = ParticleSystem(4096, kinds, dt=1 / 60, looks=looks)
        pos, size, kind = bystanders(self.seed)
        ps.pool.add(kind, pos, size=size, life=0.0)
        self.wash = Emitter([SMOKE], rate=1000 / 66, shape=RingShape(2.0, (0.0, -(HEIGHT - 5.0), 0.0)), direction=None,
                            speed=(20.0, 20.0), life=(1.0, 1.0), size=(10.0, 10.0), seed=self.seed + 1)
        ps.emitters.append(self.wash)
        ps.behaviours.append(Proximity(PEOPLE1, PEOPLE2, DUCK_RADIUS, point=self.chopper_position))
        ps.apply_behaviours()
        self.system = ps

    @staticmethod
    def chopper_position(t: float) -> NDArray[np.float64]:
        return book.chopper_position(t * 1000.0, (0.0, HEIGHT, 0.0))

    def on_key(self, key: str) -> None:
        if key == "m":
            self.method = METHODS[(METHODS.index(self.method) + 1) % len(METHODS)]
        elif key == "u":
            self.upright = not self.upright
            for k in range(TREE1, PEOPLE2 + 1):
                self.system.looks[k].axis = (0.0, 1.0, 0.0) if self.upright else None

    def _advance(self, t: float) -> None:
        if t + 1e-9 < self.system.time:
            self._reset()   # time went backwards: replay from the start (deterministic)
        while self.system.time + self.system.dt <= t + 1e-9:
            self.wash.attach(mat4.translation(self.chopper_position(self.system.time)))  # the wash follows the chopper
            self.system.step()

    def snapshot(self, t: float) -> Snapshot:
        self._advance(t)
        p = self.chopper_position(t)
        rot = t * 1000.0 / 5000.0
        body = mat4.rotation_z(-0.0872) @ mat4.rotation_y(rot) @ mat4.translation(p)
        rotor = mat4.rotation_y(t * 1000.0 / 10.0) @ mat4.rotation_z(-0.1744) @ mat4.rotation_y(rot) @ mat4.translation(p)
        shadow = mat4.rotation_y(rot) @ mat4.translation((p[0], 0.5, p[2]))
        d = [Drawable(m) for m in self.meshes["backdrop"]]
        d += [Drawable(m, world=shadow) for m in self.meshes["shadow"]]
        d += [Drawable(m, world=body) for m in self.meshes["chopper"]]
        d += [Drawable(m, world=rotor) for m in self.meshes["rotor"]]
        cam = Camera(eye=np.array([p[0], 80.0, p[2] - 150.0]), target=np.array([p[0], 0.0, p[2]]), near=1.0, far=10000.0)
        # Trees and people first, then the additive dust (the CD's order).
        batches = self.system.batches(self.method, order=[TREE1, TREE2, TREE3, PEOPLE1, PEOPLE2, SMOKE])
        ducking = int((self.system.pool.live("kind") == PEOPLE2).sum())
        text = f"{self.method}: {self.system.pool.count} particles, {ducking} ducking"
        return Snapshot(d, cam, background=(0.0, 0.0, 64 / 255), light_direction=np.array([0.0, -1.0, 0.0]), particles=batches, text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        pool = self.system.pool
        return {"chopper": self.chopper_position(t), "particles": np.array(pool.count),
                "ducking": np.array(int((pool.live("kind") == PEOPLE2).sum()))}

    def audio_track(self) -> Path | None:
        return book_file(self.data_dir, 12, "chopper.wav")


@register
class ParticlesDemo(_ChopperDemo):
    name = "particles"
    title = "Particles (ch. 12): billboards built on the CPU"
    description = "The Apache buzzes the bystanders: trees, ducking people and rotor dust as camera-facing quads built from the view matrix."
    method = "cpu"


@register
class ParticlesVSDemo(_ChopperDemo):
    name = "particlesvs"
    title = "ParticlesVS (ch. 12): billboards built in the vertex shader"
    description = "The same scene with every particle drawn by one instanced draw per type (quads built in the vertex shader)."
    method = "instanced"
