"""Cloth: a 100 × 100-node square (1 m, two corners pinned, over a ground plane) stepped at 60 Hz
with 4 (and 16) substeps, kinema against PyBullet's soft-body cloth and NVIDIA Warp's CPU cloth.

- kinema ``xpbd`` (default solver: distance constraints on the mesh edges plus the cross/bend
  links, ``iterations`` Gauss-Seidel passes per substep, collisions with thickness and friction,
  normals rebuilt every step) and kinema ``book`` (the book's explicit mass-spring model, the same
  springs, semi-implicit Euler);
- PyBullet: ``loadSoftBody`` of the same grid as an OBJ in the default soft-body world (the faster
  of its two worlds, ``../shared/notes/peer-baselines.md`` §4) with mass springs and bending springs,
  the two corners anchored, ``numSubSteps`` = the substeps;
- Warp: the cloth of Warp's own benchmark (``warp/examples/benchmarks/benchmark_cloth_warp.py``:
  stretch, shear and bend springs, semi-implicit Euler, no collisions) on the ``cpu`` device.

Steps/s, best of the reps, one thread. Also printed: how far the cloth's lowest point fell, a check
that each peer simulated the same cloth (PyBullet and kinema hang their cloth to a similar depth).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

from .common import Result, single_thread_env

NAME = "cloth"
N = 100          # nodes per side
SIZE = 1.0       # metres
HEIGHT = 1.2     # metres above the ground
DT = 1.0 / 60.0


def _grid():
    from kinema.physics.cloth import grid_mesh

    return grid_mesh(N - 1, N - 1, (SIZE, SIZE))


def explicit_stiffness(substeps: int) -> float:
    """A spring stiffness the explicit (book, Warp) solvers survive at the substep: ``0.02 m / h²``."""
    h = DT / substeps
    return 0.02 * (0.5 / (N * N)) / (h * h)


def build_kinema(substeps: int, solver: str = "xpbd", iterations: int = 2):
    from kinema.physics.cloth import Cloth

    pos, faces = _grid()
    kw = dict(solver=solver, dt=DT, substeps=substeps, iterations=iterations, mass=0.5 / len(pos))
    if solver == "book":
        kw.update(book_max_substep=DT / substeps, ks=explicit_stiffness(substeps), kd=0.02 * kw["mass"] / (DT / substeps),
                  linear_damping=-0.0005)
    c = Cloth.from_arrays(pos + [0.0, HEIGHT, 0.0], faces, **kw)
    c.x0[:] = c.x
    c.set_mass(0, 0.0)
    c.set_mass(N - 1, 0.0)
    c.colliders.add_plane((0, 1, 0), 0.0)
    return c


def measure_kinema(substeps: int, steps: int, reps: int, **kw) -> tuple[float, float, float]:
    build_kinema(substeps, **kw).step(2)  # numba warm-up (cached on disk)
    rates = []
    low = 0.0
    for _ in range(reps):
        c = build_kinema(substeps, **kw)
        t0 = time.perf_counter()
        c.step(steps)
        rates.append(steps / (time.perf_counter() - t0))
        low = float(c.x[:, 1].min())
    return max(rates), statistics.median(rates), low


def measure_pybullet(substeps: int, steps: int, reps: int) -> tuple[float, float, float]:
    import pybullet as p

    pos, faces = _grid()
    with tempfile.TemporaryDirectory() as d:
        obj = os.path.join(d, "cloth.obj")
        with open(obj, "w") as f:
            for x, _y, z in pos:  # Bullet is Z-up: kinema's (x, z) plane -> Bullet's (x, y)
                f.write(f"v {x:.6f} {z:.6f} 0\n")
            for a, b, c in faces + 1:
                f.write(f"f {a} {b} {c}\n")
        cid = p.connect(p.DIRECT)
        rates = []
        low = 0.0
        try:
            for _ in range(reps):
                p.resetSimulation()
                p.setGravity(0, 0, -9.81)
                p.setPhysicsEngineParameter(fixedTimeStep=DT, numSubSteps=substeps)
                plane = p.createCollisionShape(p.GEOM_PLANE)
                p.createMultiBody(0, plane)
                sb = p.loadSoftBody(obj, basePosition=[0, 0, HEIGHT], mass=0.5, useMassSpring=1, useBendingSprings=1,
                                    springElasticStiffness=40, springDampingStiffness=0.1, springDampingAllDirections=1,
                                    useSelfCollision=0, frictionCoeff=0.5, useFaceContact=1)
                p.createSoftBodyAnchor(sb, 0, -1, -1)
                p.createSoftBodyAnchor(sb, N - 1, -1, -1)
                p.stepSimulation()
                t0 = time.perf_counter()
                for _ in range(steps):
                    p.stepSimulation()
                rates.append(steps / (time.perf_counter() - t0))
                _n, verts = p.getMeshData(sb, -1, flags=p.MESH_DATA_SIMULATION_MESH)
                low = float(np.min(np.asarray(verts)[:, 2]))
        finally:
            p.disconnect(cid)
    return max(rates), statistics.median(rates), low


class _WarpCloth:
    """The arrays ``WpIntegrator`` reads, built like Warp's ``benchmark_cloth.Cloth`` (which needs USD)."""

    def __init__(self, k: float, mass: float, damping: float):
        pos, _faces = _grid()
        self.positions = (pos + [0.0, HEIGHT, 0.0]).astype(np.float32)
        self.inv_masses = np.full(len(pos), 1.0 / mass, np.float32)
        self.inv_masses[[0, N - 1]] = 0.0
        idx = np.arange(len(pos)).reshape(N, N)
        pairs = [np.stack([idx[:, 1:].ravel(), idx[:, :-1].ravel()], 1), np.stack([idx[:, 2:].ravel(), idx[:, :-2].ravel()], 1),
                 np.stack([idx[1:, :-1].ravel(), idx[:-1, 1:].ravel()], 1), np.stack([idx[1:, 1:].ravel(), idx[:-1, :-1].ravel()], 1),
                 np.stack([idx[1:].ravel(), idx[:-1].ravel()], 1), np.stack([idx[2:].ravel(), idx[:-2].ravel()], 1)]
        s = np.concatenate(pairs).astype(np.int32)
        self.spring_indices = s.reshape(-1)
        self.spring_lengths = np.linalg.norm(pos[s[:, 0]] - pos[s[:, 1]], axis=1).astype(np.float32)
        self.spring_stiffness = np.full(len(s), k, np.float32)
        self.spring_damping = np.full(len(s), damping, np.float32)
        self.num_particles = len(pos)
        self.num_springs = len(s)


def measure_warp(substeps: int, steps: int, reps: int) -> tuple[float, float, float]:
    import warp as wp

    wp.config.quiet = True
    wp.init()
    from warp.examples.benchmarks import benchmark_cloth_warp as wcl

    # Warp's cloth is explicit: its springs must be soft enough for the substep (as in its benchmark)
    mass = 0.5 / (N * N)
    k = explicit_stiffness(substeps)
    damping = 0.02 * mass / (DT / substeps)  # explicit spring damping must also be small for the substep
    rates = []
    low = 0.0
    for r in range(reps + 1):
        integ = wcl.WpIntegrator(_WarpCloth(k, mass, damping), "cpu")
        integ.simulate(DT, substeps)  # compiles on the first rep
        t0 = time.perf_counter()
        for _ in range(steps):
            x = integ.simulate(DT, substeps)
        if r:
            rates.append(steps / (time.perf_counter() - t0))
        low = float(np.min(x[:, 1]))
    return max(rates), statistics.median(rates), low


def run(quick: bool = False) -> list[Result]:
    single_thread_env()
    steps = 30 if quick else 120
    reps = 1 if quick else 3
    out = []
    for substeps in ((4,) if quick else (4, 16)):
        pb_steps = max(10, steps // (6 * substeps // 4))
        pb = measure_pybullet(substeps, pb_steps, reps)  # PyBullet runs a few steps/s: fewer steps
        try:
            wpm = measure_warp(substeps, steps, reps)
        except Exception as e:  # noqa: BLE001 - a peer that does not run here is reported, not fatal
            wpm = None
            print(f"# warp cloth did not run: {type(e).__name__}: {e}")
        for label, kw in (("xpbd", {}), ("xpbd_it1", {"iterations": 1}), ("book", {"solver": "book"})):
            k = measure_kinema(substeps, steps, reps, **kw)
            base = f"{N * N} nodes, {steps} steps at 1/60 s ({pb_steps} for pybullet), {substeps} substeps, best of {reps}; lowest point at the end: kinema {k[2]:.3f} m"
            out.append(Result(f"cloth_100x100_sub{substeps}_{label}", k[0], "steps/s", peer="pybullet softbody", peer_value=pb[0],
                              notes=f"{base}, pybullet {pb[2]:.3f} m; medians {k[1]:.4g}/{pb[1]:.4g}"))
            if wpm is not None:
                out.append(Result(f"cloth_100x100_sub{substeps}_{label}_vs_warp", k[0], "steps/s", peer="warp cpu cloth", peer_value=wpm[0],
                                  notes=f"{base}, warp {wpm[2]:.3f} m; medians {k[1]:.4g}/{wpm[1]:.4g}"))
    return out


if __name__ == "__main__":  # pragma: no cover
    for r in run(quick=True):
        print(r.line())
