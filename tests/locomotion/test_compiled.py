"""The compiled locomotion kernel equals the NumPy path (blend space + root motion + foot IK)."""

import numpy as np

from kinema.anim import SceneAnimator
from kinema.anim.blendspace import BlendSpace, Motion
from kinema.anim.locomotion import CompiledLocomotion, HeightField, Locomotion
from kinema.assets.gaits import GAITS, locomotion_character


def hills(x, z):
    return 0.2 * np.sin(0.5 * x) * np.cos(0.4 * z)


def test_compiled_equals_numpy_for_a_2d_space_with_ik():
    an = SceneAnimator(locomotion_character(), warn=False, normalize_rotations=True)
    g = {x.name: x for x in GAITS}
    names = ("idle", "walk_forward", "run", "strafe_left", "strafe_right", "walk_back")
    bs = BlendSpace(an, [Motion(n, g[n].velocity, g[n].contacts) for n in names], root_motion=True)
    n = 64
    rng = np.random.default_rng(5)
    hf = HeightField.sample(hills, (-12, -12), (12, 12), 0.25)
    # the height field interpolates the function it sampled
    x, z = rng.uniform(-10, 10, (2, 50))
    np.testing.assert_allclose(hf(x, z), hills(x, z), atol=0.01)
    world = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    world[:, 3, [0, 2]] = rng.uniform(-8, 8, (n, 2))
    params = np.stack([rng.uniform(-0.8, 0.8, n), rng.uniform(-3.6, 0.9, n)], 1)
    a = Locomotion(bs, n, height=hf, world=world)
    b = CompiledLocomotion(bs, n, height=hf, world=world)
    for _ in range(3):
        pa, pb = a.step(params, 1 / 30), b.step(params, 1 / 30)
        np.testing.assert_allclose(pb.local, pa.local, atol=1e-9)
        np.testing.assert_allclose(pb.model, pa.model, atol=1e-9)
    np.testing.assert_allclose(b.world, a.world, atol=1e-12)
