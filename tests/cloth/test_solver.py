"""kinema's cloth solver against analytic results: sag of a hanging strip, a cloth resting on a
sphere, long runs at the largest step, friction on a slope, self-collision, soft-body bounce."""

import math

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.math import quat
from kinema.physics.cloth import MAX_DT, MAX_SUBSTEP, Cloth, SoftBody, grid_mesh

G = 9.81


def _strip(solver: str, W=3, H=20, L0=0.05, m=0.01, ks=100.0, **kw):
    """A strip hanging from its top row, structural springs only: every column is a chain whose
    segment k (counted from the bottom) carries k masses, so it stretches by k m g / ks."""
    pos, faces = grid_mesh(W, H, (W * L0, H * L0), plane="xy")
    c = Cloth(pos, faces, mass=m, solver=solver, gravity=(0, -G, 0), **kw)
    idx = np.arange(len(pos)).reshape(H + 1, W + 1)
    pairs = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                            np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1)])
    c._append_springs(pairs, ks, 0.05, 0)
    for i in idx[0]:
        c.set_mass(int(i), 0.0)
    return c, m * G / ks * H * (H + 1) / 2, H * L0


@pytest.mark.parametrize("solver,kw", [("xpbd", dict(damping=2.0)),
                                       ("book", dict(book_max_substep=0.002, linear_damping=-0.02))])
def test_hanging_strip_sag(solver, kw):
    c, stretch, length = _strip(solver, dt=1 / 60, **kw)
    c.step(600)  # 10 s: settled
    assert np.abs(c.v).max() < 1e-3
    sim = -c.x[-(4):, 1] - length  # the bottom row
    assert np.all(np.abs(sim - stretch) < 0.02 * stretch), (sim, stretch)
    # every column hangs straight down (no horizontal drift)
    assert np.allclose(c.x[:, 0], c.x0[:, 0], atol=1e-9)


def test_cloth_dropped_on_sphere_rests_without_penetration():
    R, thickness = 0.5, 0.01
    c = Cloth.grid(24, 24, (1.6, 1.6), thickness=thickness, dt=1 / 60, substeps=8, damping=1.0, friction=0.4)
    c.x[:] = c.x0 + [-0.8, 0.7, -0.8]
    c.x0[:] = c.x
    c.colliders.add_sphere((0, 0, 0), R)
    c.colliders.add_plane((0, 1, 0), 0.7)  # the floor at y = -0.7
    worst = np.inf
    for _ in range(360):  # 6 s
        c.step()
        worst = min(worst, float(np.linalg.norm(c.x, axis=1).min()))
    assert worst > R - thickness  # never inside by more than the thickness
    assert worst > R              # in fact kinema keeps the thickness outside
    d = np.linalg.norm(c.x, axis=1)
    assert np.isclose(d.min(), R + thickness, atol=2e-3)  # resting on it
    top = np.argmin(np.linalg.norm(c.x0[:, [0, 2]], axis=1))
    assert np.isclose(c.x[top, 1], R + thickness, atol=5e-3)  # the middle sits on the top of the sphere
    assert np.abs(c.v).max() < 0.05
    assert c.x[:, 1].min() >= -0.7 + thickness - 1e-9


def test_1e5_steps_at_largest_step_no_nan_energy_bounded():
    dt = MAX_DT
    substeps = int(math.ceil(dt / MAX_SUBSTEP - 1e-9))
    c = Cloth.grid(6, 6, (0.6, 0.6), plane="xy", dt=dt, substeps=substeps, iterations=1, damping=0.0, ks=2000.0)
    c.set_mass(0, 0.0)
    c.set_mass(6, 0.0)
    c.colliders.add_sphere((0.3, -0.5, 0.05), 0.2)
    e0 = c.energy()
    emax, emin = e0, e0
    for _ in range(100):
        c.step(1000)
        e = c.energy()
        assert np.isfinite(e)
        emax, emin = max(emax, e), min(emin, e)
    assert np.all(np.isfinite(c.x)) and np.all(np.isfinite(c.v))
    assert emax <= e0 + 1e-6 * abs(e0) + 1e-9  # never gains energy (XPBD only dissipates)
    # and it hangs: below the pins, above what the springs allow
    assert emin > e0 - c.mass.sum() * G * 2.0


def test_step_limits_are_errors():
    with pytest.raises(InputError):
        Cloth.grid(2, 2, dt=0.05)
    with pytest.raises(InputError):
        Cloth.grid(2, 2, dt=1 / 30, substeps=2)


@pytest.mark.parametrize("mu,slides", [(0.8, False), (0.3, True)])
def test_friction_on_a_slope(mu, slides):
    """A free triangle on a 30° slope: it stays if tan 30° = 0.577 < mu_s, else slides with a = g(sin − mu_k cos)."""
    th = math.radians(30.0)
    n = np.array([-math.sin(th), math.cos(th), 0.0])
    c = Cloth(np.array([[0, 0, 0], [0.01, 0, 0], [0, 0, 0.01]]) @ np.eye(3), [[0, 2, 1]], friction=mu, kinetic_friction=mu,
              thickness=0.0, damping=0.0, dt=1 / 60, substeps=8)
    c._append_springs([[0, 1], [1, 2], [2, 0]], np.inf, 0.0, 0)
    # lay it on the slope n·p = 0 (rotate about z by 30°)
    q = quat.from_axis_angle((0, 0, 1), th)
    c.x[:] = quat.rotate(q, c.x0)
    c.x0[:] = c.x
    c.colliders.add_plane(n, 0.0)
    c.step(60)
    moved = np.linalg.norm(c.x - c.x0, axis=1).max()
    if not slides:
        assert moved < 1e-9
    else:
        expect = 0.5 * G * (math.sin(th) - mu * math.cos(th)) * 1.0**2
        assert abs(moved - expect) < 0.03 * expect


def test_self_collision_keeps_layers_apart():
    """Two sheets 4 cm apart, the lower pinned everywhere: the upper falls onto it and stays above it
    only with self-collision."""
    def run(self_collision):
        p1, f1 = grid_mesh(8, 8, (0.4, 0.4))
        p2 = p1 + [0.025, 0.04, 0.025]
        pos = np.concatenate([p1, p2])
        faces = np.concatenate([f1, f1 + len(p1)])
        c = Cloth.from_arrays(pos, faces, thickness=0.01, self_collision=self_collision, dt=1 / 60, substeps=8, ks=np.inf)
        for i in range(len(p1)):
            c.set_mass(i, 0.0)
        c.step(60)
        return c.x[len(p1):, 1].min()
    assert run(True) > 0.015
    assert run(False) < -0.1


def test_normals_rebuilt_every_step():
    c = Cloth.grid(5, 5, (1, 1))
    c.set_mass(0, 0.0)
    n0 = c.normals.copy()
    c.step(10)
    assert not np.allclose(c.normals, n0)
    assert np.allclose(np.linalg.norm(c.normals, axis=1), 1.0)


def test_soft_body_springs_back_with_its_frequency():
    """A free point on a zero-length spring of stiffness k (per unit mass) oscillates at ω = √k."""
    k = 400.0  # ω = 20 rad/s, period 0.314 s
    sb = SoftBody(np.zeros((1, 3)), np.zeros((0, 3), int), shape_stiffness=k, gravity=(0, 0, 0), damping=0.0,
                  dt=1 / 120, substeps=4)
    sb.x[0] = [0.1, 0, 0]
    xs = []
    for _ in range(120):
        sb.step()
        xs.append(sb.x[0, 0])
    xs = np.array(xs)
    crossings = np.where(np.diff(np.sign(xs)) != 0)[0]
    period = 2 * np.mean(np.diff(crossings)) / 120
    assert abs(period - 2 * math.pi / 20.0) < 0.03 * (2 * math.pi / 20.0)
    assert np.abs(xs).max() <= 0.1 + 1e-9  # no energy gain


def test_soft_body_follows_animated_targets():
    pos, faces = grid_mesh(3, 3, (0.3, 0.3))
    sb = SoftBody.from_arrays(pos, faces, shape_stiffness=2000.0, gravity=(0, 0, 0), damping=5.0)
    for i in range(60):
        sb.targets = pos + [0.01 * i, 0, 0]
        sb.step()
    sb.step(120)
    assert np.allclose(sb.x, pos + [0.59, 0, 0], atol=1e-3)


def test_pinned_points_follow_transform_over_substeps():
    from kinema.math import mat4

    c = Cloth.grid(4, 4, (1, 1), plane="xy", ks=1e4, damping=2.0)
    c.set_mass(0, 0.0)
    c.set_mass(4, 0.0)
    c.place()
    for i in range(1, 51):
        c.transform = mat4.translation((0.01 * i, 0, 0))
        c.step(2)
        assert np.allclose(c.x[[0, 4]], c.x0[[0, 4]] + [0.01 * i, 0, 0])  # the pins are there at the end of the steps
    c.step(240)
    assert abs(c.x[5:, 0].mean() - c.x0[5:, 0].mean() - 0.5) < 0.01  # the rest dragged along  # dragged along by the springs


def test_fixed_step_accumulator_is_frame_rate_independent():
    a = Cloth.grid(6, 6, (0.5, 0.5), plane="xy", dt=1 / 60)
    b = Cloth.grid(6, 6, (0.5, 0.5), plane="xy", dt=1 / 60)
    for c in (a, b):
        c.set_mass(0, 0.0)
        c.colliders.add_sphere((0.25, -0.4, 0.0), 0.1)
    for _ in range(30):
        assert a.advance(1 / 30) == 2
        b.advance(1 / 60)
        b.advance(1 / 60)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)


def test_bad_input_is_an_error():
    with pytest.raises(InputError, match="positions"):
        Cloth(np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(InputError, match="face index"):
        Cloth(np.zeros((3, 3)), [[0, 1, 3]])
    with pytest.raises(InputError, match="masses"):
        Cloth(np.zeros((3, 3)), [[0, 1, 2]], mass=-1.0)
    with pytest.raises(InputError, match="solver"):
        Cloth(np.zeros((3, 3)), [[0, 1, 2]], solver="verlet")
    with pytest.raises(TypeError, match="no setting"):
        Cloth(np.zeros((3, 3)), [[0, 1, 2]], stiffnes=3)


def _inside_box(p, centre, q, half):
    local = quat.rotate(quat.conjugate(q), p - centre)
    return np.max(np.abs(local) - half, axis=1)  # < 0 inside


def test_cloth_on_a_turned_box_and_a_capsule():
    thickness = 0.01
    q = quat.from_axis_angle((0, 1, 0), 0.5)
    c = Cloth.grid(16, 16, (1.0, 1.0), thickness=thickness, damping=1.0)
    c.x[:] = c.x0 + [-0.5, 0.4, -0.5]
    c.x0[:] = c.x
    c.colliders.add_box((0, 0, 0), (0.6, 0.4, 0.6), q)  # top face at y = 0.2
    c.capsules = np.array([[-0.6, 0.3, 0.0, 0.6, 0.3, 0.0, 0.05]])  # a bar over the box
    worst_box, worst_cap = np.inf, np.inf
    for _ in range(120):
        c.step()
        worst_box = min(worst_box, float(_inside_box(c.x, np.zeros(3), q, np.array([0.3, 0.2, 0.3])).min()))
        d = np.linalg.norm(c.x[:, [1, 2]] - [0.3, 0.0], axis=1) - 0.05  # the bar runs along x
        worst_cap = min(worst_cap, float(d[np.abs(c.x[:, 0]) <= 0.6].min(initial=np.inf)))
    assert worst_box > -1e-9 and worst_cap > -1e-9  # never inside either (kinema keeps the thickness outside)
    assert np.isclose(c.x[:, 1].max(), 0.35 + thickness, atol=3e-3)  # draped over the bar's top


def test_chain_between_two_pins_hangs_in_a_catenary():
    """An inextensible chain of length L between supports S apart sags by a(cosh(S/2a) − 1), with
    L = 2a sinh(S/2a). XPBD converges to it with small steps: 16 substeps here (at the default 8 the
    40-link chain stretches ~4 % and sags 4 % too much; see docs/differences.md)."""
    N, L, S = 40, 1.0, 0.8
    x = np.stack([np.linspace(0, L, N + 1), np.zeros(N + 1), np.zeros(N + 1)], 1)
    c = Cloth(x, np.zeros((0, 3), int), mass=0.01, damping=3.0, dt=1 / 60, substeps=16, iterations=2)
    c._append_springs(np.stack([np.arange(N), np.arange(1, N + 1)], 1), np.inf, 0.0, 0)
    c.set_mass(0, 0.0)
    c.set_mass(N, 0.0)
    pins = x.copy()
    for k in range(60):  # bring the supports together over one second
        pins[N, 0] = L - (L - S) * (k + 1) / 60
        c.pins = pins.copy()
        c.step()
    c.step(600)
    lo, hi = 0.01, 10.0
    for _ in range(200):
        a = 0.5 * (lo + hi)
        lo, hi = (a, hi) if 2 * a * math.sinh(S / (2 * a)) > L else (lo, a)
    sag = a * (math.cosh(S / (2 * a)) - 1)
    assert np.abs(c.v).max() < 1e-4
    assert abs(-c.x[N // 2, 1] - sag) < 0.02 * sag
    # and the shape: every point on the catenary through the supports
    xs = c.x[:, 0] - S / 2
    assert np.allclose(c.x[:, 1], a * (np.cosh(xs / a) - np.cosh(S / (2 * a))), atol=0.02 * sag)
