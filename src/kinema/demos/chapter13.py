"""Chapter 13's demos: ``cloth`` (the superhero's fluttering cape, or a walking character's cape) and
``softbody`` (the bouncing chest). GL-free: they build :class:`~kinema.scene.Snapshot` objects.

``cloth`` on the CD data (``Chap13/Data/hero.X``, ``cape.X`` with its ClothMasses): the hero flies a
circle of radius 1024 at 1 rad/s (spec §4.2); the cape's collar (mass 0 in the file) follows him.
kinema's solver (default) runs XPBD in real time with real gravity and air drag in the model's
units (the hero is 928 units long: 1 m = :data:`HERO_UNITS_PER_M` units) and an updraft of wind;
key ``b`` switches to the book's model, constants and 4× time (``SetForces(-0.05, g, (0,20,0))``,
``ProcessForces(Elapsed·4)``, the ground plane). Key ``c`` (or no CD data) shows the built-in
character walking a circle with a cape pinned to its chest and clavicle bones, colliding with its
bone capsules. Keys: ``w`` wind on/off, ``h`` hit (a gust on the cape), ``r`` reset.

``softbody``: ``chest.x`` (the CD lacks ``karatemaster.x``: the built-in character, scaled to the
book's dojo, stands in) through the CD demo's 4-second cycle (spec §4.3): he steps in and turns,
stops at 1.5 s and the chest bounces. kinema's solver (default) simulates the chest in world space
on zero-length springs to its moving rest shape, so the bounce comes from the stop itself; ``b``
runs the book's ``SetForces → Revert(0.3) → ProcessForces(Elapsed·4)``. Keys: ``h`` hit, ``r``
reset, ``b`` solver. The sound track is the cycle's ``yah.wav`` at 1.0 s and ``hit.wav`` at 1.5 s.
"""

from __future__ import annotations

import math
import tempfile
import wave
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..assets import character, ground
from ..math import mat4
from ..physics.cloth import Cloth, SoftBody, grid_mesh
from ..physics.cloth_scene import BonePins, bone_capsules, cloth_drawable, cloth_from_scene_mesh, two_sided
from ..scene import Camera, Drawable, Material, Mesh, Snapshot
from . import Demo, book_file, register

__all__ = ["ClothDemo", "SoftBodyDemo", "HERO_UNITS_PER_M", "FRAME"]

F64 = NDArray[np.float64]

#: The demos advance in fixed frames of this length (s), whatever the caller's frame rate.
FRAME = 1.0 / 60.0
#: hero.X is 928 units from head to toe: a 1.8 m hero.
HERO_UNITS_PER_M = 928.0 / 1.8
AIR_DENSITY = 1.2  # kg/m³
HEADWIND = 9.0     # m/s: the air stream the flying hero's cape trails in (kinema's solver)
#: hero.X's torso as a capsule (model units): the cape rests on his back instead of passing through.
HERO_TORSO = ((0.0, -45.0, -260.0), (0.0, -45.0, 160.0), 60.0)


def _load(path: Path | None):
    if path is None:
        return None
    try:
        from .. import load

        s = load(path)
        return s if s.meshes else None
    except Exception:  # a broken CD file must not break the demo: use the built-in assets
        return None


def _backdrop(image_path: Path | None, centre, right, up, half: tuple[float, float]) -> Drawable | None:
    """The book's full-screen backdrop as a self-lit textured quad behind the scene."""
    if image_path is None:
        return None
    c, r, u = (np.asarray(v, float) for v in (centre, right, up))
    pos = np.array([c - r * half[0] + u * half[1], c + r * half[0] + u * half[1], c + r * half[0] - u * half[1], c - r * half[0] - u * half[1]])
    mat = Material("Backdrop", (0.0, 0.0, 0.0, 1.0), 0.0, (0, 0, 0), emissive=(1.0, 1.0, 1.0), texture=image_path.name, texture_path=image_path)
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    mesh = Mesh("Backdrop", pos, [4, 4], [0, 1, 2, 3, 3, 2, 1, 0], None, [mat], uvs=uv)
    return Drawable(mesh)


class _FixedFrames(Demo):
    """Demos that advance in whole :data:`FRAME` steps (``_frame``), rebuilt (``_build``) when time goes back."""

    def _build(self) -> None:
        raise NotImplementedError

    def _frame(self) -> None:
        raise NotImplementedError

    def _advance_to(self, t: float) -> None:
        if t < self._t - 1e-9:
            self._build()
        target = int(t / FRAME + 1e-9)
        while self._frames < target:
            self._frames += 1
            self._frame()
        self._t = t


# -- the cloth demo's two scenes ------------------------------------------------------------------
class _HeroCape:
    """The CD scene: hero.X flying a circle, cape.X pinned by its ClothMasses."""

    def __init__(self, hero, cape, data_dir: Path | None, solver: str) -> None:
        self.hero, self.cape_scene, self.solver = hero, cape, solver
        self.mesh2 = two_sided(cape.meshes[0])
        self.backdrop = _backdrop(book_file(data_dir, 13, "sky.bmp"), (0, 200, 6000), (1, 0, 0), (0, 1, 0), (6400, 4800))
        self.wind_on = True
        self.reset()

    def reset(self) -> None:
        U = HERO_UNITS_PER_M
        if self.solver == "book":
            self.cloth = cloth_from_scene_mesh(self.cape_scene, solver="book", weld_tolerance=None)
        else:
            n = self.cape_scene.meshes[0].n_vertices
            self.cloth = cloth_from_scene_mesh(
                self.cape_scene, springs="edges+cross", weld_tolerance=None, dt=FRAME, substeps=8, iterations=2,
                gravity=(0.0, -9.81 * U, 0.0), damping=0.2, drag=0.5 * AIR_DENSITY / U**3 * 1.0, mass=0.8 / n,
                thickness=4.0, friction=0.5, kinetic_friction=0.4)
            self.cloth.set_stiffness(np.inf, kind=0)
            self.cloth.set_stiffness(0.8 / n * 4000.0, kind=1)  # soft bending: it creases, does not fold flat
            self.cloth.colliders.add_plane((0, 1, 0), 0.0)
        if self.solver == "book":
            self.cloth.colliders.add_plane((0, 1, 0), 0.0)
        self.frames = 0
        self._first = True
        if self.solver != "book":  # on the hero from the first picture (t = 0 draws before any step)
            self.cloth.transform = self.placement(0.0)
            self.cloth.place()

    def placement(self, t: float) -> F64:
        a = t  # Angle = t_ms / 1000
        return mat4.rotation_y(-a + 3.14) @ mat4.translation((math.cos(a) * 1024.0, 1.0, math.sin(a) * 1024.0))

    def wind(self, t: float) -> F64:
        if not self.wind_on:
            return np.zeros(3)
        if self.solver == "book":
            return np.array([0.0, 20.0, 0.0])
        # the air stream of a fast flight (he flies faster than the screen circle shows) with gusts
        M = self.placement(t)
        back = M[2, :3]  # model +Z (head to feet) in world
        side = M[0, :3]
        g = math.sin(2.3 * t) * math.sin(0.7 * t + 1.0)
        air = back * HEADWIND + np.array([0.0, 2.5 * g, 0.0]) + side * 1.5 * math.sin(1.7 * t)
        return air * HERO_UNITS_PER_M

    def frame(self, t: float) -> None:
        M = self.placement(t)
        c = self.cloth
        if self.solver == "book":
            c.set_forces(-0.05, (0.0, -9.8, 0.0), self.wind(t) if self.wind_on else None, M, self._first)
            c.process_forces(FRAME * 4.0)
            c.process_collisions(c.colliders, None)
            from ..physics import cloth_kernels as K

            K.vertex_normals(c.x, c.faces, c.normals)
        else:
            c.transform = M
            a, b, r = HERO_TORSO
            c.capsules = np.r_[mat4.transform_points(np.array([a, b]), M).reshape(-1), r][None]
            if self._first:
                c.place()
            c.config.wind = tuple(self.wind(t))
            c.step(1)
        self._first = False

    def hit(self) -> None:
        free = ~self.cloth.pinned
        kick = np.array([0.0, 60.0, 0.0]) if self.solver == "book" else np.array([0.0, 6.0, 0.0]) * HERO_UNITS_PER_M
        self.cloth.v[free] += kick

    def drawables(self, t: float) -> list[Drawable]:
        M = self.placement(t)
        out = [Drawable(m, world=self.hero.mesh_world(m) @ M) for m in self.hero.meshes]
        out.append(cloth_drawable(self.cloth, self.mesh2))
        if self.backdrop is not None:
            out.insert(0, self.backdrop)
        return out

    def camera(self, t: float, follow: bool = False) -> Camera:
        if follow:
            p = self.placement(t)[3, :3]
            return Camera(eye=p * 1.9 + [0.0, 900.0, 0.0], target=p, near=10.0, far=20000.0)
        return Camera(eye=(0.0, 200.0, -3000.0), target=(0.0, 0.0, 0.0), near=10.0, far=20000.0)


class _WalkerCape:
    """The built-in character walking a circle of radius 2.5 m, a cape pinned to its chest and clavicles,
    colliding with its bone capsules and the ground."""

    RADIUS = 2.5
    SPEED = 1.25  # m/s, the built-in walk's pace

    def __init__(self) -> None:
        from ..anim import SceneAnimator
        from ..physics.ragdoll import RagdollTemplate

        self.scene = character()
        self.animator = SceneAnimator(self.scene, warn=False)
        self.template = RagdollTemplate.from_scene(self.scene, shape="capsule")
        g = ground(size=10.0, tiles=10)
        self.ground = [Drawable(m, world=g.mesh_world(m)) for m in g.meshes]
        pos, faces = grid_mesh(8, 14, (0.46, 0.95), plane="xy")
        self.rest_positions = pos + [-0.23, 1.47, 0.0]
        self.faces = faces
        uv = np.stack([pos[:, 0] / 0.46, -pos[:, 1] / 0.95], axis=1)
        mat = Material("Cape", (0.75, 0.08, 0.08, 1.0), 0.0, (0, 0, 0))
        self.mesh2 = two_sided(Mesh("Cape", self.rest_positions, np.full(len(faces), 3), faces.reshape(-1), None, [mat], uvs=uv))
        self.wind_on = False
        self.reset()

    def placement(self, t: float) -> F64:
        a = self.SPEED * t / self.RADIUS
        return mat4.rotation_y(math.pi - a) @ mat4.translation((self.RADIUS * math.cos(a), 0.0, self.RADIUS * math.sin(a)))

    def pose_model(self, t: float) -> F64:
        from ..physics.ragdoll import rigid

        return self.scene.frames.model(rigid(self.animator.evaluate(t, "walk").local))

    def reset(self) -> None:
        model = self.pose_model(0.0)
        M = self.placement(0.0)
        fw = model @ M
        caps0 = bone_capsules(self.template, self.template.body_world(model))
        back = max(float(np.max(c[[2, 5]] + c[6])) for c in caps0 if c[1] > 1.0 or c[4] > 1.0)  # behind the torso
        pts = self.rest_positions + [0.0, 0.0, back + 0.03]
        world = mat4.transform_points(pts, M)
        n = len(pts)
        self.cloth = Cloth.from_arrays(world, self.faces, dt=FRAME, substeps=8, iterations=2, damping=0.3,
                                       drag=0.5 * AIR_DENSITY, mass=0.5 / n, thickness=0.015, friction=0.3, kinetic_friction=0.2)
        self.cloth.set_stiffness(np.inf, kind=0)
        self.cloth.set_stiffness(0.5 / n * 3000.0, kind=1)
        for i in range(9):  # the top row
            self.cloth.set_mass(i, 0.0)
        f = self.scene.frames
        cand = [f.find(nm) for nm in ("Chest", "Neck", "L_Clavicle", "R_Clavicle")]
        self.pins = BonePins.nearest(self.cloth, fw, [c for c in cand if c is not None])
        self.cloth.colliders.add_plane((0, 1, 0), 0.0)
        self.cloth.place()

    def wind(self, t: float) -> F64:
        return np.array([3.0 * math.sin(0.9 * t), 0.0, 3.0 * math.cos(0.9 * t)]) if self.wind_on else np.zeros(3)

    def frame(self, t: float) -> None:
        model = self.pose_model(t)
        M = self.placement(t)
        c = self.cloth
        c.pins = self.pins.pins(model @ M)
        c.capsules = bone_capsules(self.template, self.template.body_world(model, M))
        c.config.wind = tuple(self.wind(t))
        c.step(1)

    def hit(self) -> None:
        free = ~self.cloth.pinned
        rng = np.random.default_rng(self.cloth.clock.steps_taken)
        d = rng.normal(size=3)
        d[1] = abs(d[1]) + 0.5
        self.cloth.v[free] += 3.0 * d / np.linalg.norm(d)

    def drawables(self, t: float) -> list[Drawable]:
        pose = self.animator.evaluate(t, "walk")
        out = list(self.ground)
        out += self.animator.drawables(pose, world=self.placement(t), skinning="cpu")
        out.append(cloth_drawable(self.cloth, self.mesh2))
        return out

    def camera(self, t: float, follow: bool = False) -> Camera:
        if follow:
            p = self.placement(t)[3, :3]
            return Camera(eye=p * 1.8 + [0.0, 1.6, 0.0], target=p + [0.0, 1.0, 0.0], near=0.1, far=100.0)
        return Camera(eye=(0.0, 2.6, -6.5), target=(0.0, 0.9, 0.0), near=0.1, far=100.0)


@register
class ClothDemo(_FixedFrames):
    name = "cloth"
    title = "Cloth: the superhero's cape (chapter 13)"
    chapter = 13
    description = "The hero flies a circle with his cape fluttering (CD hero.X/cape.X); key c: a walking character's cape on its bones."
    duration = 8.0
    keys = {"w": "wind on / off", "h": "hit the cape (a gust)", "r": "reset", "b": "book's solver / kinema's",
            "c": "superhero / walking character", "v": "book's camera / follow camera"}

    def __init__(self, data_dir: Path | None = None, *, solver: str = "kinema", scene: str | None = None) -> None:
        super().__init__(data_dir)
        hero = _load(book_file(self.data_dir, 13, "hero.X"))
        cape = _load(book_file(self.data_dir, 13, "cape.X"))
        self._hero = (hero, cape) if hero is not None and cape is not None else None
        self.solver = solver
        self.which = scene or ("hero" if self._hero else "walker")
        self.follow = False
        self._build()

    def _build(self) -> None:
        if self.which == "hero" and self._hero is not None:
            self.rig = _HeroCape(*self._hero, self.data_dir, "book" if self.solver == "book" else "xpbd")
            self.source = "CD: hero.X, cape.X"
        else:
            self.which = "walker"
            self.rig = _WalkerCape()
            self.source = "built-in character"
        self._t = 0.0
        self._frames = 0

    def _frame(self) -> None:
        self.rig.frame(self._frames * FRAME)

    def snapshot(self, t: float) -> Snapshot:
        self._advance_to(t)
        tt = self._frames * FRAME
        text = f"{'book' if self.solver == 'book' and self.which == 'hero' else 'kinema XPBD'} cloth  wind {'on' if self.rig.wind_on else 'off'}  t={tt:5.2f}s"
        hero = self.which == "hero"
        return Snapshot(self.rig.drawables(tt), self.rig.camera(tt, self.follow), background=(0.35, 0.5, 0.8) if hero else (0.0, 0.0, 0.25),
                        light_direction=np.array([-1.0, 0.1, 1.0]) if hero else np.array([0.3, -1.0, 0.5]),
                        ambient=(0.35, 0.35, 0.35), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"cloth": self.rig.cloth.x.copy()}

    def on_key(self, key: str) -> None:
        if key == "w":
            self.rig.wind_on = not self.rig.wind_on
        elif key == "h":
            self.rig.hit()
        elif key == "r":
            self.rig.reset()
        elif key == "b":
            self.solver = "kinema" if self.solver == "book" else "book"
            t, f = self._t, self._frames
            self._build()
            self._t, self._frames = t, f
        elif key == "v":
            self.follow = not self.follow
        elif key == "c" and self._hero is not None:
            self.which = "walker" if self.which == "hero" else "hero"
            t, f = self._t, self._frames
            self._build()
            self._t, self._frames = t, f


# -- the soft-body demo ------------------------------------------------------------------------------
#: The CD demo's cycle (ms): (start, z, yaw, transform_all, gravity_y) per phase (spec §4.3).
CYCLE_MS = 4000.0
BODY_HEIGHT = 7.1  # the built-in character scaled to the dojo's units (chest.x sits at y 4.9-5.7)


def cycle_state(c_ms: float) -> tuple[float, float, bool, float]:
    """``(z, yaw, transform_all, gravity_y)`` at ``c_ms`` milliseconds into the 4-second cycle."""
    if c_ms < 1000.0:
        return 10.0, -1.57, True, 0.0
    if c_ms < 1500.0:
        return 10.0 - (c_ms - 1000.0) / 50.0, -1.57 + (c_ms - 1000.0) * 0.00314, True, -0.1
    if c_ms < 3000.0:
        return 0.0, 0.0, False, 0.0
    return (c_ms - 3000.0) / 100.0, -(c_ms - 3000.0) * 0.00157, True, 0.0


def _builtin_chest() -> Mesh:
    """A rounded pad where chest.x would sit: the front half of a squashed sphere, its rim pinned by the caller."""
    nu, nv = 12, 8
    th = np.linspace(0.0, math.pi, nv + 1)
    ph = np.linspace(0.0, math.pi, nu + 1)
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    x = 0.45 * np.cos(pp) * np.sin(tt)
    y = 0.38 * np.cos(tt)
    z = -0.35 * np.sin(pp) * np.sin(tt)
    pos = np.stack([x.ravel() - 0.48, y.ravel() + 5.3, z.ravel() - 0.6], axis=1)
    faces = []
    for i in range(nv):
        for j in range(nu):
            a, b = i * (nu + 1) + j, i * (nu + 1) + j + 1
            faces += [[a, b + nu + 1, b], [a, a + nu + 1, b + nu + 1]]
    mat = Material("Chest", (0.85, 0.65, 0.5, 1.0), 0.0, (0, 0, 0))
    return Mesh("Chest", pos, np.full(len(faces), 3), np.array(faces).reshape(-1), None, [mat])


@register
class SoftBodyDemo(_FixedFrames):
    name = "softbody"
    title = "Soft body: the bouncing chest (chapter 13)"
    chapter = 13
    description = "A fighter steps in, turns and stops; his soft chest (CD chest.x) bounces and springs back."
    duration = 8.0
    keys = {"h": "hit the chest", "r": "reset", "b": "book's solver / kinema's"}

    def __init__(self, data_dir: Path | None = None, *, solver: str = "kinema") -> None:
        super().__init__(data_dir)
        from ..anim import SceneAnimator

        self.solver = solver
        self.chest_scene = _load(book_file(self.data_dir, 13, "chest.x"))
        self.body = character()
        self.animator = SceneAnimator(self.body, warn=False)
        lo, hi = self.body.bounds()
        self.body_scale = BODY_HEIGHT / float(hi[1] - lo[1])
        self.source = "CD: chest.x on the built-in character" if self.chest_scene is not None else "built-in character and chest"
        self.backdrop = _backdrop(book_file(self.data_dir, 13, "dojo.bmp"), (0, 6, 14), (1, 0, 0), (0, 1, 0), (11.5, 8.6))
        self._build()

    def _chest_mesh(self) -> Mesh:
        return self.chest_scene.meshes[0] if self.chest_scene is not None else _builtin_chest()

    def _build(self) -> None:
        mesh = self._chest_mesh()
        self.mesh = mesh
        if self.solver == "book":
            if self.chest_scene is not None:
                self.chest = cloth_from_scene_mesh(self.chest_scene, cls=SoftBody, solver="book", weld_tolerance=None, stiffness=0.3)
            else:
                self.chest = SoftBody.from_arrays(mesh.positions, mesh.triangles, springs="edges", solver="book", stiffness=0.3)
        else:
            kw = dict(springs="edges+cross", weld_tolerance=1e-4, dt=FRAME, substeps=8, iterations=2, gravity=(0.0, -9.81 * 3.9, 0.0),
                      damping=1.5, mass=1.0, shape_stiffness=900.0, thickness=0.0)
            if self.chest_scene is not None:
                self.chest = cloth_from_scene_mesh(self.chest_scene, cls=SoftBody, **kw)
            else:
                kw.pop("weld_tolerance")
                self.chest = SoftBody.from_arrays(mesh.positions, mesh.triangles, **kw)
            self.chest.set_stiffness(5000.0, kind=0)
            self.chest.set_stiffness(500.0, kind=1)
        if self.chest_scene is None:  # the built-in pad: its rim is attached to the body
            rim = np.abs(self.chest.x0[:, 2] + 0.6) < 0.02
            for i in np.flatnonzero(rim):
                self.chest.set_mass(int(i), 0.0)
        self._t = 0.0
        self._frames = 0
        self._cycle = 0.0
        self._z, self._yaw = cycle_state(0.0)[:2]

    def body_transform(self, z: float, yaw: float) -> F64:
        return mat4.rotation_y(yaw) @ mat4.translation((0.0, 0.0, z))

    def _frame(self) -> None:
        if self._cycle >= CYCLE_MS:
            self._cycle = 0.0
        if self._cycle == 0.0:
            self.chest.reset()
        z, yaw, all_points, gy = cycle_state(self._cycle)
        R = mat4.rotation_y(yaw)
        c = self.chest
        if self.solver == "book":
            c.set_forces(-0.05, (0.0, gy, 0.0), None, R, all_points)
            c.revert(0.3, R)
            c.process_forces(FRAME * 4.0)
            from ..physics import cloth_kernels as K

            K.vertex_normals(c.x, c.faces, c.normals)
        else:
            c.transform = self.body_transform(z, yaw)
            if self._cycle == 0.0:
                c.place()
            c.step(1)
        self._z, self._yaw = z, yaw
        self._cycle += FRAME * 1000.0


    def snapshot(self, t: float) -> Snapshot:
        self._advance_to(t)
        z, yaw = self._z, self._yaw
        body_world = mat4.scaling(np.full(3, self.body_scale)) @ self.body_transform(z, yaw)
        out = [] if self.backdrop is None else [self.backdrop]
        out += self.animator.drawables(self.animator.rest_pose(), world=body_world, skinning="cpu")
        chest_world = mat4.translation((0.0, 0.0, z)) if self.solver == "book" else None
        out.append(cloth_drawable(self.chest, self.mesh, chest_world))
        text = f"{'book Revert(0.3)' if self.solver == 'book' else 'kinema XPBD shape springs'}  cycle {self._cycle / 1000.0:4.2f}s"
        return Snapshot(out, Camera(eye=(0.0, 6.0, -8.0), target=(0.0, 6.0, 0.0), near=0.1, far=100.0), background=(0.2, 0.15, 0.1),
                        light_direction=np.array([0.0, -0.5, 1.0]), ambient=(0.4, 0.4, 0.4), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"chest": self.chest.x.copy()}

    def on_key(self, key: str) -> None:
        if key == "h":
            free = ~self.chest.pinned
            self.chest.v[free] += np.array([0.0, 0.5, 6.0]) * (1.0 if self.solver != "book" else 0.1)
        elif key == "r":
            self._cycle = 0.0
        elif key == "b":
            self.solver = "kinema" if self.solver == "book" else "book"
            t, f = self._t, self._frames
            self._build()
            self._t, self._frames = t, f

    def audio_track(self) -> Path | None:
        """The cycle's sounds -- ``yah.wav`` at 1.0 s and ``hit.wav`` at 1.5 s of every 4 s -- mixed
        into one WAV (cached in the temporary folder) for the demo's length."""
        yah, hit = book_file(self.data_dir, 13, "yah.wav"), book_file(self.data_dir, 13, "hit.wav")
        if yah is None or hit is None:
            return None
        try:
            return cycle_track(yah, hit, self.duration)
        except (OSError, wave.Error, ValueError):
            return None


def _read_wav(path: Path) -> tuple[NDArray[np.float64], int]:
    with wave.open(str(path), "rb") as w:
        rate, width, ch = w.getframerate(), w.getsampwidth(), w.getnchannels()
        raw = w.readframes(w.getnframes())
    if width == 1:
        a = (np.frombuffer(raw, np.uint8).astype(np.float64) - 128.0) / 128.0
    elif width == 2:
        a = np.frombuffer(raw, "<i2").astype(np.float64) / 32768.0
    else:
        raise ValueError(f"{path.name}: {8 * width}-bit PCM is not supported")
    return a.reshape(-1, ch).mean(axis=1), rate


def cycle_track(yah: Path, hit: Path, duration: float) -> Path:
    """Mix ``yah`` at 1.0 s and ``hit`` at 1.5 s of every 4-second cycle into a 16-bit mono WAV."""
    a, ra = _read_wav(yah)
    b, rb = _read_wav(hit)
    rate = max(ra, rb)
    if ra != rate:
        a = np.interp(np.arange(int(len(a) * rate / ra)) * ra / rate, np.arange(len(a)), a)
    if rb != rate:
        b = np.interp(np.arange(int(len(b) * rate / rb)) * rb / rate, np.arange(len(b)), b)
    n = int(duration * rate)
    out = np.zeros(n + max(len(a), len(b)))
    start = 0.0
    while start < duration:
        for snd, at in ((a, 1.0), (b, 1.5)):
            i = int((start + at) * rate)
            if i < n:
                out[i:i + len(snd)] += snd
        start += CYCLE_MS / 1000.0
    pcm = (np.clip(out[:n], -1.0, 1.0) * 32767.0).astype("<i2")
    path = Path(tempfile.gettempdir()) / f"kinema-softbody-{int(duration * 1000)}ms-{rate}.wav"
    tmp = path.with_suffix(".tmp")
    with wave.open(str(tmp), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm.tobytes())
    tmp.replace(path)
    return path
