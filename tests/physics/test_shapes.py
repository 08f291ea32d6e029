"""Mass properties and body-state basics (spec ch07 §4 tests 1, 2; §0.5)."""

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.math import quat
from kinema.physics import World, box, capsule, sphere
from kinema.physics.shapes import book_box_inertia, box_mass_inertia, capsule_mass_inertia, sphere_mass_inertia


def test_box_mass_and_inertia_spec_test_1():
    m, inertia = box_mass_inertia((2, 1, 3), density=1.0)
    assert m == 6.0
    # correct solid box: m (sy² + sz²) / 12 ...; the book's is 12x that
    np.testing.assert_allclose(inertia, [6 * 10 / 12, 6 * 13 / 12, 6 * 5 / 12])
    np.testing.assert_allclose(1 / book_box_inertia((2, 1, 3)), [1 / 60, 1 / 78, 1 / 30])
    np.testing.assert_allclose(book_box_inertia((2, 1, 3)) / inertia, 12.0)


def _voxel_inertia(inside, lo, hi, n=70):
    g = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    x, y, z = np.meshgrid(*g, indexing="ij")
    cell = np.prod([(b - a) / (n - 1) for a, b in zip(lo, hi)])
    m = inside(x, y, z)
    vol = m.sum() * cell
    ixx = ((y**2 + z**2) * m).sum() * cell
    iyy = ((x**2 + z**2) * m).sum() * cell
    return vol, ixx / vol, iyy / vol


def test_capsule_and_sphere_against_voxel_integration():
    r, hl = 0.1, 0.2
    m, inertia = capsule_mass_inertia(r, hl, density=1.0)

    def inside(x, y, z):
        yc = np.clip(y, -hl, hl)
        return (x**2 + (y - yc) ** 2 + z**2) <= r * r

    vol, ixx, iyy = _voxel_inertia(inside, (-r, -hl - r, -r), (r, hl + r, r))
    assert m == pytest.approx(vol, rel=0.02)
    assert inertia[0] / m == pytest.approx(ixx, rel=0.02)
    assert inertia[1] / m == pytest.approx(iyy, rel=0.02)
    assert inertia[0] == inertia[2]
    ms, isph = sphere_mass_inertia(0.5, density=2.0)
    assert ms == pytest.approx(2.0 * 4 / 3 * np.pi * 0.125)
    np.testing.assert_allclose(isph, 0.4 * ms * 0.25)


def test_bad_dimensions_are_input_errors():
    with pytest.raises(InputError):
        box((1, 0, 1))
    with pytest.raises(InputError):
        sphere(-1)
    with pytest.raises(InputError):
        capsule(0.1, -1)


def test_world_inverse_inertia_is_r_inv_i_rt():
    w = World()
    q = quat.from_axis_angle([0.3, 1.0, -0.2], 0.9)
    w.add_body(box((1, 2, 3)), (0, 0, 0), q, density=1.0)
    b = w.bodies
    r = b.rotation()[0]
    inv_body = np.diag(b.inv_inertia[0])
    np.testing.assert_allclose(b.world_inverse_inertia()[0], r @ inv_body @ r.T, atol=1e-15)
    # R is the rotation the quaternion applies to body vectors
    v = np.array([0.1, -0.4, 0.7])
    np.testing.assert_allclose(r @ v, quat.rotate(q, v), atol=1e-15)
    np.testing.assert_allclose(b.world_inertia()[0] @ b.world_inverse_inertia()[0], np.eye(3), atol=1e-12)


def test_mass_override_scales_inertia():
    w = World()
    w.add_body(box((1, 1, 1)), (0, 0, 0), mass=3.0)
    assert w.bodies.mass[0] == 3.0
    np.testing.assert_allclose(1 / w.bodies.inv_inertia[0], 3.0 * 2 / 12)
