"""Beyond the book: locomotion -- a blend space by speed, root motion, feet planted by IK on bumpy ground.

The built-in character walks and runs a closed route (``kinema.paths``): its target speed is slow
in the bends and fast on the straights, a 1-D blend space (idle, walk, run; heel strikes
synchronised) gives the pose, the clips' root motion says how far it travels along the route
each step, and two-bone IK puts both feet on the rolling ground (the hips follow the lower foot).
tiny.x (the book's CD, when present) follows on the same route playing its own in-place walk,
its feet planted the same way. Fixed 60 Hz simulation steps, so any moment is reproducible.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..anim import SceneAnimator
from ..anim.blendspace import BlendSpace, Motion
from ..anim.ik import place_feet
from ..anim.locomotion import legs_of
from ..anim.retarget import bind_pose
from ..assets.gaits import GAITS, locomotion_character
from ..assets.props import checker_image
from ..math import mat4
from ..paths.route import Route
from ..paths.segments import BezierPath, StraightPath
from ..scene import Camera, Drawable, Material, Mesh, Snapshot, vertex_normals
from . import Demo, book_file, register

__all__ = ["LocomotionDemo", "ground_height", "route"]

STEP = 1.0 / 60.0
GAIT = {g.name: g for g in GAITS}


def ground_height(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The rolling ground (metres): gentle hills and bumps, 0 at the origin's average."""
    x, z = np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64)
    return 0.22 * np.sin(0.45 * x + 0.3) * np.cos(0.38 * z) + 0.05 * np.sin(1.7 * x + 2.3 * z)


def route() -> Route:
    """A closed loop: two 10 m straights joined by round bends (the character's course)."""
    k = 0.5523  # cubic Bézier quarter circle
    r = 3.0
    segs = [StraightPath((-5, 0, -r), (5, 0, -r))]
    segs.append(BezierPath((5, 0, -r), (5 + k * r, 0, -r), (5 + r, 0, -k * r), (5 + r, 0, 0)))
    segs.append(BezierPath((5 + r, 0, 0), (5 + r, 0, k * r), (5 + k * r, 0, r), (5, 0, r)))
    segs.append(StraightPath((5, 0, r), (-5, 0, r)))
    segs.append(BezierPath((-5, 0, r), (-5 - k * r, 0, r), (-5 - r, 0, k * r), (-5 - r, 0, 0)))
    segs.append(BezierPath((-5 - r, 0, 0), (-5 - r, 0, -k * r), (-5 - k * r, 0, -r), (-5, 0, -r)))
    return Route(segs, name="course")


def _ground_mesh(size: float = 28.0, cells: int = 70) -> Mesh:
    n = cells + 1
    g = np.linspace(-size / 2, size / 2, n)
    xx, zz = np.meshgrid(g, g)
    pos = np.stack([xx.ravel(), ground_height(xx.ravel(), zz.ravel()), zz.ravel()], axis=1)
    uv = np.stack([(xx.ravel() + size / 2) / 8.0, (zz.ravel() + size / 2) / 8.0], axis=1)
    i = (np.arange(cells)[:, None] * n + np.arange(cells)[None, :]).ravel()
    faces = np.stack([i, i + n, i + n + 1, i + 1], axis=1).ravel()  # clockwise from above: front face up
    mat = Material("Ground", (1, 1, 1, 1), 0.0, texture="ground_checker.png", image=checker_image(tiles=8, a=(170, 190, 140), b=(110, 140, 90)))
    mesh = Mesh("Ground", pos, np.full(cells * cells, 4), faces, None, [mat], uvs=uv)
    tris = np.stack([i, i + n, i + n + 1, i, i + n + 1, i + 1], axis=1).reshape(-1, 3)
    mesh.normals = vertex_normals(pos, tris)
    return mesh


@register
class LocomotionDemo(Demo):
    name = "locomotion"
    title = "kinema: locomotion -- blend space by speed, root motion, feet on the ground"
    chapter = 0
    description = ("The built-in character walks and runs a course over rolling ground: a speed blend space with "
                   "synchronised steps, root motion driving it, two-bone IK planting the feet; tiny.x follows.")
    duration = 12.0
    keys = {"i": "foot IK on/off", "f": "follow / overview camera", "s": "slower / faster target speeds"}
    specular = True

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.route = route()
        self.length = float(self.route.arc_lengths.sum())
        scene = locomotion_character()
        self.animator = SceneAnimator(scene, warn=False)
        motions = [Motion(n, GAIT[n].speed, GAIT[n].contacts) for n in ("idle", "walk_forward", "run")]
        self.space = BlendSpace(self.animator, motions, root_motion=True)
        self.legs = legs_of(self.animator)
        self.ground = Drawable(_ground_mesh())
        self.ik = True
        self.follow = True
        pts = self.route.position(np.linspace(0.0, self.length, 241))
        pts[:, 1] = ground_height(pts[:, 0], pts[:, 2]) + 0.03
        self._guides = np.stack([pts[:-1], pts[1:]], axis=1)  # the course, draped on the ground
        self.pace = 1.0
        self.source = "built-in character"
        self.tiny = self._tiny()
        # simulation state per 60 Hz step: (distance, speed, blend phase, tiny's phase, tiny's distance)
        self._steps: list[tuple[float, float, float, float, float]] = [(0.0, 0.0, 0.0, 0.0, -2.5)]
        self._last: dict[str, np.ndarray] = {}

    # -- tiny ---------------------------------------------------------------------------------
    def _tiny(self) -> dict | None:
        path = book_file(self.data_dir, 4, "tiny.x")
        if path is None:
            return None
        import kinema

        scene = kinema.load(path)
        an = SceneAnimator(scene, warn=False)
        bind = bind_pose(scene)
        legs = legs_of(an, forward=(0.0, 0.0, 1.0))
        head = an.skeleton.index("Bip01_Head")
        foot = legs[0].ankle
        height = float(bind[head, 3, 1] - bind[foot, 3, 1])
        scale = 1.5 / height
        # its walk is in place: travel at the stance foot's mean speed (no sliding)
        clip = an.clip()
        ts = np.linspace(0.0, clip.duration, 200, endpoint=False)
        fz = an.evaluate(ts).model[:, foot, 3, 2]
        speed = float((fz.max() - fz.min()) / (clip.duration / 2)) * scale  # stance: half the cycle
        # its model origin is at the hips: the ground is the lowest the skinned feet get in the cycle
        sole = min(float(an.skin(an.evaluate(t), 0, normals=False)[0][:, 1].min()) for t in ts[::25])
        self.source = "built-in character + tiny.x (book CD)"
        return {"animator": an, "legs": legs, "scale": scale, "speed": speed, "period": clip.duration,
                "pelvis": an.skeleton.index("Bip01"), "lift": -sole * scale}

    # -- simulation -----------------------------------------------------------------------------
    def target_speed(self, s: float) -> float:
        """Slow in the bends, fast on the straights (from the route's curvature ahead)."""
        d = self.route.direction(np.array([s, s + 0.8, s + 2.2]))
        bend = 1.0 - float(np.clip(np.min(d[1:] @ d[0]), -1.0, 1.0))
        fast, slow = 3.3 * self.pace, 1.5 * self.pace
        return slow if bend > 0.01 else fast

    def _simulate(self, k: int) -> tuple[float, float, float, float, float]:
        while len(self._steps) <= k:
            s, v, ph, tph, ts = self._steps[-1]
            n = len(self._steps)
            goal = 0.0 if n * STEP < 0.8 else self.target_speed(s)  # stand still a moment, then go
            v = v + (goal - v) * min(1.0, STEP / 0.45)
            ph1 = float(self.space.advance(np.array([ph]), np.array([v]), STEP)[0])
            D = self.space.root_delta(np.array([ph]), np.array([ph1]), np.array([v]))[0]
            s = s + float(-D[3, 2])  # the character travels along its own -Z: root motion drives the route distance
            if self.tiny and n * STEP >= 0.8:
                tph = (tph + STEP / self.tiny["period"]) % 1.0
                ts = ts + STEP * self.tiny["speed"]
            self._steps.append((s, v, ph1, tph, ts))
        return self._steps[k]

    def placement(self, s: float, forward_z: float) -> np.ndarray:
        """World matrix on the route at distance ``s``, facing along it, on the ground."""
        p = self.route.position(np.array([s]))[0]
        d = self.route.direction(np.array([s]))[0]
        # rotation_y(yaw) turns (0, 0, -1) to (-sin, 0, -cos) and (0, 0, 1) to (sin, 0, cos)
        yaw = math.atan2(-d[0], -d[2]) if forward_z < 0 else math.atan2(d[0], d[2])
        p = p.copy()
        p[1] = 0.0
        return mat4.rotation_y(yaw) @ mat4.translation(p)

    # -- Demo API ---------------------------------------------------------------------------------
    def snapshot(self, t: float) -> Snapshot:
        k = max(0, int(round(t / STEP)))
        s, v, ph, tph, ts = self._simulate(k)
        world = self.placement(s, -1.0)
        pose = self.space.pose(np.array([ph]), np.array([v]))
        local, model = pose.local[0], pose.model[0]
        if self.ik:
            local, model, _ = place_feet(self.animator.skeleton, local, model, self.legs, ground_height, world=world,
                                         pelvis=self.animator.skeleton.index("Hips"), soft=0.02)
        hero_pose = self.animator.pose(local)
        drawables = [self.ground] + list(self.animator.drawables(hero_pose, world=world, skinning="gpu"))
        rec = {"model": hero_pose.model @ world, "root": world, "speed": np.array([v]), "distance": np.array([s]),
               "weights": self.space.weights(np.array([v]))[0]}
        if self.tiny is not None:
            tn = self.tiny
            an = tn["animator"]
            tw = mat4.scaling([tn["scale"]] * 3) @ self.placement(ts % self.length, 1.0) @ mat4.translation([0.0, tn["lift"], 0.0])
            tp = an.evaluate(np.array([tph * tn["period"]]))
            tl, tm = tp.local[0], tp.model[0]
            if self.ik:
                tl, tm, _ = place_feet(an.skeleton, tl, tm, tn["legs"], ground_height, world=tw, pelvis=tn["pelvis"], soft=0.02)
            drawables += list(an.drawables(an.pose(tl), world=tw, skinning="gpu"))
            rec["tiny_model"] = tm @ tw
        seg = self._guides
        self._last = rec
        return Snapshot(drawables, self.camera(world), background=(0.55, 0.68, 0.85), light_direction=np.array([-0.4, -1.0, 0.45]),
                        ambient=(0.45, 0.45, 0.48), guides=seg, guide_color=(0.9, 0.5, 0.1),
                        text=f"speed {v:4.2f} m/s   IK {'on' if self.ik else 'off'}")

    def camera(self, world: np.ndarray) -> Camera:
        if self.follow:
            p = world[3, :3] + np.array([0.0, 0.8, 0.0])
            return Camera(eye=p + np.array([2.6, 1.4, -3.4]), target=p, near=0.1, far=80.0)
        return Camera(eye=np.array([2.0, 9.0, -15.0]), target=np.array([0.0, 0.0, 0.0]), near=0.5, far=80.0)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        return dict(self._last)

    def on_key(self, key: str) -> None:
        if key == "i":
            self.ik = not self.ik
        elif key == "f":
            self.follow = not self.follow
        elif key == "s":
            self.pace = 0.6 if self.pace == 1.0 else 1.0
