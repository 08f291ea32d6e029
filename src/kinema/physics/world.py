"""A physics world: bodies, joints and static colliders stepped at a fixed rate by the XPBD kernel.

``world.step(n)`` runs ``n`` fixed steps of ``dt`` (each ``substeps`` substeps); ``world.advance(elapsed)``
feeds wall-clock or frame time through a :class:`kinema.timing.FixedStep` accumulator, so the
motion does not depend on the frame rate: ``advance(1/30)`` equals ``advance(1/60)`` twice, bit for
bit. The whole step -- broad phase, narrow phase, solver -- runs in one numba call.

Units are metres, kilograms, seconds; gravity defaults to ``(0, -9.81, 0)`` (kinema is left-handed,
+Y up, and the physics needs no handedness conversion: every formula is component-wise).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..timing import FixedStep
from . import jointtree, xpbd
from .bodies import Bodies
from .colliders import Colliders
from .joints import Joints

__all__ = ["World", "WorldConfig", "ThreadChoice", "MAX_SUBSTEP", "MAX_DT"]

#: The largest substep the solver accepts (s). Stiff contacts and joints need small substeps.
MAX_SUBSTEP = 1.0 / 120.0
#: The largest step (s); a longer frame is split by :meth:`World.advance`.
MAX_DT = 1.0 / 30.0
#: With ``threads=0``, smaller worlds step on one thread.
PARALLEL_MIN_BODIES = 256


@dataclass
class WorldConfig:
    """Step settings. Damping rates are in 1/s (velocity decays as ``exp(-rate t)``).

    ``contact_margin`` (m): contact points closer than this plus how far the body can move in the
    substep are solved (only while they overlap), so joints cannot push a limb into an obstacle
    unnoticed.
    ``contact_passes`` extra sweeps over the contacts alone end each substep's position solve.
    ``depenetration_speed`` (m/s) bounds how fast overlap that a substep did not cause itself
    (bodies placed inside each other) is pushed out.
    """

    dt: float = 1.0 / 240.0
    substeps: int = 4
    iterations: int = 2
    velocity_iterations: int = 4
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    linear_damping: float = 0.0
    angular_damping: float = 0.0
    contact_margin: float = 0.01
    depenetration_speed: float = 2.0
    contact_passes: int = 2
    self_collision: bool = True
    max_steps_per_advance: int = 8
    #: solve the rigid ball joints of each doll together, exactly, along its tree
    #: (:mod:`kinema.physics.jointtree`); False: Gauss-Seidel over the joints like everything else
    direct_joints: bool = True
    #: in the last joint pass of a substep, bodies resting on static geometry count this many
    #: times heavier, so closing the joints moves the free limbs instead of pushing into the ground
    ground_mass_scale: float = 10.0
    #: worker threads for independent islands (0: numba's thread count, e.g. ``NUMBA_NUM_THREADS``,
    #: from ``PARALLEL_MIN_BODIES`` bodies on, or one while one measures faster: :class:`ThreadChoice`)
    threads: int = 0

    def validate(self) -> None:
        if not (0 < self.dt <= MAX_DT + 1e-12):
            raise InputError(f"physics step dt={self.dt} out of range", expected=f"0 < dt <= {MAX_DT:.6g} s")
        if self.substeps < 1 or self.iterations < 1 or self.velocity_iterations < 0 or self.contact_passes < 0:
            raise InputError("substeps and iterations must be >= 1 (velocity_iterations >= 0)")
        if self.dt / self.substeps > MAX_SUBSTEP + 1e-12:
            raise InputError(
                f"substep dt/substeps = {self.dt / self.substeps:.6g} s is too large",
                expected=f"<= {MAX_SUBSTEP:.6g} s (use more substeps)",
            )
        if self.linear_damping < 0 or self.angular_damping < 0:
            raise InputError("damping rates must be >= 0")


@dataclass
class StepStats:
    contacts: int = 0
    pairs: int = 0
    steps: int = 0


class ThreadChoice:
    """One thread or ``threads`` for the islands, whichever measured faster per step (wall time).

    The islands give the same numbers bit for bit on any thread count, so switching is invisible
    in the results; it only avoids losing time to the second thread when its core is busy with
    other work (each step ends at a barrier). Steps run in pieces of ``PIECE``: the first four
    alternate between the two counts (the first of each may include compiling or starting the
    threads), then a piece on the other count is compared with the piece just before it
    (neighbouring pieces cost about the same, while a falling scene's steps get dearer as it
    comes to rest). That check comes ``RECHECK`` pieces later, and each check that the chosen
    count wins clearly doubles the wait, up to ``RECHECK_MAX`` (a check costs a piece at the
    slower count); a piece on the chosen count ``SLOWDOWN`` times dearer than the one before it
    (the other core just got busy) brings the check forward to the next piece."""

    PIECE = 16
    RECHECK = 16
    RECHECK_MAX = 64
    MARGIN = 0.95
    SLOWDOWN = 1.25

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.best = threads
        self.pieces = 0
        self.last = {1: 0.0, threads: 0.0}
        self.wait = self.RECHECK
        self.due = 4 + self.RECHECK  # the piece that runs on the other count

    def pick(self) -> int:
        self.pieces += 1
        if self.pieces <= 4:
            return self.threads if self.pieces % 2 else 1
        if self.pieces >= self.due:
            return 1 if self.best != 1 else self.threads
        return self.best

    def record(self, threads: int, steps: int, seconds: float) -> None:
        before = self.last[threads]
        self.last[threads] = seconds / steps
        other = 1 if threads != 1 else self.threads
        if self.pieces < 4:
            return
        if self.pieces == 4 or threads != self.best:
            # the piece just measured against the one before it on the other count
            if self.last[threads] < self.MARGIN * self.last[other]:
                self.best, self.wait = threads, self.RECHECK
            elif self.last[other] < self.MARGIN * self.last[threads] and self.pieces > 4:
                self.wait = min(2 * self.wait, self.RECHECK_MAX)  # the chosen count confirmed
            else:
                self.wait = self.RECHECK
            self.due = self.pieces + self.wait
        elif before > 0.0 and self.last[threads] > self.SLOWDOWN * before:
            self.due = self.pieces + 1


class World:
    """Rigid bodies + joints + static colliders. See the module docstring."""

    def __init__(self, config: WorldConfig | None = None, **overrides) -> None:
        cfg = config or WorldConfig()
        for k, v in overrides.items():
            if not hasattr(cfg, k):
                raise TypeError(f"WorldConfig has no setting {k!r}")
            setattr(cfg, k, v)
        cfg.validate()
        self.config = cfg
        self.bodies = Bodies()
        self.joints = Joints()
        self.colliders = Colliders()
        self.time = 0.0
        self.stats = StepStats()
        self.clock = FixedStep(cfg.dt, max_steps=cfg.max_steps_per_advance)
        self.excluded_pairs: set[tuple[int, int]] = set()
        self._buffers: dict[str, np.ndarray] = {}
        self._stats = np.zeros(8, np.int64)
        self._excluded_cache: tuple | None = None
        self._forest_cache: tuple | None = None
        self._chooser: ThreadChoice | None = None

    # -- building ------------------------------------------------------------------------------
    def add_body(self, shape, position, orientation=None, **kw) -> int:
        return self.bodies.add(shape, position, orientation, **kw)

    def add_ball_joint(self, a: int, b: int, anchor: ArrayLike, **kw) -> int:
        return self.joints.add_ball(self.bodies, a, b, anchor, **kw)

    def exclude_pair(self, a: int, b: int) -> None:
        """Never collide bodies ``a`` and ``b`` (jointed pairs are excluded automatically)."""
        self.excluded_pairs.add((min(a, b), max(a, b)))

    def touching_pairs(self, indices: ArrayLike | None = None, margin: float = 0.005) -> list[tuple[int, int]]:
        """Pairs among ``indices`` (default: all bodies) that touch or overlap in their current poses."""
        from .narrowphase import collide

        b = self.bodies
        idx = np.arange(len(b)) if indices is None else np.asarray(indices, np.intp)
        out = np.zeros((8, 9))
        poly, tmp, pts = np.zeros((16, 3)), np.zeros((16, 3)), np.zeros((16, 7))
        found = []
        for ii, i in enumerate(idx):
            for j in idx[ii + 1:]:
                if np.linalg.norm(b.x[i] - b.x[j]) > b.bound[i] + b.bound[j] + margin:
                    continue
                k = collide(int(b.shape[i]), tuple(b.x[i]), tuple(b.q[i]), tuple(b.dims[i]),
                            int(b.shape[j]), tuple(b.x[j]), tuple(b.q[j]), tuple(b.dims[j]), margin, out, 0, poly, tmp, pts)
                if k:
                    found.append((int(min(i, j)), int(max(i, j))))
        return found

    def add_plane(self, normal=(0.0, 1.0, 0.0), offset: float = 0.0, **kw) -> int:
        return self.colliders.add_plane(normal, offset, **kw)

    def add_sphere(self, center, radius: float, **kw) -> int:
        return self.colliders.add_sphere(center, radius, **kw)

    def add_box(self, center, size, orientation=None, **kw) -> int:
        return self.colliders.add_box(center, size, orientation, **kw)

    # -- forces ----------------------------------------------------------------------------------
    def apply_force(self, body: int, force: ArrayLike, point: ArrayLike | None = None) -> None:
        """Add a force (N) for the next :meth:`step` call, at a world ``point`` (default: the centre)."""
        f = np.asarray(force, np.float64).reshape(3)
        self.bodies.force[body] += f
        if point is not None:
            self.bodies.torque[body] += np.cross(np.asarray(point, np.float64) - self.bodies.x[body], f)

    def apply_torque(self, body: int, torque: ArrayLike) -> None:
        self.bodies.torque[body] += np.asarray(torque, np.float64).reshape(3)

    def apply_impulse(self, body: int, impulse: ArrayLike, point: ArrayLike | None = None) -> None:
        """Change the body's momentum now by ``impulse`` (N·s) at world ``point`` (default: the centre)."""
        b = self.bodies
        if b.inv_mass[body] == 0:
            return
        j = np.asarray(impulse, np.float64).reshape(3)
        b.v[body] += j * b.inv_mass[body]
        if point is not None:
            ang = np.cross(np.asarray(point, np.float64) - b.x[body], j)
            b.w[body] += b.world_inverse_inertia()[body] @ ang

    # -- stepping --------------------------------------------------------------------------------
    def _buf(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        a = self._buffers.get(name)
        if a is None or a.shape[0] < shape[0] or a.shape[1:] != shape[1:]:
            a = np.zeros(shape, dtype)
            self._buffers[name] = a
        return a

    def _excluded_keys(self) -> NDArray[np.int64]:
        key = (len(self.bodies), len(self.joints), len(self.excluded_pairs))
        if self._excluded_cache is not None and self._excluded_cache[0] == key:
            return self._excluded_cache[1]
        keys = self._compute_excluded()
        self._excluded_cache = (key, keys)
        return keys

    def _compute_excluded(self) -> NDArray[np.int64]:
        n = len(self.bodies)
        keys = [self.joints.pair_keys(n)] if len(self.joints) else []
        if self.excluded_pairs:
            keys.append(np.array([a * n + b for a, b in self.excluded_pairs], np.int64))
        return np.unique(np.concatenate(keys)) if keys else np.zeros(0, np.int64)

    def _forest(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(direct (J,) int8, nodes (Nn, 4) int32, tree_start)``: the joints solved along their trees."""
        from .jointtree import build_forest
        from .xpbd import J_COMPLIANCE

        jb, jp = self.joints.bodies, self.joints.params
        ok = (jp[:, J_COMPLIANCE] == 0.0) if self.config.direct_joints else np.zeros(len(jb), bool)
        static = self.bodies.inv_mass == 0.0
        key = (len(self.bodies), len(jb), ok.tobytes(), static.tobytes())
        if self._forest_cache is not None and self._forest_cache[0] == key:
            return self._forest_cache[1]
        nodes, tree_start, direct = build_forest(jb, ok, self.bodies.inv_mass)
        self._forest_cache = (key, (direct, nodes, tree_start))
        self._buffers.pop("tw", None)  # no factorisation kept for the new trees
        return direct, nodes, tree_start

    def _workers(self) -> int:
        """Threads the islands are spread over: ``config.threads``, or numba's thread count for
        worlds of at least ``PARALLEL_MIN_BODIES`` bodies (smaller steps cost less than waking a
        thread); with ``threads=0`` :meth:`step` still falls back to one thread while that measures faster."""
        import numba

        t = self.config.threads
        if not t:
            t = numba.get_num_threads() if len(self.bodies) >= PARALLEL_MIN_BODIES else 1
        return max(1, min(int(t), numba.config.NUMBA_NUM_THREADS))

    def step(self, n: int = 1) -> None:
        """Run ``n`` fixed steps of ``config.dt``; user forces apply during them and are then cleared."""
        cfg = self.config
        b = self.bodies
        nb = len(b)
        if nb == 0:
            self.time += n * cfg.dt
            return
        cfg.validate()
        excluded = self._excluded_keys()
        pairs = self._buf("pairs", (max(4 * nb, 16), 2), np.int32)
        need_c = nb * (8 * len(self.colliders.planes) + 4 * len(self.colliders.spheres) + 8 * len(self.colliders.boxes)) + 8 * pairs.shape[0]
        ci = self._buf("ci", (max(need_c, 64), 2), np.int32)
        cf = self._buf("cf", (ci.shape[0], xpbd.C_COLS))
        scratch = self._buf("scratch", (nb, xpbd.S_COLS))[:nb]
        jl = self._buf("jl", (max(len(self.joints), 1), 4))[: len(self.joints)]
        radius = self._buf("radius", (nb,))[:nb]
        jdirect, nodes, tree_start = self._forest()
        local = self._buf("local", (nb,), np.int64)[:nb]
        tw = self._buf("tw", (max(len(nodes), 1), jointtree.W_COLS))
        mscale = self._buf("mscale", (nb,))[:nb]
        mscale[:] = 1.0
        g = np.asarray(cfg.gravity, np.float64)
        c = self.colliders
        done = 0
        stats = self._stats
        stats[:] = 0
        workers = self._workers()
        auto = cfg.threads == 0 and workers > 1
        if auto and (self._chooser is None or self._chooser.threads != workers):
            self._chooser = ThreadChoice(workers)
        while done < n:
            todo = n - done
            threads = workers
            if auto:
                threads = self._chooser.pick()
                todo = min(todo, ThreadChoice.PIECE)
                t0 = time.perf_counter()
            k = xpbd.run(
                todo, b.x, b.q, b.v, b.w, b.inv_mass, b.inv_inertia, b.shape, b.dims, b.bound, b.material,
                b.force, b.torque, b.group, cfg.self_collision, excluded,
                c.planes, c.plane_material, c.spheres, c.sphere_material, c.boxes, c.box_material, pairs, radius,
                self.joints.bodies, self.joints.params, g, cfg.dt, cfg.substeps, cfg.iterations, cfg.velocity_iterations,
                cfg.linear_damping, cfg.angular_damping, cfg.contact_margin, cfg.depenetration_speed,
                cfg.contact_passes, ci, cf, scratch, jl, stats,
                jdirect, nodes, tree_start, tw, mscale, cfg.ground_mass_scale, local, threads,
            )
            if auto and k:
                self._chooser.record(threads, k, time.perf_counter() - t0)
            done += k
            if k < todo:  # grow the buffers and go on
                pairs = self._buf("pairs", (int(stats[2] * 1.5) + 16, 2), np.int32)
                ci = self._buf("ci", (int(stats[3] * 1.5) + 64, 2), np.int32)
                cf = self._buf("cf", (ci.shape[0], xpbd.C_COLS))
        self.stats = StepStats(contacts=int(stats[0]), pairs=int(stats[4]), steps=n)
        b.force[:] = 0.0
        b.torque[:] = 0.0
        self.time += n * cfg.dt

    def advance(self, elapsed: float) -> int:
        """Advance by frame time ``elapsed`` (s) in whole fixed steps; returns the steps taken."""
        k = self.clock.advance(elapsed)
        if k:
            self.step(k)
        return k

    # -- queries ---------------------------------------------------------------------------------
    def energy(self) -> float:
        """Total mechanical energy: kinetic plus gravitational potential ``-m g · x`` (dynamic bodies)."""
        b = self.bodies
        dyn = b.inv_mass > 0
        pot = -np.sum(np.where(dyn, b.mass, 0.0)[:, None] * b.x * np.asarray(self.config.gravity))
        return float(np.sum(b.kinetic_energy()) + pot)

    def lowest_point(self) -> NDArray[np.float64]:
        """Per body, the lowest point along gravity's direction (for ground checks): ``(N,)`` heights."""
        from .shapes import BOX, SPHERE
        from ..math import quat

        b = self.bodies
        up = -np.asarray(self.config.gravity, np.float64)
        up = up / np.linalg.norm(up)
        out = np.empty(len(b))
        for kind in np.unique(b.shape):
            sel = b.shape == kind
            x, q, d = b.x[sel], b.q[sel], b.dims[sel]
            if kind == BOX:
                axes = quat.rotate(q[:, None, :], np.eye(3)[None])  # (n, 3, 3): body axes in world
                ext = np.sum(np.abs(axes @ up) * d, axis=1)
                out[sel] = x @ up - ext
            elif kind == SPHERE:
                out[sel] = x @ up - d[:, 0]
            else:
                ax = quat.rotate(q, np.array([0.0, 1.0, 0.0]))
                out[sel] = x @ up - np.abs(ax @ up) * d[:, 1] - d[:, 0]
        return out
