"""Rag dolls from skinned characters: one body per bone, ball joints at the bones' joint points.

:class:`RagdollTemplate` fits the bodies once from a :class:`kinema.scene.Scene` with a skinned
mesh (spec ch07 §1.14-1.15, with the modern fixes of §5.2.7):

- only vertices a bone really carries count -- skin weight ``>= weight_threshold`` (default 0.5),
  so shared joint-region vertices do not inflate neighbouring boxes (the book takes any weight);
- the body is aligned with the bone (its Y axis from the joint towards the child joints, or the
  principal axis of the vertices), its other axes from the weight-weighted principal axes of the
  vertices around it, and fitted in bind-pose bone space (the skin's offset matrices);
- a box (or capsule) in metres (``scale`` = metres per model unit) with mass from ``density``;
- bones with fewer than ``min_vertices`` such vertices (dummy roots, end sites), and bodies
  lighter than ``min_mass_fraction`` of the doll (fingers), get no body and follow their parent
  rigidly.

:class:`Ragdoll` puts a template into a :class:`~kinema.physics.World` in any pose -- typically
the animated pose at the moment of death -- with velocities from the finite difference of two
poses, so switching from animation to rag doll keeps pose and motion. :meth:`Ragdoll.local`
writes the bodies back into the hierarchy's local matrices (and :meth:`Ragdoll.model` the combined
ones), in model units, so the skinned mesh follows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..math import mat4, quat
from ..scene import Scene
from .shapes import DEFAULT_DENSITY, Shape, box, capsule
from .world import World

__all__ = ["RagdollTemplate", "Ragdoll", "JointLimits", "rigid", "body_velocities", "local_from_bodies"]

F64 = NDArray[np.float64]


def rigid(m: ArrayLike) -> F64:
    """Matrices ``(..., 4, 4)`` with their 3×3 part made a proper rotation (scale removed)."""
    m = np.array(m, dtype=np.float64)
    q = quat.from_matrix(m[..., :3, :3] / np.linalg.norm(m[..., :3, :3], axis=-1, keepdims=True))
    out = mat4.rotation_quaternion(q)
    out[..., 3, :3] = m[..., 3, :3]
    return out


def body_velocities(m0: ArrayLike, m1: ArrayLike, dt: float) -> tuple[F64, F64]:
    """Linear and angular velocity ``(N, 3)`` of rigid row-vector matrices moving ``m0 -> m1`` in ``dt``."""
    m0, m1 = np.asarray(m0, np.float64), np.asarray(m1, np.float64)
    v = (m1[..., 3, :3] - m0[..., 3, :3]) / dt
    q0, q1 = quat.from_matrix(m0), quat.from_matrix(m1)
    dq = quat.canonical(quat.multiply(q1, quat.conjugate(q0)))
    axis, angle = quat.to_axis_angle(dq)
    return v, axis * (angle / dt)[..., None]


@dataclass
class RagdollTemplate:
    """The bodies and joints fitted to one character (see the module docstring).

    Per body ``k``: ``frames[k]`` (the frame it drives), ``shapes[k]`` (metres),
    ``offsets[k]`` -- the body's rigid matrix relative to its frame (row-vector, metres) --,
    ``parent_body[k]`` (nearest ancestor with a body, or -1), ``masses[k]``.
    """

    scene: Scene
    frames: NDArray[np.intp]
    shapes: list[Shape]
    offsets: F64
    parent_body: NDArray[np.intp]
    masses: F64
    scale: float = 1.0
    density: float = DEFAULT_DENSITY
    rest_model: F64 = field(default_factory=lambda: np.zeros((0, 4, 4)))
    names: list[str] = field(default_factory=list)

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        *,
        mesh: int | None = None,
        shape: str = "box",
        scale: float = 1.0,
        density: float = DEFAULT_DENSITY,
        weight_threshold: float = 0.5,
        min_vertices: int = 6,
        min_size: float = 0.02,
        min_mass_fraction: float = 0.01,
    ) -> "RagdollTemplate":
        """Fit bodies to the skinned mesh ``mesh`` (default: the first skinned one) of ``scene``."""
        if shape not in ("box", "capsule"):
            raise InputError(f"rag doll shape {shape!r}", expected="'box' or 'capsule'")
        skinned = [i for i, m in enumerate(scene.meshes) if m.is_skinned]
        if not skinned:
            raise InputError("a rag doll needs a skinned mesh; the scene has none")
        mi = skinned[0] if mesh is None else mesh
        m = scene.meshes[mi]
        if m.skin is None or m.skin.n_bones == 0:
            raise InputError(f"mesh {mi} ({m.name!r}) is not skinned")
        frames_h = scene.frames
        rest = rigid(frames_h.model())
        skin = m.skin
        pos = m.positions
        frames, shapes_, offsets, names = [], [], [], []
        for j, bname in enumerate(skin.bone_names):
            f = frames_h.find(bname)
            if f is None:
                continue
            vi, wt = skin.bone_vertices(j)
            sel = wt >= weight_threshold
            if sel.sum() < min_vertices:
                continue
            p = mat4.transform_points(pos[vi[sel]], skin.offsets[j])  # bind-pose bone space
            wts = wt[sel]
            kids = frames_h.children(f)
            child_pts = np.array([frames_h.local[c, 3, :3] for c in kids]) if len(kids) else np.zeros((0, 3))
            basis = _bone_basis(p, wts, child_pts)
            local = p @ basis.T  # coordinates along (v, u, w)
            lo, hi = local.min(axis=0), local.max(axis=0)
            ext = np.maximum((hi - lo) * scale, min_size)
            centre = ((lo + hi) / 2) @ basis * scale  # frame space, metres
            if shape == "box":
                shp = box(ext)
            else:
                r = max(0.25 * (ext[0] + ext[2]), min_size / 2)
                shp = capsule(r, max(ext[1] / 2 - r, 0.0))
            off = np.eye(4)
            off[:3, :3] = basis  # rows: body axes in frame coordinates
            off[3, :3] = centre
            frames.append(f)
            shapes_.append(shp)
            offsets.append(off)
            names.append(bname)
        if not frames:
            raise InputError("no bone carries enough vertices for a body", expected=f">= {min_vertices} vertices with weight >= {weight_threshold}")
        # very light bodies (fingers, thin spine slabs) would make stiff chains of tiny masses:
        # they get no body and follow their parent bone
        fitted = np.array([sh.mass_inertia(density)[0] for sh in shapes_])
        heavy = fitted >= min_mass_fraction * fitted.sum()
        heavy[int(np.argmin(frames))] = True
        frames = [f for f, k in zip(frames, heavy) if k]
        shapes_ = [x for x, k in zip(shapes_, heavy) if k]
        offsets = [x for x, k in zip(offsets, heavy) if k]
        names = [x for x, k in zip(names, heavy) if k]
        order = np.argsort(frames, kind="stable")  # depth-first: parents before children
        frames_a = np.asarray(frames, np.intp)[order]
        shapes_ = [shapes_[i] for i in order]
        offsets_a = np.stack(offsets)[order]
        names = [names[i] for i in order]
        body_of = {int(f): k for k, f in enumerate(frames_a)}
        parent_body = np.full(len(frames_a), -1, np.intp)
        for k, f in enumerate(frames_a):
            p = int(frames_h.parents[f])
            while p >= 0 and p not in body_of:
                p = int(frames_h.parents[p])
            parent_body[k] = body_of.get(p, -1)
        masses = np.array([s.mass_inertia(density)[0] for s in shapes_])
        return cls(scene, frames_a, shapes_, offsets_a, parent_body, masses, float(scale), density, rest, names)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def mass(self) -> float:
        return float(self.masses.sum())

    def frame_world(self, model: ArrayLike, placement: ArrayLike | None = None) -> F64:
        """Frames' rigid world matrices in metres: model matrices with translations × scale, then ``placement``."""
        w = rigid(model)
        w[..., 3, :3] *= self.scale
        if placement is not None:
            w = w @ np.asarray(placement, np.float64)
        return w

    def body_world(self, model: ArrayLike, placement: ArrayLike | None = None) -> F64:
        """World matrices (metres) of the bodies for a model-space pose ``(F, 4, 4)``."""
        fw = self.frame_world(model, placement)
        return self.offsets @ fw[..., self.frames, :, :]


def _bone_basis(p: F64, w: F64, child_pts: F64) -> F64:
    """Rows ``(v, u, w)``: ``u`` along the bone, ``v, w`` the weighted principal axes across it."""
    u = None
    if len(child_pts):
        dist = np.linalg.norm(child_pts, axis=1)
        mean = child_pts.mean(axis=0)
        if dist.max() > 1e-9 and np.linalg.norm(mean) > 0.25 * dist.max():
            u = mean / np.linalg.norm(mean)
    c = np.average(p, axis=0, weights=w)
    d = p - c
    cov = (d * w[:, None]).T @ d / w.sum()
    if u is None:
        evals, evecs = np.linalg.eigh(cov)
        u = evecs[:, 2] if evals[2] > 1e-12 else np.array([0.0, 1.0, 0.0])
    proj = np.eye(3) - np.outer(u, u)
    evals, evecs = np.linalg.eigh(proj @ cov @ proj)
    v = evecs[:, 2]
    if evals[2] <= 1e-12 or abs(v @ u) > 1e-6:
        helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        v = helper - (helper @ u) * u
    v = v / np.linalg.norm(v)
    ww = np.cross(v, u)
    return np.stack([v, u, ww / np.linalg.norm(ww)])


@dataclass
class JointLimits:
    """Swing half-angle and twist range (rad) of a rag doll joint, from the rest pose; ``None`` = free.

    The defaults are one generic cone for every bone, wide enough for arms hanging from a T-pose
    rest (pass a ``{bone name: JointLimits}`` dict to :class:`Ragdoll` for per-bone ranges)."""

    swing: float | None = 1.8
    twist: tuple[float, float] | None = (-0.8, 0.8)


class Ragdoll:
    """A template's bodies and joints in a world, in a given pose (see the module docstring).

    ``model`` is the character's model-space pose ``(F, 4, 4)`` (model units) and ``placement`` the
    rigid world matrix (metres) the character stands at. With ``previous`` (the pose ``dt`` earlier,
    same placement unless ``previous_placement`` is given) the bodies start with that motion.
    """

    def __init__(
        self,
        world: World,
        template: RagdollTemplate,
        model: ArrayLike | None = None,
        placement: ArrayLike | None = None,
        *,
        previous: ArrayLike | None = None,
        previous_placement: ArrayLike | None = None,
        dt: float | None = None,
        group: int | None = None,
        restitution: float = 0.2,
        friction: float = 0.6,
        limits: JointLimits | dict[str, JointLimits] | None = None,
        joint_compliance: float = 0.0,
    ) -> None:
        self.world = world
        self.template = template
        t = template
        self.group = int(group if group is not None else (world.bodies.group.max(initial=-1) + 1))
        rest_bodies = t.body_world(t.rest_model)
        self.bodies = np.empty(len(t), np.intp)
        for k in range(len(t)):
            self.bodies[k] = world.add_body(
                t.shapes[k], rest_bodies[k, 3, :3], quat.from_matrix(rest_bodies[k]), density=t.density,
                restitution=restitution, friction=friction, group=self.group, name=t.names[k],
            )
        # joints in the rest pose, so limits are measured from it
        rest_frames = t.frame_world(t.rest_model)
        joints = []
        for k in range(len(t)):
            pk = int(t.parent_body[k])
            if pk < 0:
                continue
            lim = limits.get(t.names[k], JointLimits()) if isinstance(limits, dict) else (limits or JointLimits())
            anchor = rest_frames[t.frames[k], 3, :3]
            axis = quat.rotate(quat.from_matrix(rest_bodies[k]), np.array([0.0, 1.0, 0.0]))
            joints.append(world.add_ball_joint(
                int(self.bodies[pk]), int(self.bodies[k]), anchor, axis=axis, swing=lim.swing, twist=lim.twist,
                compliance=joint_compliance,
            ))
        self.joints = np.asarray(joints, np.intp)
        # bones that touch in the rest pose never collide (they would fight their joints)
        for a, b_ in world.touching_pairs(self.bodies):
            world.exclude_pair(a, b_)
        self.placement = np.eye(4) if placement is None else np.asarray(placement, np.float64)
        self._last_model = t.rest_model.copy()
        self.set_pose(t.rest_model if model is None else model, self.placement, previous=previous,
                      previous_placement=previous_placement, dt=dt)

    def set_pose(
        self,
        model: ArrayLike,
        placement: ArrayLike | None = None,
        *,
        previous: ArrayLike | None = None,
        previous_placement: ArrayLike | None = None,
        dt: float | None = None,
    ) -> None:
        """Move the bodies to a model pose (and give them the motion from ``previous`` over ``dt``)."""
        t = self.template
        model = np.asarray(model, np.float64)
        if model.shape != t.rest_model.shape:
            raise InputError(f"pose has shape {model.shape}, the character has {t.rest_model.shape[0]} frames")
        if placement is not None:
            self.placement = np.asarray(placement, np.float64)
        bw = t.body_world(model, self.placement)
        b = self.world.bodies
        idx = self.bodies
        b.x[idx] = bw[:, 3, :3]
        b.q[idx] = quat.from_matrix(bw)
        if previous is not None:
            if not dt or dt <= 0:
                raise InputError("set_pose: a previous pose needs dt > 0")
            pp = self.placement if previous_placement is None else previous_placement
            v, w = body_velocities(t.body_world(np.asarray(previous, np.float64), pp), bw, dt)
            b.v[idx], b.w[idx] = v, w
        else:
            b.v[idx] = 0.0
            b.w[idx] = 0.0
        self._last_model = model.copy()

    def drive_to(self, model: ArrayLike, compliance: float | None = 1e-4) -> None:
        """Soft springs toward the relative joint orientations of a model pose (``None``: off)."""
        t = self.template
        bw = t.body_world(np.asarray(model, np.float64))
        q = quat.from_matrix(bw)
        ks = np.flatnonzero(t.parent_body >= 0)
        rel = quat.multiply(quat.conjugate(q[t.parent_body[ks]]), q[ks])
        self.world.joints.set_drive_targets(rel, self.joints)
        self.world.joints.set_drive_compliance(compliance, self.joints)

    # -- forces (the book leaves "applied forces" to the reader) -----------------------------------
    def body(self, bone: str | int) -> int:
        """World body index of a bone (by name or template index)."""
        k = self.template.names.index(bone) if isinstance(bone, str) else int(bone)
        return int(self.bodies[k])

    def apply_impulse(self, bone: str | int, impulse: ArrayLike, point: ArrayLike | None = None) -> None:
        """A hit (N·s) on a bone at a world point (default: its centre), e.g. a shot or a kick."""
        self.world.apply_impulse(self.body(bone), impulse, point)

    def apply_force(self, bone: str | int, force: ArrayLike, point: ArrayLike | None = None) -> None:
        """A force (N) on a bone for the next ``world.step`` call (wind, a push)."""
        self.world.apply_force(self.body(bone), force, point)

    # -- writing back ----------------------------------------------------------------------------
    def body_matrices(self) -> F64:
        """World matrices (metres) of this doll's bodies."""
        return self.world.bodies.matrices()[self.bodies]

    def model(self) -> F64:
        """Combined (model-space, model units) matrices of every frame for the bodies' current poses.

        Frames with a body take its pose; the others keep their local matrix from the last pose
        given (so end sites follow their bone rigidly). Undoes ``placement`` and ``scale``.
        """
        return self.template.scene.frames.model(self.local())

    def local(self) -> F64:
        """Local matrices ``(F, 4, 4)`` of the hierarchy that reproduce the rag doll pose."""
        return local_from_bodies(self.template, self.body_matrices(), self.placement, self._last_model)

    def joint_gaps(self) -> F64:
        return self.world.joints.gaps(self.world.bodies)[self.joints]

    def root_position(self) -> F64:
        return self.world.bodies.x[self.bodies[0]].copy()

    def velocity(self) -> F64:
        return self.world.bodies.v[self.bodies].copy()


def local_from_bodies(template: RagdollTemplate, body_world: ArrayLike, placement: ArrayLike, last_model: ArrayLike) -> F64:
    """Local matrices (model units) of every frame for bodies at ``body_world`` (metres).

    Frames with a body take its pose; the others keep their local matrix from ``last_model``
    (the pose handed to the doll), so they follow their parent rigidly.
    """
    t = template
    fr = t.scene.frames
    out = _local_from_model(fr.parents, np.asarray(last_model, np.float64))
    frame_model = mat4.inverse(t.offsets) @ np.asarray(body_world, np.float64) @ mat4.inverse(np.asarray(placement, np.float64))
    frame_model[:, 3, :3] /= t.scale
    body_of = {int(f): k for k, f in enumerate(t.frames)}
    full = np.empty_like(out)
    for f in range(len(fr)):  # depth-first: parents first
        p = int(fr.parents[f])
        k = body_of.get(f)
        if k is not None:
            full[f] = frame_model[k]
            out[f] = full[f] @ mat4.inverse(full[p]) if p >= 0 else full[f]
        else:
            full[f] = out[f] @ full[p] if p >= 0 else out[f]
    return out


def _local_from_model(parents: NDArray, model: F64) -> F64:
    out = model.copy()
    for f, p in enumerate(parents):
        if p >= 0:
            out[f] = model[f] @ mat4.inverse(model[p])
    return out
