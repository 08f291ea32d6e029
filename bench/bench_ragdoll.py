"""Rag dolls on a plane: kinema's XPBD world against PyBullet, same scene, same dt and substeps.

The scene is the one in ``../shared/notes/peer-baselines.md`` §4: N dolls of 11 boxes (density
1000 kg/m³) and 10 point-to-point joints in a T-pose, 2 cm gaps with the pivots in them, jointed
pairs not colliding, dolls on a 2 m grid raised 0.3 m with a random tilt (±0.4 rad) and yaw from
a fixed seed, a ground plane, dt = 1/240 s, 1000 steps (4.17 s) timed in 4 chunks of 250 after a
rebuild. PyBullet runs ``rigid`` (btRigidBody + JOINT_POINT2POINT, 50 solver iterations by default);
kinema runs its default solver settings (joints solved along each doll's tree, islands on numba's
threads), and informative variants: ``threads=1`` and ``gauss_seidel`` (the joints one at a time,
the solver before the tree solve). Both report steps/s (best and median of the reps), and the
checks the baseline used: lowest and mean body height at the end, worst joint separation (its
own ``ragdoll_worst_joint_gap_mm_*`` line, ratio = PyBullet's gap / kinema's).
PyBullet is Z-up and right-handed; kinema is Y-up and left-handed: ``(x, y, z)_bullet -> (x, z, y)``.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from .common import Result

NAME = "ragdoll"

# name, half extents (x, y, z) in Bullet axes (z up), centre (x, y, z)
_Z0 = 1.0
BOXES = [
    ("pelvis", (0.15, 0.10, 0.10), (0.0, 0.0, _Z0)),
    ("chest", (0.17, 0.10, 0.15), (0.0, 0.0, _Z0 + 0.10 + 0.02 + 0.15)),
    ("head", (0.10, 0.10, 0.11), (0.0, 0.0, _Z0 + 0.10 + 0.02 + 0.30 + 0.02 + 0.11)),
    ("l_upper_arm", (0.15, 0.05, 0.05), (0.17 + 0.02 + 0.15, 0.0, _Z0 + 0.37)),
    ("r_upper_arm", (0.15, 0.05, 0.05), (-(0.17 + 0.02 + 0.15), 0.0, _Z0 + 0.37)),
    ("l_forearm", (0.14, 0.045, 0.045), (0.17 + 0.02 + 0.30 + 0.02 + 0.14, 0.0, _Z0 + 0.37)),
    ("r_forearm", (0.14, 0.045, 0.045), (-(0.17 + 0.02 + 0.30 + 0.02 + 0.14), 0.0, _Z0 + 0.37)),
    ("l_thigh", (0.07, 0.07, 0.20), (0.08, 0.0, _Z0 - 0.10 - 0.02 - 0.20)),
    ("r_thigh", (0.07, 0.07, 0.20), (-0.08, 0.0, _Z0 - 0.10 - 0.02 - 0.20)),
    ("l_shin", (0.06, 0.06, 0.20), (0.08, 0.0, _Z0 - 0.10 - 0.02 - 0.40 - 0.02 - 0.20)),
    ("r_shin", (0.06, 0.06, 0.20), (-0.08, 0.0, _Z0 - 0.10 - 0.02 - 0.40 - 0.02 - 0.20)),
]
# parent, child, pivot (Bullet axes), in the 2 cm gap between the boxes
JOINTS = [
    (0, 1, (0.0, 0.0, _Z0 + 0.11)),
    (1, 2, (0.0, 0.0, _Z0 + 0.43)),
    (1, 3, (0.18, 0.0, _Z0 + 0.37)),
    (1, 4, (-0.18, 0.0, _Z0 + 0.37)),
    (3, 5, (0.50, 0.0, _Z0 + 0.37)),
    (4, 6, (-0.50, 0.0, _Z0 + 0.37)),
    (0, 7, (0.08, 0.0, _Z0 - 0.11)),
    (0, 8, (-0.08, 0.0, _Z0 - 0.11)),
    (7, 9, (0.08, 0.0, _Z0 - 0.53)),
    (8, 10, (-0.08, 0.0, _Z0 - 0.53)),
]
DENSITY = 1000.0
RAISE = 0.3
SPACING = 2.0
DT = 1.0 / 240.0


def _rotz_rotx(yaw: float, tilt_x: float, tilt_y: float) -> np.ndarray:
    """Column-vector rotation (Bullet axes): tilt about x and y, then yaw about z."""
    def rx(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    return rz(yaw) @ ry(tilt_y) @ rx(tilt_x)


def doll_poses(n: int, seed: int = 7) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per doll: (rotation 3x3, offset) in Bullet axes, from the fixed seed (same every rep)."""
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    out = []
    for i in range(n):
        gx, gy = i % side, i // side
        offset = np.array([(gx - (side - 1) / 2) * SPACING, (gy - (side - 1) / 2) * SPACING, RAISE])
        tilt = rng.uniform(-0.4, 0.4, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        out.append((_rotz_rotx(yaw, tilt[0], tilt[1]), offset))
    return out


def _pivot_world(rot, offset, p):
    # rotate about the pelvis centre
    c = np.array(BOXES[0][2])
    return rot @ (np.asarray(p) - c) + c + offset


def _quat_xyzw(rot: np.ndarray) -> np.ndarray:
    """Bullet's (x, y, z, w) quaternion of a column-vector rotation (kinema's from its row-vector transpose)."""
    from kinema.math import quat

    return quat.from_matrix(rot.T)


# -- kinema ------------------------------------------------------------------------------------
_B2K = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])  # Bullet (x, y, z) -> kinema (x, z, y)


def build_kinema(n: int, substeps: int = 1, **config):
    from kinema.physics import World, box
    from kinema.math import quat

    world = World(dt=DT, substeps=substeps, **config)
    world.add_plane((0.0, 1.0, 0.0), 0.0, restitution=0.0, friction=0.5)
    for d, (rot, offset) in enumerate(doll_poses(n)):
        rk = _B2K @ rot @ _B2K  # the same rotation in kinema axes (a reflection conjugates it)
        qk = quat.from_matrix(rk.T)  # kinema matrices are row-vector: M = R^T
        base = len(world.bodies)
        for name, half, centre in BOXES:
            hk = np.abs(_B2K @ np.array(half))
            ck = _B2K @ _pivot_world(rot, offset, centre)
            world.add_body(box(2 * hk), ck, qk, density=DENSITY, restitution=0.0, friction=0.5, group=d, name=name)
        for a, b, p in JOINTS:
            world.add_ball_joint(base + a, base + b, _B2K @ _pivot_world(rot, offset, p))
    return world


# -- PyBullet ----------------------------------------------------------------------------------
def build_pybullet(p, n: int, substeps: int = 1) -> list[list[int]]:
    p.resetSimulation()
    p.setGravity(0, 0, -9.81)
    p.setPhysicsEngineParameter(fixedTimeStep=DT, numSubSteps=substeps)
    plane = p.createCollisionShape(p.GEOM_PLANE)
    p.createMultiBody(0, plane)
    shapes = {name: p.createCollisionShape(p.GEOM_BOX, halfExtents=half) for name, half, _ in BOXES}
    dolls = []
    for rot, offset in doll_poses(n):
        q = _quat_xyzw(rot)
        ids = []
        for name, half, centre in BOXES:
            mass = DENSITY * 8 * half[0] * half[1] * half[2]
            pos = _pivot_world(rot, offset, centre)
            ids.append(p.createMultiBody(mass, shapes[name], -1, pos.tolist(), q.tolist(), useMaximalCoordinates=True))
        for a, b, piv in JOINTS:
            pw = _pivot_world(rot, offset, piv)
            pa, qa = p.getBasePositionAndOrientation(ids[a])
            pb, qb = p.getBasePositionAndOrientation(ids[b])
            ia = p.invertTransform(pa, qa)
            ib = p.invertTransform(pb, qb)
            la = p.multiplyTransforms(ia[0], ia[1], pw.tolist(), [0, 0, 0, 1])[0]
            lb = p.multiplyTransforms(ib[0], ib[1], pw.tolist(), [0, 0, 0, 1])[0]
            p.createConstraint(ids[a], -1, ids[b], -1, p.JOINT_POINT2POINT, [0, 0, 0], la, lb)
            p.setCollisionFilterPair(ids[a], ids[b], -1, -1, 0)
        dolls.append(ids)
    return dolls


def pybullet_checks(p, dolls) -> tuple[float, float, float]:
    zs = [p.getBasePositionAndOrientation(i)[0][2] for d in dolls for i in d]
    worst = 0.0
    for c in range(p.getNumConstraints()):
        info = p.getConstraintInfo(p.getConstraintUniqueId(c))
        pa, qa = p.getBasePositionAndOrientation(info[0])
        pb, qb = p.getBasePositionAndOrientation(info[2])
        wa = p.multiplyTransforms(pa, qa, info[6], [0, 0, 0, 1])[0]
        wb = p.multiplyTransforms(pb, qb, info[7], [0, 0, 0, 1])[0]
        worst = max(worst, float(np.linalg.norm(np.subtract(wa, wb))))
    return min(zs), float(np.mean(zs)), worst


def _time_chunks(step_chunk, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(4):
        step_chunk(steps // 4)
    return time.perf_counter() - t0


# default: both cores (islands on numba's threads; one while one measures faster), joints solved along each doll's tree;
# threads=1: the same on one core; gauss_seidel: the joints solved one at a time like the contacts
# (the solver before the tree solve)
KINEMA_VARIANTS = {"default": {}, "threads=1": {"threads": 1}, "gauss_seidel": {"direct_joints": False}}


def _threads_used(world) -> str:
    """The island threads: a fixed count, or threads=0's last choice between 1 and the pool (``ThreadChoice``)."""
    ch = getattr(world, "_chooser", None)
    if world.config.threads == 0 and ch is not None:
        return f"auto 1|{ch.threads}, last {ch.best}"
    return str(world._workers())


def measure(n: int, substeps: int, steps: int, reps: int) -> dict:
    import pybullet

    cid = pybullet.connect(pybullet.DIRECT)
    out: dict = {"kinema": {}}
    try:
        pb_rates = []
        kin_rates: dict[str, list[float]] = {k: [] for k in KINEMA_VARIANTS}
        for cfg in KINEMA_VARIANTS.values():  # warm the numba kernels (compiled once, cached on disk)
            build_kinema(1, substeps, **cfg).step(2)
        for _ in range(reps):
            dolls = build_pybullet(pybullet, n, substeps)

            def pb_chunk(k):
                for _ in range(k):
                    pybullet.stepSimulation()

            pb_rates.append(steps / _time_chunks(pb_chunk, steps))
            out["pybullet_check"] = pybullet_checks(pybullet, dolls)
            for name, cfg in KINEMA_VARIANTS.items():
                world = build_kinema(n, substeps, **cfg)
                kin_rates[name].append(steps / _time_chunks(world.step, steps))
                b = world.bodies
                out["kinema"][name] = {
                    "check": (float(b.x[:, 1].min()), float(b.x[:, 1].mean()), float(world.joints.gaps(b).max())),
                    "config": (f"iterations={world.config.iterations}, velocity_iterations<={world.config.velocity_iterations}, "
                               f"direct_joints={world.config.direct_joints}, threads={_threads_used(world)}"),
                }
    finally:
        pybullet.disconnect(cid)
    out["pybullet_best"] = max(pb_rates)
    out["pybullet_median"] = statistics.median(pb_rates)
    for name, rates in kin_rates.items():
        out["kinema"][name]["best"] = max(rates)
        out["kinema"][name]["median"] = statistics.median(rates)
    return out


def run(quick: bool = False) -> list[Result]:
    results = []
    steps = 200 if quick else 1000
    for substeps in (1, 4):
        for n in (1, 10, 100):
            if quick and n == 100 and substeps == 4:
                continue
            reps = 1 if quick else (5 if n == 1 else 3 if n == 10 else 2)
            m = measure(n, substeps, steps, reps)
            pc = m["pybullet_check"]
            for name, k in m["kinema"].items():
                kc = k["check"]
                notes = (
                    f"kinema {name} ({k['config']}); median {k['median']:.4g} vs {m['pybullet_median']:.4g}; "
                    f"{steps} steps, best of {reps}; end: lowest body centre {kc[0]:.3f}/{pc[0]:.3f} m, "
                    f"mean {kc[1]:.3f}/{pc[1]:.3f} m, worst joint gap {kc[2] * 1000:.2f}/{pc[2] * 1000:.2f} mm (kinema/pybullet)"
                )
                suffix = "" if name == "default" else "_" + name.replace("=", "")
                results.append(Result(f"ragdoll_steps_per_s_N{n}_sub{substeps}{suffix}", k["best"], "steps/s",
                                      peer="pybullet rigid", peer_value=m["pybullet_best"], notes=notes))
                if name == "default":  # the joints' accuracy: worst gap at the end (ratio = pybullet / kinema)
                    results.append(Result(f"ragdoll_worst_joint_gap_mm_N{n}_sub{substeps}", kc[2] * 1000, "mm",
                                          peer="pybullet rigid", peer_value=pc[2] * 1000, higher_is_better=False,
                                          notes=f"kinema {kc[2] * 1000:.3f} mm, pybullet {pc[2] * 1000:.3f} mm, after {steps} steps"))
    return results


if __name__ == "__main__":  # pragma: no cover
    for r in run(quick=True):
        print(r.line())
