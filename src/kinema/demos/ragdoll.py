"""Chapter 7's Ragdoll demo: a character dropped with a spin through 15 spheres onto the ground.

The CD's ``Chap07/Data/ragdoll.x`` (the wooden dummy, 6.7 units tall, scaled to 1.8 m) when
present, else the built-in character. The book's scene -- drop from 20 units, spheres with
centres in [-10, 9] × [0, 19] × [-10, 9] and radii 1-5, camera at ``root + (0, 10, -20)`` -- is kept
in proportion to the doll (one book unit = 1.8 / 6.7 m). Key ``r`` re-throws with new spheres,
``b`` switches to the book's solver (12× inertia, backwards world inertia, position snapping:
watch limbs sink into the floor) and back, ``k`` shows the physics boxes instead of the skin,
``a`` (characters with an animation set, such as the built-in one) lets the character walk and
go limp mid-stride: the rag doll starts from the animated pose with its velocities.
GL-free: it builds :class:`~kinema.scene.Snapshot` objects; ``poses(t)`` gives the body and frame
matrices for headless runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..assets import character, ground
from ..math import mat4
from ..physics import World, WorldConfig
from ..physics.book import BookRagdoll
from ..physics.ragdoll import Ragdoll, RagdollTemplate
from ..scene import Camera, Drawable, Material, Mesh, Scene, Snapshot
from . import Demo, book_file, register

__all__ = ["RagdollDemo", "demo_world", "BOOK_DOLL_HEIGHT", "DOLL_HEIGHT"]

F64 = NDArray[np.float64]

#: Height of ragdoll.x in its own units (measured: y from -0.04 to 6.65).
BOOK_DOLL_HEIGHT = 6.70
#: The height kinema gives a doll (m).
DOLL_HEIGHT = 1.8
#: Metres per book-scene unit, so the book's scene keeps its proportions to the doll.
BOOK_UNIT = DOLL_HEIGHT / BOOK_DOLL_HEIGHT
#: The demo's physics settings (the fixed step and its substeps; see WorldConfig).
DEMO_CONFIG = dict(dt=1.0 / 60.0, substeps=16, iterations=2, velocity_iterations=4,
                   linear_damping=0.05, angular_damping=0.3)
SPIN = 3.0  # rad/s about the doll's X axis at the drop (the book: L = (1, 0, 0) with its inertia)


def book_spheres(seed: int, count: int = 15) -> F64:
    """The book's random spheres ``(count, 4)`` in book units: integer centres, radius 1..5."""
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 20, count) - 10
    y = rng.integers(0, 20, count)
    z = rng.integers(0, 20, count) - 10
    r = rng.integers(0, 5, count) + 1
    return np.stack([x, y, z, r], axis=1).astype(np.float64)


def load_doll(data_dir: Path | None) -> tuple[Scene, float, str]:
    """``(scene, metres per model unit, source)``: ragdoll.x when present, else the built-in character."""
    path = book_file(data_dir, 7, "ragdoll.x")
    if path is not None:
        try:
            from .. import load

            scene = load(path)
            if any(m.is_skinned for m in scene.meshes):
                lo, hi = scene.bounds()
                return scene, DOLL_HEIGHT / float(hi[1] - lo[1]), str(path)
        except Exception:  # a reader problem must not break the demo: use the built-in doll
            pass
    return character(), 1.0, "built-in character"


def demo_world(template: RagdollTemplate, seed: int = 0, *, config: dict | None = None,
               height_units: float = 20.0, spin: float = SPIN) -> tuple[World, Ragdoll, F64]:
    """The demo scene in metres: ground, the book's 15 spheres for ``seed``, the doll dropped with a spin.

    Returns ``(world, ragdoll, spheres (15, 4) in metres)``.
    """
    cfg = WorldConfig(**{**DEMO_CONFIG, **(config or {})})
    world = World(cfg)
    world.add_plane((0.0, 1.0, 0.0), 0.0, restitution=0.3, friction=0.7)
    spheres = book_spheres(seed) * BOOK_UNIT
    for s in spheres:
        world.add_sphere(s[:3], s[3], restitution=0.4, friction=0.5)
    placement = mat4.translation([0.0, height_units * BOOK_UNIT, 0.0])
    doll = Ragdoll(world, template, template.rest_model, placement, restitution=0.3, friction=0.7)
    b = world.bodies
    idx = doll.bodies
    com = np.average(b.x[idx], axis=0, weights=1.0 / b.inv_mass[idx])
    w = np.array([spin, 0.0, 0.0])
    b.w[idx] = w
    b.v[idx] = np.cross(w, b.x[idx] - com)
    return world, doll, spheres


def _uv_sphere(nu: int = 20, nv: int = 12) -> Mesh:
    th = np.linspace(0, math.pi, nv + 1)
    ph = np.linspace(0, 2 * math.pi, nu + 1)
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(nv):
        for j in range(nu):
            a, b = i * (nu + 1) + j, i * (nu + 1) + j + 1
            f = [a, b, b + nu + 1, a + nu + 1]
            v = n[f]
            c = np.cross(v[1] - v[0], v[2] - v[0])
            if np.linalg.norm(c) < 1e-12:
                c = np.cross(v[2] - v[0], v[3] - v[0])
            faces.append(f if np.dot(c, v.mean(0)) > 0 else f[::-1])
    uv = np.stack([pp.ravel() / (2 * math.pi), tt.ravel() / math.pi], axis=1)
    mat = Material("Sphere", (0.85, 0.55, 0.25, 1.0), 20.0, (0.3, 0.3, 0.3))
    return Mesh("UnitSphere", n, np.full(len(faces), 4), np.concatenate(faces), None, [mat], normals=n, uvs=uv)


def _unit_cube() -> Mesh:
    pos, nrm, faces = [], [], []
    for axis in range(3):
        for s in (-1.0, 1.0):
            nvec = np.zeros(3)
            nvec[axis] = s
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            w = np.cross(nvec, u)
            quad = [0.5 * (nvec + a * u + b * w) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            base = len(pos)
            f = [base, base + 1, base + 2, base + 3]
            c = np.cross(quad[1] - quad[0], quad[2] - quad[0])
            faces.append(f if np.dot(c, nvec) > 0 else f[::-1])
            pos += quad
            nrm += [nvec] * 4
    mat = Material("Body", (0.9, 0.8, 0.4, 1.0), 10.0, (0.2, 0.2, 0.2))
    return Mesh("UnitCube", np.array(pos), np.full(6, 4), np.concatenate(faces), None, [mat], normals=np.array(nrm))


def _local_of(scene: Scene, model: F64) -> F64:
    out = model.copy()
    for f, p in enumerate(scene.frames.parents):
        if p >= 0:
            out[f] = model[f] @ mat4.inverse(model[p])
    return out


@register
class RagdollDemo(Demo):
    name = "ragdoll"
    title = "Rag doll animation (chapter 7)"
    chapter = 7
    description = "A skinned character dropped with a spin through 15 random spheres onto the ground; kinema's XPBD rag doll (key b: the book's solver)."
    duration = 10.0
    keys = {"r": "re-throw (new spheres)", "b": "book's solver / kinema's", "k": "physics boxes / skinned mesh",
            "a": "drop / walk, then go limp (animation to rag doll)", "s": "shoot: an impulse on a random bone"}
    walk_time = 1.2   # seconds of walking before the switch to rag doll (key a)
    walk_speed = 1.25  # m/s, the built-in walk cycle's pace

    def __init__(self, data_dir: Path | None = None, *, seed: int = 0, solver: str = "kinema", shape: str = "box") -> None:
        super().__init__(data_dir)
        self.scene, self.scale, self.source = load_doll(self.data_dir)
        self.template = RagdollTemplate.from_scene(self.scene, scale=self.scale, shape=shape)
        self.seed = seed
        self.solver = solver
        self.show_boxes = False
        self._shots = 0
        self._cam_yaw = 0.0
        self._animator = None
        try:
            from ..anim import SceneAnimator

            self._animator = SceneAnimator(self.scene, warn=False)
        except ImportError:  # pragma: no cover - kinema.anim is part of kinema
            pass
        self._sphere_mesh = self._load_sphere_mesh()
        self._cube = _unit_cube()
        g = ground(size=40.0, tiles=20)
        self._ground = [Drawable(m, world=g.mesh_world(m)) for m in g.meshes]
        self._t = 0.0
        self.start = "drop"
        self._walk_set = None
        if self._animator is not None and self.scene.animation_sets:
            names = [a.name for a in self.scene.animation_sets]
            self._walk_set = "walk" if "walk" in names else names[0]
        self._throw()

    def _load_sphere_mesh(self) -> Mesh:
        path = book_file(self.data_dir, 7, "Sphere.x")
        if path is not None:
            try:
                from .. import load

                s = load(path)
                if s.meshes:
                    m = s.meshes[0]
                    lo, hi = m.bounds()
                    r = float(np.max(np.abs(np.r_[lo, hi])))
                    if r > 0:
                        m.positions = m.positions / r  # unit radius
                        return m
            except Exception:
                pass
        return _uv_sphere()

    # -- simulation -----------------------------------------------------------------------------
    def _throw(self, at: float = 0.0) -> None:
        self.world, self.doll, self.spheres = demo_world(self.template, self.seed)
        self.book = None
        if self.solver == "book":
            placement = self.doll.placement
            self.book = BookRagdoll(self.template, self.template.rest_model, placement, root_momentum=(0.0, 0.0, 0.0))
            self.book.w[:] = self.world.bodies.w[self.doll.bodies]
            self.book.v[:] = self.world.bodies.v[self.doll.bodies]
            for i in range(len(self.book.mass)):
                iw = np.linalg.inv(self.book._inv_world(i))
                self.book.L[i] = iw @ self.book.w[i]
        self._t0 = at  # demo time of the throw
        self._t = at
        self._walking = self.start == "walk" and self._walk_set is not None and self.book is None

    # -- walking, then the switch to rag doll (key a) ----------------------------------------------
    def _walk_placement(self, s: float) -> F64:
        """Where the walking character is ``s`` seconds into the walk: from z = +4 m towards -Z (it faces -Z)."""
        return mat4.translation([0.0, 0.0, 4.0 - self.walk_speed * s])

    def _walk_model(self, s: float) -> F64:
        from ..physics.ragdoll import rigid

        pose = self._animator.evaluate(s, self._walk_set)
        return self.scene.frames.model(rigid(pose.local))

    def _go_limp(self) -> None:
        """Switch from the walk to the rag doll at ``walk_time``: same pose, velocities from the last two poses."""
        dt = self.world.config.dt
        s1 = self.walk_time
        self.doll.set_pose(self._walk_model(s1), self._walk_placement(s1), previous=self._walk_model(s1 - dt),
                           previous_placement=self._walk_placement(s1 - dt), dt=dt)
        self._walking = False

    def _advance_to(self, t: float) -> None:
        """Simulate up to demo time ``t``: whole fixed steps since the throw, so the state at ``t``
        does not depend on how often ``snapshot`` is called (a video and a contact sheet agree)."""
        if t < self._t - 1e-9:  # time went back: start the same throw again
            self._throw(min(t, self._t0))
        if t <= self._t:
            return
        if self.book is not None:
            frame = 1.0 / 60.0  # the book steps once per rendered frame; emulate 60 fps
            n = int((t - self._t0) / frame + 1e-9) - int((self._t - self._t0) / frame + 1e-9)
            for _ in range(n):
                self.book.resolve(frame, colliders=self.world.colliders)
        else:
            dt = self.world.config.dt
            start = self._t0
            if self._walking:
                if t - self._t0 < self.walk_time:
                    self._t = t
                    return
                self._go_limp()
                start = self._t0 + self.walk_time
                self._t = max(self._t, start)
            n = int((t - start) / dt + 1e-9) - int((self._t - start) / dt + 1e-9)
            if n > 0:
                self.world.step(n)
        self._t = t

    def local(self) -> F64:
        if self._walking:
            return _local_of(self.scene, self._walk_model(self._t - self._t0))
        return self.book.local() if self.book is not None else self.doll.local()

    def placement(self) -> F64:
        if self._walking:
            return self._walk_placement(self._t - self._t0)
        return self.doll.placement

    def body_matrices(self) -> F64:
        if self._walking:
            return self.template.body_world(self._walk_model(self._t - self._t0), self._walk_placement(self._t - self._t0))
        return self.book.body_matrices() if self.book is not None else self.doll.body_matrices()

    # -- Demo API --------------------------------------------------------------------------------
    def camera(self) -> Camera:
        """The book's follow camera, ``root + (0, 10, -20)`` units, turned about the root when a
        sphere hides the doll (kept while the view stays clear, so it does not flicker)."""
        root = self.body_matrices()[0, 3, :3]
        offset = np.array([0.0, 10.0, -20.0]) * BOOK_UNIT
        for yaw in [self._cam_yaw] + [math.radians(a) for a in (0, 45, -45, 90, -90, 135, -135, 180)]:
            eye = root + mat4.transform_coords(offset[None], mat4.rotation_y(yaw))[0]
            if self._clear(eye, root):
                self._cam_yaw = yaw
                break
        eye = root + mat4.transform_coords(offset[None], mat4.rotation_y(self._cam_yaw))[0]
        return Camera(eye=eye, target=root, near=0.1, far=200.0)

    def _clear(self, eye: F64, target: F64) -> bool:
        d = target - eye
        t = np.clip(((self.spheres[:, :3] - eye) @ d) / (d @ d), 0.0, 1.0)
        closest = eye + t[:, None] * d
        return bool(np.all(np.linalg.norm(self.spheres[:, :3] - closest, axis=1) > self.spheres[:, 3] + 0.1))

    def snapshot(self, t: float) -> Snapshot:
        self._advance_to(t)
        drawables = list(self._ground)
        for s in self.spheres:
            drawables.append(Drawable(self._sphere_mesh, world=mat4.scaling(np.full(3, s[3])) @ mat4.translation(s[:3])))
        bodies = self.body_matrices()
        if self.show_boxes or self._animator is None:
            for k, shp in enumerate(self.template.shapes):
                size = 2 * np.asarray(shp.dims) if shp.kind == 0 else np.array([2 * shp.dims[0], 2 * (shp.dims[0] + shp.dims[1]), 2 * shp.dims[0]])
                drawables.append(Drawable(self._cube, world=mat4.scaling(size) @ bodies[k]))
        else:
            pose = self._animator.pose(self.local())
            world = mat4.scaling(np.full(3, self.scale)) @ self.placement()  # model units -> metres, placed
            drawables += list(self._animator.drawables(pose, world=world, skinning="cpu"))
        gaps = self.book.joint_gaps() if self.book is not None else self.doll.joint_gaps()
        text = f"{'book' if self.book is not None else 'kinema'} solver  t={t - self._t0:5.2f}s  worst joint gap {1000 * float(gaps.max(initial=0)):.2f} mm"
        return Snapshot(drawables, self.camera(), background=(0.0, 0.0, 0.25), light_direction=np.array([0.3, -1.0, 0.5]),
                        ambient=(0.35, 0.35, 0.35), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return {"bodies": self.body_matrices(), "local": self.local()}

    def on_key(self, key: str) -> None:
        if key == "r":
            self.seed += 1
            self._throw(self._t)
        elif key == "b":
            self.solver = "book" if self.solver == "kinema" else "kinema"
            self._throw(self._t)
        elif key == "k":
            self.show_boxes = not self.show_boxes
        elif key == "s" and self.book is None and not self._walking:
            rng = np.random.default_rng(self._shots)
            self._shots += 1
            k = int(rng.integers(len(self.template)))
            x = self.world.bodies.x[self.doll.bodies[k]]
            direction = rng.normal(size=3)
            direction[1] = abs(direction[1])
            direction /= np.linalg.norm(direction)
            hit = x + rng.normal(0.0, 0.03, 3)
            self.doll.apply_impulse(k, direction * 40.0, hit)  # 40 N·s: a hard kick
        elif key == "a" and self._walk_set is not None:
            self.start = "walk" if self.start == "drop" else "drop"
            self.solver = "kinema"
            self._throw(self._t)
