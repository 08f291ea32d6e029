"""particles_update_1m: one update step of 1 M particles (one core) against the memory-bandwidth
bound for the bytes the step touches and against a straightforward NumPy implementation.

The step is :meth:`kinema.particles.ParticlePool.step` -- per-type acceleration and drag, ground
bounce, age, colour/size ramps over the life, and removal of the expired (the default pool: an
in-place update, then a swap-remove that moves the last particle into each hole) -- plus the
re-emission of as many particles as died (``ParticlePool.add``), so the pool stays at 1 M. Four
types mixed at random, two of them with ramps; about 0.2 % of the particles die per step.

Bytes per particle and step (STREAM-counted, no write-allocate): the update reads pos 12 + vel 12
+ age 8 + life 4 + type 4 + colour 16 + size 4 = 60 B and writes pos, vel, age, colour, size = 52 B
-- 112 B in all. (Until kinema 5a1d002 a separate removal pass read life 4 + age 8 again, 124 B;
the update kernel now lists the expired of each block while the block is in L1, so the removal
touches only the holes and the tail.) The bound is
``bandwidth / bytes``, with the bandwidth the NumPy ``copyto`` figure of ``bench_bandwidth``
measured in the same run (copies and steps alternate; each figure is the best of its repetitions).
A one-pass numba copy loop (which, like the update kernel, pays the write-allocate that NumPy's
large non-temporal ``copyto`` avoids) is given as a second bound. The stable pool (``stable=True``: one pass that also moves every survivor after the first hole,
the book's list order) is reported as well.

The NumPy peer does the same step the plain way (fancy-indexed per-type parameters, boolean
masks, boolean-index compaction of every column), checked against kinema's result first.
"""

from __future__ import annotations

import numpy as np

from .bench_bandwidth import measure_copy_gbs
from .common import Result, timeit

NAME = "particles_update_1m"
DT = 1 / 60


def _numba_copy_gbs(mb: int, reps: int) -> float:
    import numba

    @numba.njit(cache=False)
    def copy(dst, src):  # pragma: no cover - compiled
        for i in range(src.shape[0]):
            dst[i] = src[i]

    src = np.ones(mb * 2**20 // 4, np.float32)
    dst = np.zeros_like(src)
    copy(dst[:16], src[:16])
    best, _ = timeit(lambda: copy(dst, src), reps=reps)
    return 2 * src.nbytes / best / 1e9


def _kinds():
    from kinema.particles import Kind

    return [
        Kind("spark", accel=(0, -9.8, 0), drag=0.2, ground=0.0, restitution=0.5, friction=0.1),
        Kind("smoke", accel=(0, 2.0, 0), drag=1.0, color_ramp=((0.4, 0.4, 0.4, 1), (0, 0, 0, 0)), size_ramp=(1, 3)),
        Kind("fire", accel=(0, 4.0, 0), drag=2.0, color_ramp=((1, 0.8, 0.2, 1), (0.5, 0, 0, 0)), size_ramp=(2, 0.5)),
        Kind("leaf", accel=(0.5, -1.0, 0), drag=3.0, ground=0.0),
    ]


def _fill(pool, n: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    pool.clear()
    # Lives so that ~0.2 % expire per step at 60 Hz (mean remaining life ~ 8 s).
    pool.add(rng.integers(0, 4, n), rng.uniform(-10, 10, (n, 3)), vel=rng.normal(0, 3, (n, 3)),
             size=rng.uniform(0.5, 2, n), color=np.c_[rng.random((n, 3)), np.ones(n)], life=rng.uniform(1, 16, n))
    pool.age[:n] = rng.uniform(0, 1, n) * pool.life[:n] * 0.5


class NumpyPool:
    """The same state and step, written the straightforward NumPy way."""

    def __init__(self, pool, arrays) -> None:
        n = pool.count
        self.pos, self.vel, self.color = pool.pos[:n].copy(), pool.vel[:n].copy(), pool.color[:n].copy()
        self.size, self.age, self.life, self.kind = pool.size[:n].copy(), pool.age[:n].copy(), pool.life[:n].copy(), pool.kind[:n].copy()
        self.accel, self.drag, self.ground, self.rest, self.fric, self.curve, self.c0, self.c1, self.s0, self.s1 = arrays

    def step(self, dt: float) -> None:
        age = self.age + dt
        keep = (self.life <= 0) | (age < self.life)
        k = self.kind[keep]
        pos, vel, life = self.pos[keep], self.vel[keep], self.life[keep]
        color, size, age = self.color[keep], self.size[keep], age[keep]
        damp = np.maximum(0, 1 - self.drag[k] * np.float32(dt))[:, None]
        vel = (vel + self.accel[k] * np.float32(dt)) * damp
        pos = pos + vel * np.float32(dt)
        g = self.ground[k]
        below = pos[:, 1] < g
        pos[below, 1] = g[below]
        up = below & (vel[:, 1] < 0)
        vel[up, 1] = -vel[up, 1] * self.rest[k[up]]
        vel[up, 0] *= 1 - self.fric[k[up]]
        vel[up, 2] *= 1 - self.fric[k[up]]
        ramp = self.curve[k] & (life > 0)
        s = (age[ramp] / life[ramp]).astype(np.float32)[:, None]
        kr = k[ramp]
        color[ramp] = self.c0[kr] + (self.c1[kr] - self.c0[kr]) * s
        size[ramp] = self.s0[kr] + (self.s1[kr] - self.s0[kr]) * s[:, 0]
        self.pos, self.vel, self.color, self.size, self.age, self.life, self.kind = pos, vel, color, size, age, life, k


def run(quick: bool = False) -> list[Result]:
    from kinema.particles import ParticlePool

    n = 250_000 if quick else 1_000_000
    reps = 5 if quick else 15
    pool = ParticlePool(n, _kinds())
    _fill(pool, n)
    arrays = pool.kinds.arrays()
    ref = NumpyPool(pool, arrays)
    pool.step(DT)
    ref.step(DT)
    assert pool.count == len(ref.pos)
    for a, b in ((pool.pos, ref.pos), (pool.vel, ref.vel), (pool.color, ref.color), (pool.size, ref.size)):
        assert np.abs(a[: pool.count] - b).max() < 1e-4, "kinema and NumPy disagree"

    rng = np.random.default_rng(1)
    spare = ParticlePool(n, pool.kinds)
    _fill(spare, n, seed=2)

    def step() -> None:
        removed = pool.step(DT)
        if removed:  # re-emit as many as died (copies from a prepared pool)
            s = slice(0, removed)
            pool.add(spare.kind[s], spare.pos[s], vel=spare.vel[s], size=spare.size[s], color=spare.color[s], life=spare.life[s])

    bytes_pp = 60 + 52  # one pass; the expired are listed from L1 (see the module docstring)
    best_bw = best_nb = 0.0
    best_k = np.inf
    for _ in range(3 if quick else 5):  # alternate bandwidth and steps (shared machine)
        best_bw = max(best_bw, measure_copy_gbs(128 if quick else 512, 2))
        best_nb = max(best_nb, _numba_copy_gbs(128 if quick else 512, 2))
        t, _ = timeit(step, reps=reps, warmup=1)
        best_k = min(best_k, t)
    deaths = int(n * 0.002)
    pool.stable = True
    t_stable, _ = timeit(step, reps=reps, warmup=1)
    pool.stable = False
    t_np, _ = timeit(lambda: ref.step(DT), reps=3 if quick else 5, warmup=1)
    hz = 1 / best_k
    bound_hz = best_bw * 1e9 / (bytes_pp * n)
    return [
        Result(f"particles_update_{n // 1000}k", hz, "Hz", peer="memory-bandwidth bound", peer_value=bound_hz,
               notes=f"{n} particles, {bytes_pp:.0f} B/particle/step at {best_bw:.1f} GB/s -> bound {bound_hz:.0f} Hz; ~{deaths} deaths re-emitted per step"),
        Result(f"particles_update_{n // 1000}k_vs_numba_copy", hz, "Hz", peer="bound at the numba copy-loop bandwidth",
               peer_value=best_nb * 1e9 / (bytes_pp * n), notes=f"numba copy loop {best_nb:.1f} GB/s (pays write-allocate, like the kernel)"),
        Result(f"particles_update_{n // 1000}k_stable", 1 / t_stable, "Hz", peer="default (swap-remove) pool", peer_value=hz,
               notes="order-keeping compaction: every survivor after the first hole moves"),
        Result(f"particles_update_{n // 1000}k_vs_numpy", hz, "Hz", peer="NumPy implementation", peer_value=1 / t_np,
               notes=f"NumPy {1 / t_np:.1f} Hz (its pool shrinks: no re-emission, which favours it)"),
    ]
