"""Pool, kernels, emitters and behaviours: counts, rates, determinism, physics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.particles import (
    BoxShape, Emitter, Kind, MeshSurfaceShape, ParticlePool, ParticleSystem, PointShape, Proximity, RingShape, SphereShape,
)


def test_emission_rate_over_10_s_within_1_percent():
    for rate, dt in ((37.3, 1 / 60), (500.0, 1 / 30), (250.0, 0.007)):
        ps = ParticleSystem(100_000, [Kind("a")], dt=dt)
        e = Emitter([0], rate=rate, life=(100, 100))
        ps.emitters.append(e)
        ps.advance(10.0)
        steps = ps.clock.steps_taken
        assert abs(e.emitted - rate * steps * dt) <= 1          # carry-over: within one particle
        assert abs(e.emitted - rate * 10.0) <= 0.01 * rate * 10.0
        assert ps.pool.count == e.emitted


def test_bursts_fire_once_when_the_clock_passes():
    ps = ParticleSystem(1000, [Kind("a")], dt=0.1)
    e = Emitter([0], rate=0.0, bursts=[(0.0, 5), (0.25, 7), (0.95, 1)], life=(10, 10))
    ps.emitters.append(e)
    ps.advance(0.2)
    assert ps.pool.count == 5
    ps.advance(0.1)
    assert ps.pool.count == 12
    ps.advance(5.0)
    assert ps.pool.count == 13


def test_count_never_exceeds_the_pool():
    ps = ParticleSystem(64, [Kind("a", accel=(0, -9.8, 0))], dt=0.01)
    e = Emitter([0], rate=10_000, life=(0.5, 2.0))
    ps.emitters.append(e)
    peak = 0
    for _ in range(300):
        ps.step()
        peak = max(peak, ps.pool.count)
        assert ps.pool.count <= 64
    assert peak == 64 and ps.pool.dropped > 0
    assert e.emitted + ps.pool.dropped == pytest.approx(10_000 * 3.0, abs=1)


def test_no_nan_in_a_million_steps():
    kinds = [
        Kind("spark", accel=(0, -9.8, 0), drag=0.5, ground=0.0, restitution=0.6, friction=0.2),
        Kind("smoke", accel=(0, 2.0, 0), drag=1.5, color_ramp=((0.3, 0.3, 0.3, 1), (0, 0, 0, 0)), size_ramp=(1, 4)),
        Kind("huge_drag", drag=1e6),                   # damping clamps at 0, never negative or inf
    ]
    pool = ParticlePool(256, kinds)
    rng = np.random.default_rng(5)
    steps = 0
    while steps < 1_000_000:
        free = pool.free
        if free:
            pool.add(rng.integers(0, 3, free), rng.uniform(-1, 3, (free, 3)), vel=rng.normal(0, 20, (free, 3)),
                     life=np.where(rng.random(free) < 0.3, 0.0, rng.uniform(0.01, 5.0, free)))
        pool.step(1 / 120, steps=1000)
        steps += 1000
        for col in ("pos", "vel", "color", "size"):
            assert np.isfinite(pool.live(col)).all(), col
        assert (pool.live("pos")[pool.live("kind") == 0][:, 1] >= 0).all()
    assert pool.count > 0


def test_deterministic_for_a_seed():
    def run(seed):
        ps = ParticleSystem(5000, [Kind("a", accel=(0, -1, 0)), Kind("b", drag=0.3)], dt=1 / 50)
        ps.emitters.append(Emitter([0, 1], weights=[1, 3], rate=300, shape=SphereShape(2.0), spread=0.4, speed=(1, 5), life=(0.5, 1.5), size=(1, 2), seed=seed))
        ps.advance(2.0)
        return ps.pool.live("pos").copy(), ps.pool.live("kind").copy()

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[0].shape != c[0].shape or not np.array_equal(a[0], c[0])
    # The type weights 1:3 show in the mix.
    assert np.mean(a[1] == 1) == pytest.approx(0.75, abs=0.05)


def test_projectile_matches_the_closed_form():
    # Semi-implicit Euler: x_n = v0 n h + a h² n(n+1)/2.
    pool = ParticlePool(1, [Kind("a", accel=(0, -10, 0))])
    pool.add(0, [0, 0, 0], vel=(3, 20, 0))
    h, n = 0.01, 150
    pool.step(h, steps=n)
    assert pool.pos[0, 0] == pytest.approx(3 * n * h, rel=1e-5)
    assert pool.pos[0, 1] == pytest.approx(20 * n * h - 10 * h * h * n * (n + 1) / 2, rel=1e-4)
    assert pool.vel[0, 1] == pytest.approx(20 - 10 * n * h, rel=1e-5)


def test_drag_decays_geometrically_and_ground_bounces():
    pool = ParticlePool(2, [Kind("d", drag=2.0), Kind("b", accel=(0, -10, 0), ground=0.0, restitution=0.5, friction=0.25)])
    pool.add(0, [0, 0, 0], vel=(1, 0, 0))
    pool.add(1, [0, 0.001, 0], vel=(4, -10, 0))
    pool.step(0.01)
    assert pool.vel[0, 0] == pytest.approx(0.98, abs=1e-6)
    assert pool.pos[1, 1] == 0.0                                  # put back on the ground
    assert pool.vel[1, 1] == pytest.approx(0.5 * 10.1, abs=1e-5)  # bounced with restitution
    assert pool.vel[1, 0] == pytest.approx(3.0, abs=1e-6)         # friction took a quarter


def test_smoke_rises_and_fades_through_its_ramp():
    pool = ParticlePool(4, [Kind("smoke", accel=(0, 3, 0), color_ramp=((0.4, 0.4, 0.4, 1), (0, 0, 0, 0)), size_ramp=(2, 10))])
    pool.add(0, [0, 0, 0], life=2.0)
    for _ in range(50):
        pool.step(0.02)                                          # 1 s: half its life
    np.testing.assert_allclose(pool.color[0], [0.2, 0.2, 0.2, 0.5], atol=1e-5)
    assert pool.size[0] == pytest.approx(6.0, abs=1e-4)
    assert pool.pos[0, 1] > 1.0 and pool.vel[0, 1] > 0


def test_shapes_sample_where_they_should():
    rng = np.random.default_rng(0)
    p, _ = SphereShape(2.0, (1, 2, 3)).sample(rng, 4000)
    r = np.linalg.norm(p - [1, 2, 3], axis=1)
    assert r.max() <= 2.0 and np.median(r) == pytest.approx(2.0 * 0.5 ** (1 / 3), rel=0.05)  # uniform in the ball
    p, n = SphereShape(2.0, surface=True).sample(rng, 100)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 2.0)
    p, _ = BoxShape((1, 2, 3), (5, 0, 0)).sample(rng, 2000)
    assert (np.abs(p - [5, 0, 0]) <= [1, 2, 3]).all() and (np.ptp(p, axis=0) > [1.9, 3.9, 5.9]).all()
    p, n = RingShape(3.0, (0, 5, 0)).sample(rng, 500)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 2]), 3.0)
    np.testing.assert_allclose(p[:, 1], 5.0)
    np.testing.assert_allclose(n, (p - [0, 5, 0]) / 3.0, atol=1e-12)   # outward, in the xz plane
    p, _ = PointShape((1, 1, 1)).sample(rng, 3)
    np.testing.assert_array_equal(p, np.ones((3, 3)))
    # Mesh surface: two triangles, areas 1 and 3 -> a quarter of the points on the first.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [10, 0, 0], [13, 0, 0], [10, 2, 0]], float)
    ms = MeshSurfaceShape(v, np.array([[0, 1, 2], [3, 4, 5]]))
    p, n = ms.sample(rng, 8000)
    assert np.mean(p[:, 0] < 5) == pytest.approx(0.25, abs=0.02)
    assert np.allclose(p[:, 2], 0) and np.allclose(np.abs(n[:, 2]), 1)
    with pytest.raises(ValueError):
        MeshSurfaceShape(v, np.array([[0, 1, 9]]))


def test_spread_cone_and_attached_frame():
    from kinema.math import mat4

    e = Emitter([0], spread=math.radians(20), direction=(0, 1, 0), speed=(2, 2), seed=3)
    world = mat4.rotation_z(math.pi / 2) @ mat4.translation((10, 0, 0))  # up becomes -x (LH row-vector), then moved
    e.attach(world)
    pool = ParticlePool(1000, [Kind("a")])
    e.emit(pool, 1000)
    np.testing.assert_allclose(pool.live("pos"), np.tile([10, 0, 0], (1000, 1)), atol=1e-5)
    v = pool.live("vel") / 2
    axis = np.array([0, 1, 0, 0]) @ world
    cosang = v @ axis[:3]
    assert cosang.min() >= math.cos(math.radians(20)) - 1e-5 and cosang.min() < math.cos(math.radians(18))
    np.testing.assert_allclose(np.linalg.norm(pool.live("vel"), axis=1), 2, rtol=1e-5)


def test_proximity_behaviour_follows_a_moving_point():
    ps = ParticleSystem(10, [Kind("stand"), Kind("duck")], dt=0.1)
    ps.pool.add(0, [[0, 7.5, 0], [100, 7.5, 0]])
    ps.behaviours.append(Proximity(0, 1, 40.0, point=lambda t: (100 * min(t, 1.0), 50, 0)))
    ps.step()
    np.testing.assert_array_equal(ps.pool.live("kind"), [1, 0])
    ps.advance(1.0)
    np.testing.assert_array_equal(ps.pool.live("kind"), [0, 1])


def test_bad_input_is_refused():
    with pytest.raises(ValueError):
        ParticlePool(0)
    with pytest.raises(ValueError):
        Emitter([])
    with pytest.raises(ValueError):
        Emitter([0, 1], weights=[0, 0])
    pool = ParticlePool(4, [Kind("a")])
    with pytest.raises(ValueError, match="not defined"):
        pool.add(3, [0, 0, 0])
    with pytest.raises(ValueError):
        ParticleSystem(4, [Kind("a"), Kind("a")])


def test_stable_and_swap_remove_pools_hold_the_same_particles():
    def run(stable):
        ps = ParticleSystem(3000, [Kind("a", accel=(0, -9.8, 0), ground=0.0, restitution=0.5),
                                   Kind("b", drag=0.5, color_ramp=((1, 1, 1, 1), (0, 0, 0, 0)), size_ramp=(1, 2))],
                            dt=1 / 60, stable=stable)
        ps.emitters.append(Emitter([0, 1], rate=900, shape=BoxShape((1, 1, 1), (0, 2, 0)), spread=1.0, speed=(1, 4), life=(0.2, 2.0), seed=4))
        ps.advance(3.0)
        p = ps.pool
        rows = np.c_[p.live("pos"), p.live("vel"), p.live("color"), p.live("size"), p.live("age"), p.live("kind")]
        return rows[np.lexsort(rows.T[::-1])]

    a, b = run(True), run(False)
    assert len(a) > 900
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)


def _numpy_step(cols, kinds, dt, stable=False):
    """Independent reference of one update step (NumPy, per-type parameters by fancy indexing),
    then the swap-remove arrangement written as the plain scan: going up, each expired slot is
    filled from the end (and checked again); ``stable``: the survivors in order."""
    pos, vel, color, size, age, life, kind = (c.copy() for c in cols)
    a = [np.array([getattr(k, f) for k in kinds], np.float32) for f in ("drag", "restitution", "friction")]
    drag, rest, fric = a
    accel = np.array([k.accel for k in kinds], np.float32)
    ground = np.array([-np.inf if k.ground is None else k.ground for k in kinds], np.float32)
    ramp_t = np.array([k.color_ramp is not None for k in kinds])
    c0 = np.array([k.color_ramp[0] if k.color_ramp else (1, 1, 1, 1) for k in kinds], np.float32)
    c1 = np.array([k.color_ramp[1] if k.color_ramp else (1, 1, 1, 1) for k in kinds], np.float32)
    s0 = np.array([k.size_ramp[0] if k.size_ramp else 1 for k in kinds], np.float32)
    s1 = np.array([k.size_ramp[1] if k.size_ramp else 1 for k in kinds], np.float32)
    h = np.float32(dt)
    age += dt
    damp = np.maximum(np.float32(0), np.float32(1) - drag[kind] * h)[:, None]
    vel = (vel + accel[kind] * h) * damp
    pos = pos + vel * h
    below = pos[:, 1] < ground[kind]
    pos[below, 1] = ground[kind][below]
    up = below & (vel[:, 1] < 0)
    vel[up, 1] *= -rest[kind][up]
    vel[up, 0] *= 1 - fric[kind][up]
    vel[up, 2] *= 1 - fric[kind][up]
    r = ramp_t[kind] & (life > 0)
    s = (age[r] / life[r]).astype(np.float32)
    color[r] = c0[kind[r]] + (c1[kind[r]] - c0[kind[r]]) * s[:, None]
    size[r] = s0[kind[r]] + (s1[kind[r]] - s0[kind[r]]) * s
    out = [pos, vel, color, size, age, life, kind]
    if stable:
        alive = ~((life > 0) & (age >= life))
        return [c[alive] for c in out]
    n, i = len(kind), 0
    while i < n:
        if out[5][i] > 0 and out[4][i] >= out[5][i]:
            n -= 1
            for c in out:
                c[i] = c[n]
        else:
            i += 1
    return [c[:n] for c in out]


@pytest.mark.parametrize("n_types,stable", [(1, False), (3, False), (5, False), (9, False), (5, True)])
def test_update_kernel_matches_numpy_and_the_swap_order(n_types, stable):
    # 1, 3, 5 types run the select paths padded to 1, 4 and 8 types; 9 the general one. 1300
    # particles: several kernel blocks and a partial one; ~10 % expire in the step. A stable pool
    # keeps the survivors in order instead.
    rng = np.random.default_rng(n_types)
    kinds = [Kind(f"k{t}", accel=tuple(rng.normal(0, 5, 3)), drag=float(rng.uniform(0, 3)),
                  ground=None if t % 2 else float(rng.uniform(-1, 0)), restitution=float(rng.uniform(0, 1)),
                  friction=float(rng.uniform(0, 0.5)),
                  color_ramp=(tuple(rng.random(4)), tuple(rng.random(4))) if t % 3 != 1 else None,
                  size_ramp=tuple(rng.uniform(0.5, 3, 2)) if t % 3 != 1 else None) for t in range(n_types)]
    n = 1300
    pool = ParticlePool(n, kinds, stable=stable)
    life = np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0.05, 2.0, n))
    pool.add(rng.integers(0, n_types, n), rng.uniform(-1, 1, (n, 3)), vel=rng.normal(0, 3, (n, 3)),
             size=rng.uniform(0.5, 2, n), color=rng.random((n, 4)), life=life)
    pool.age[:n] = rng.uniform(0, 1, n) * life * 1.1
    cols = [pool.live(c).copy() for c in ("pos", "vel", "color", "size", "age", "life", "kind")]
    ref = _numpy_step(cols, kinds, 0.02, stable)
    removed = pool.step(0.02)
    assert removed == n - len(ref[0]) and removed > 50
    for name, want in zip(("pos", "vel", "color", "size", "age", "life", "kind"), ref):
        np.testing.assert_allclose(pool.live(name), want, rtol=1e-6, atol=1e-6, err_msg=name)
