"""GPU skinning (vertex shader, read back by transform feedback) against CPU skinning."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.math import mat4, quat
from kinema.scene import Camera, Drawable, Material, Mesh, Skin, Snapshot

from .helpers import anim_or_skip, tiny_or_skip


def reference_lbs(positions, normals, idx, wts, palette, unweighted):
    """Float64 linear blend skinning written out directly: p' = Σ w (p·B), n' = Σ w (n·inv(A)ᵀ)."""
    n = len(positions)
    p4 = np.concatenate([positions, np.ones((n, 1))], axis=1)
    nm = np.swapaxes(np.linalg.inv(palette[:, :3, :3]), -1, -2)
    out_p = np.zeros((n, 3))
    out_n = np.zeros((n, 3))
    for k in range(idx.shape[1]):
        b, w = idx[:, k], wts[:, k, None]
        out_p += w * np.einsum("ni,nij->nj", p4, palette[b])[:, :3]
        out_n += w * np.einsum("ni,nij->nj", normals, nm[b])
    none = wts.sum(axis=1) == 0
    p_un = p4[none] @ unweighted
    out_p[none] = p_un[:, :3]
    out_n[none] = normals[none] @ np.swapaxes(np.linalg.inv(unweighted[:3, :3]), 0, 1)
    out_n /= np.linalg.norm(out_n, axis=1, keepdims=True)
    return out_p, out_n


def random_skinned_mesh(rng, nv=400, nb=300, k=6):
    """Many bones (more than a byte can index), 6 influences per vertex, random weights."""
    pos = rng.normal(size=(nv, 3))
    tris = rng.integers(0, nv, size=(nv, 3))
    vi, bi, wi = [], [], []
    for v in range(1, nv):  # vertex 0 has no influence: it follows the extra palette entry
        bones = rng.choice(nb, size=k, replace=False)
        w = rng.random(k) + 0.05
        vi += [v] * k
        bi += list(bones)
        wi += list(w / w.sum())
    skin = Skin([f"b{i}" for i in range(nb)], np.tile(np.eye(4), (nb, 1, 1)), vi, bi, wi)
    normals = rng.normal(size=(nv, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Mesh("rnd", pos, np.full(nv, 3), tris.ravel(), None, [Material()], normals=normals, skin=skin)


def random_palette(rng, nb):
    q = quat.normalize(rng.normal(size=(nb, 4)))
    s = rng.uniform(0.5, 2.0, size=(nb, 3))  # non-uniform scale: normals need the inverse-transpose
    t = rng.normal(size=(nb, 3)) * 3
    return mat4.compose(s, q, t)


@pytest.mark.parametrize("nb", [300, 2000])  # palette in a uniform block / in a texture (any bone count)
def test_gpu_skinning_matches_reference_with_many_bones_and_influences(make_renderer, nb):
    rng = np.random.default_rng(7)
    mesh = random_skinned_mesh(rng, nb=nb)
    r = make_renderer()
    assert (nb + 1 <= r.max_ubo_bones) == (nb == 300)
    palette = random_palette(rng, mesh.skin.n_bones)
    unweighted = mat4.translation([1.0, 2.0, 3.0]) @ mat4.rotation_x(0.3)
    g = r.mesh_gpu(mesh)
    idx, wts, _ = mesh.skin.packed(mesh.n_vertices)
    assert idx.shape[1] == 6
    ref_p, ref_n = reference_lbs(mesh.positions, mesh.normals, idx, wts.astype(np.float64), palette, unweighted)
    for bones in (np.concatenate([palette, unweighted[None]]),):
        gp, gn = r.gpu_skin(mesh, bones)
        scale = np.abs(ref_p).max()
        np.testing.assert_allclose(gp, ref_p[g.source], atol=1e-5 * scale)
        np.testing.assert_allclose(gn, ref_n[g.source], atol=1e-5)
    # With B matrices only, unweighted vertices stay where they are.
    gp, _ = r.gpu_skin(mesh, palette)
    np.testing.assert_allclose(gp[g.source == 0], mesh.positions[[0]], atol=1e-6)


def _compare_cpu_gpu(make_renderer, scene, set_name, times):
    SceneAnimator = anim_or_skip()
    from kinema.anim.skinning import mesh_vertex_normals

    anim = SceneAnimator(scene)
    r = make_renderer()
    checked = 0
    for t in times:
        pose = anim.evaluate(t, set_name=set_name)
        cpu = anim.drawables(pose, skinning="cpu")
        gpu = anim.drawables(pose, skinning="gpu")
        for dc, dg in zip(cpu, gpu):
            if dg.bones is None:
                continue
            g = r.mesh_gpu(dg.mesh)
            gp, gn = r.gpu_skin(dg.mesh, dg.bones)
            cp = np.asarray(dc.positions, dtype=np.float64)[g.source]
            size = float(np.abs(cp).max())
            err = np.abs(gp - cp).max() / size
            assert err < 1e-4, (t, err)
            cn = np.asarray(dc.normals, dtype=np.float64)[g.source]
            # The CPU path gives one normal per file vertex; the GPU path skins each render vertex's own
            # (possibly split) normal. Compare where both start from the same bind-pose normal.
            bind = mesh_vertex_normals(dg.mesh)[g.source]
            same = np.einsum("ij,ij->i", g.bind_normals, bind) > 0.99999
            assert same.mean() > 0.5
            np.testing.assert_allclose(gn[same], cn[same], atol=2e-4)
            checked += 1
    assert checked >= len(times)


def test_cpu_and_gpu_skinning_agree_on_the_builtin_character(make_renderer):
    from kinema.assets import character

    _compare_cpu_gpu(make_renderer, character(), "walk", [0.0, 0.37, 0.81])


@pytest.mark.shared
def test_cpu_and_gpu_skinning_agree_on_tiny(make_renderer):
    scene = tiny_or_skip(4)
    _compare_cpu_gpu(make_renderer, scene, None, [0.0, 1.234, 3.3])  # seconds, inside the 4960-tick set


def test_cpu_and_gpu_skinned_images_match(make_renderer):
    SceneAnimator = anim_or_skip()
    from kinema.assets import character

    scene = character()
    anim = SceneAnimator(scene)
    r = make_renderer((160, 120))
    pose = anim.evaluate(0.4, set_name="walk")
    lo, hi = anim.bounds(pose)
    cam = Camera.framing(lo, hi)
    imgs = [r.render_image(Snapshot(anim.drawables(pose, skinning=s), cam)).astype(int) for s in ("cpu", "gpu")]
    assert r.stats.gpu_skinned == 1
    diff = np.abs(imgs[0] - imgs[1]).max(axis=2)
    assert (diff > 12).mean() < 0.002  # shading may differ at a few split-normal pixels, the shapes do not


@pytest.mark.parametrize("skinning", ["gpu", "cpu"])
def test_two_characters_sharing_one_mesh_keep_their_own_poses(make_renderer, skinning):
    """Drawables of one mesh each keep their own palette / posed vertices, overlays included."""
    SceneAnimator = anim_or_skip()
    from kinema.assets import character
    from kinema.render.renderer import Overlays

    scene = character()
    anim = SceneAnimator(scene)
    r = make_renderer((160, 120), lighting=False)
    left, right = mat4.translation([-0.6, 0, 0]), mat4.translation([0.6, 0, 0])
    walk, wave = anim.evaluate(0.3, "walk"), anim.evaluate(1.0, "wave")  # two different poses
    a = anim.drawables(walk, world=left, skinning=skinning)
    b = anim.drawables(wave, world=right, skinning=skinning)
    cam = Camera(eye=np.array([0.0, 1.0, -4.5]), target=np.array([0.0, 0.9, 0.0]))
    for ov in (Overlays(), Overlays(wireframe=True)):
        both = r.render_image(Snapshot(a + b, cam, background=(0, 0, 0)), ov).astype(int)
        only_a = r.render_image(Snapshot(a, cam, background=(0, 0, 0)), ov).astype(int)
        only_b = r.render_image(Snapshot(b, cam, background=(0, 0, 0)), ov).astype(int)
        assert only_a[:, :80].max() > 0 and only_b[:, 80:].max() > 0
        assert np.abs(both[:, :80] - only_a[:, :80]).max() <= 1
        assert np.abs(both[:, 80:] - only_b[:, 80:]).max() <= 1
