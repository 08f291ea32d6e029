"""The book's cloth model (spec ch12-14 §6 items 14-27): numbers worked by hand from the spec."""

import numpy as np
import pytest

from kinema.math import mat4
from kinema.physics import Colliders
from kinema.physics.cloth import Cloth, SoftBody, cross_pairs, edge_pairs, grid_mesh


def _two_points(p1, p2, ks=8.0, kd=0.5):
    c = Cloth(np.array([p1, p2], float), np.zeros((0, 3), int), solver="book")
    c.add_spring(0, 1, ks, kd)
    return c


def test_grid_springs_320_unique_600_naive():  # item 14
    pos, faces = grid_mesh(10, 10, (10.0, 10.0))
    assert len(pos) == 121 and len(faces) == 200
    e = edge_pairs(faces, len(pos))
    assert len(e) == 320 and 3 * len(faces) == 600
    lengths = np.sort(np.linalg.norm(pos[e[:, 1]] - pos[e[:, 0]], axis=1))
    assert np.allclose(lengths[:220], 1.0) and np.allclose(lengths[220:], np.sqrt(2.0))  # 110 + 110 edges, 100 diagonals
    c = Cloth.from_arrays(pos, faces, springs="edges")
    assert len(c.springs) == 320
    assert np.allclose(c.rest, np.linalg.norm(pos[c.springs[:, 1]] - pos[c.springs[:, 0]], axis=1))
    # cross springs: the other diagonal of each quad (100) and the links over every interior edge
    x = cross_pairs(faces, len(pos))
    d = np.linalg.norm(pos[x[:, 1]] - pos[x[:, 0]], axis=1)
    assert np.sum(np.isclose(d, np.sqrt(2.0))) == 100
    assert not np.any(np.isclose(d, 1.0))


def test_spring_force_hooke_and_damping():  # item 15
    c = _two_points([0, 0, 0], [128, 0, 0], ks=0.4, kd=0.0)
    c.x[1] = [200, 0, 0]
    c.set_forces(0.0, None, None, None, False)
    assert np.allclose(c.force[0], [28.8, 0, 0]) and np.allclose(c.force[1], [-28.8, 0, 0])
    c.kd[:] = 0.5
    c.v[1] = [1, 0, 0]
    c.set_forces(0.0, None, None, None, False)
    assert np.allclose(c.force[0], [29.3, 0, 0]) and np.allclose(c.force[1], [-29.3, 0, 0])


def test_gravity_and_semi_implicit_step():  # item 16
    c = Cloth(np.zeros((1, 3)), np.zeros((0, 3), int), mass=2.0, solver="book")
    c.set_forces(0.0, (0, -9.8, 0), None, None, False)
    assert np.allclose(c.force[0], [0, -19.6, 0])
    c.process_forces(0.01)
    assert np.isclose(c.v[0, 1], -0.098) and np.isclose(c.x[0, 1], -0.00098)


def test_linear_damping():  # item 17
    c = Cloth(np.zeros((1, 3)), np.zeros((0, 3), int), solver="book")
    c.v[0] = [1, 0, 0]
    c.set_forces(-0.05, None, None, None, False)
    c.process_forces(0.01)
    assert np.isclose(c.v[0, 0], 0.9995)


@pytest.mark.parametrize("wind,expect", [((0, 0, 1), (0, 0, 1)), ((1, 0, 0), (0, 0, 0)), ((0.5, 0, 0.5), (0, 0, 0.5))])
@pytest.mark.parametrize("winding", [(0, 1, 2), (0, 2, 1)])
def test_wind_per_face(wind, expect, winding):  # item 18
    c = Cloth(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), [winding], solver="book")
    c.set_forces(0.0, None, wind, None, False)
    assert np.allclose(c.force, np.array(expect, float)[None].repeat(3, 0))


def test_hanging_spring_stretch():  # item 19
    c = _two_points([0, 0, 0], [0, -1, 0])
    c.set_mass(0, 0.0)
    for _ in range(6000):
        c.set_forces(-0.05, (0, -9.8, 0), None, None, False)
        c.process_forces(0.01)
    assert abs(-c.x[1, 1] - 1.0 - 1.2250) < 1e-4
    assert np.array_equal(c.x[0], [0, 0, 0])


def test_pinned_points_and_transform_all():  # item 20
    c = Cloth.grid(2, 2, (1.0, 1.0), solver="book")
    c.set_mass(0, 0.0)
    col = Colliders()
    col.add_sphere((0, 0, 0), 5.0)
    col.add_plane((0, 1, 0), 3.0)
    for _ in range(10):
        c.set_forces(-0.05, (0, -9.8, 0), (1, 2, 3), None, False)
        c.process_forces(0.02)
        c.process_collisions(col)
    assert np.array_equal(c.x[0], c.x0[0])
    M = mat4.translation((0, 10, 0))
    c.reset()
    c.set_forces(-0.05, (0, -9.8, 0), None, M, False)
    assert np.allclose(c.x[0], c.x0[0] + [0, 10, 0]) and np.array_equal(c.x[1:], c.x0[1:])
    c.set_forces(-0.05, (0, -9.8, 0), None, M, True)
    assert np.allclose(c.x, c.x0 + [0, 10, 0])


def test_add_spring_and_set_mass():  # item 21
    c = Cloth(np.eye(4)[:, :3], np.zeros((0, 3), int))
    assert c.add_spring(1, 2) and not c.add_spring(2, 1) and len(c.springs) == 1
    assert not c.add_spring(3, 3)
    assert c.ks[0] == 8.0 and c.kd[0] == 0.5 and np.isclose(c.rest[0], np.sqrt(2.0))
    c.set_mass(1, 0.0)
    assert c.inv_mass[1] == 0.0
    c.set_mass(1, 4.0)
    assert c.inv_mass[1] == 0.25
    before = c.mass.copy()
    c.set_mass(4, 7.0)
    assert np.array_equal(c.mass, before)


def test_sphere_collision():  # item 23
    col = Colliders()
    col.add_sphere((0, 0, 0), 40.0)
    c = Cloth(np.array([[10.0, 0, 0], [0, 40.0, 0]]), np.zeros((0, 3), int), solver="book")
    c.process_collisions(col)
    assert np.allclose(c.x[0], [40, 0, 0]) and np.allclose(c.v[0], [30, 0, 0])
    assert np.allclose(c.x[1], [0, 40, 0]) and np.allclose(c.v[1], 0)
    c = Cloth(np.array([[0.0, 90.0, 0]]), np.zeros((0, 3), int), solver="book")
    M = mat4.rotation_x(1.0) @ mat4.translation((0, 100, 0))  # rotation ignored, translation used
    c.process_collisions(col, M)
    assert np.allclose(c.x[0], [0, 60, 0])


def test_plane_collision():  # item 24
    col = Colliders()
    col.add_plane((0, 1, 0), 0.0)
    c = Cloth(np.array([[5.0, -3, 2]]), np.zeros((0, 3), int), solver="book")
    c.process_collisions(col)
    assert np.allclose(c.x[0], [5, 0, 2]) and np.allclose(c.v[0], [0, 3, 0])
    c = Cloth(np.array([[0.0, 5, 0]]), np.zeros((0, 3), int), solver="book")
    c.process_collisions(col, mat4.translation((0, 10, 0)))
    assert np.allclose(c.x[0], [0, 10, 0])


def test_reset_and_normals():  # item 25
    c = Cloth.grid(4, 4, (1, 1), solver="book")
    c.set_mass(0, 0)
    c.step(20)
    c.reset()
    assert np.array_equal(c.x, c.x0) and np.array_equal(c.v, np.zeros_like(c.v))
    c.step(5)
    n = c.normals
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # independent: the sum of the faces' cross products at each vertex
    ref = np.zeros_like(c.x)
    f = c.faces
    cr = np.cross(c.x[f[:, 1]] - c.x[f[:, 0]], c.x[f[:, 2]] - c.x[f[:, 0]])
    for k in range(3):
        np.add.at(ref, f[:, k], cr)
    assert np.allclose(n, ref / np.linalg.norm(ref, axis=1, keepdims=True))


def test_substeps_equal_explicit_calls_and_stability():  # item 26
    a = Cloth.grid(3, 3, (1, 1), plane="xy", solver="book", dt=0.04, book_max_substep=0.02, gravity=(0, -9.8, 0))
    b = Cloth.grid(3, 3, (1, 1), plane="xy", solver="book")
    for c in (a, b):
        c.set_mass(0, 0)
        c.set_mass(3, 0)
    a.step(3)
    for _ in range(6):
        b.set_forces(-0.05, (0, -9.8, 0), None, None, False)
        b.process_forces(0.02)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
    # constant acceleration from rest: one 0.04 step -> 0.0016 a, two 0.02 steps -> 0.0012 a
    one = Cloth(np.zeros((1, 3)), np.zeros((0, 3), int), solver="book", dt=0.04, book_max_substep=0.04, gravity=(0, -1.0, 0), linear_damping=0.0)
    two = Cloth(np.zeros((1, 3)), np.zeros((0, 3), int), solver="book", dt=0.04, book_max_substep=0.02, gravity=(0, -1.0, 0), linear_damping=0.0)
    one.step()
    two.step()
    assert np.isclose(one.x[0, 1], -0.0016) and np.isclose(two.x[0, 1], -0.0012)
    c = Cloth.grid(20, 20, (20, 20), plane="xy", solver="book", dt=0.02, gravity=(0, -9.8, 0))
    c.set_mass(0, 0)
    c.set_mass(20, 0)
    worst = 0.0
    for _ in range(50):  # 10 s
        c.step(10)
        worst = max(worst, float(c.strain().max()))
    assert np.all(np.isfinite(c.x)) and np.all(np.isfinite(c.v))
    # no spring can pull harder than twice the whole weight (a load applied suddenly, from rest)
    weight = 9.8 * c.mass.sum()
    assert worst * 8.0 * 1.0 < 2.0 * weight


def test_revert():  # item 27
    c = SoftBody(np.zeros((1, 3)), np.zeros((0, 3), int), solver="book")
    d = np.array([1.0, -2.0, 0.5])
    c.x[0] = d
    c.revert(0.2)
    assert np.allclose(c.x[0], 0.8 * d) and np.allclose(c.v[0], -0.2 * d)
    for _ in range(4):
        c.revert(0.2)
    assert np.allclose(c.x[0], 0.8**5 * d)
    M = mat4.translation((1, 0, 0))
    c.x[0] = 0
    c.v[0] = 0
    c.revert(0.5, M)
    assert np.allclose(c.x[0], [0.5, 0, 0])
