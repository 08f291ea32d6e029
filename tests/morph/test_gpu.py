"""CPU and GPU morphs agree (spec ch08-11 §4.7, §4.24), and morph-then-skin matches a NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest

import kinema
from kinema.morph import MorphAnimator, blend_numpy
from kinema.scene import Drawable, Scene, Snapshot, with_targets
from conftest import shared_path

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def renderer():
    from kinema.render.context import gl_available
    from kinema.render.renderer import Renderer

    ok, why = gl_available()
    if not ok:
        pytest.skip(why)
    r = Renderer((64, 48))
    yield r
    r.release()


def _cd_scene(chapter: str, base: str, targets: list[str]) -> Scene:
    d = shared_path("book", "cd", chapter, "Data")
    b = kinema.load(d / base).meshes[0]
    ts = [kinema.load(d / t).meshes[0] for t in targets]
    mesh = with_targets(b, ts, [t.split(".")[0] for t in targets])
    return Scene(meshes=[mesh])


def _moments(scene: Scene) -> list[np.ndarray]:
    """Weights of three moments: the book demos' drivers where there is a set, else fixed mixes."""
    if scene.morph_sets:
        m = MorphAnimator(scene)
        return [m.weights(t)[0] for t in (0.3, 1.25, 2.9)]
    n = scene.meshes[0].n_morph_targets
    rng = np.random.default_rng(n)
    return [np.full(n, 0.5, np.float32), rng.random(n).astype(np.float32), np.linspace(1.2, -0.2, n).astype(np.float32)]


@pytest.mark.shared
@pytest.mark.parametrize("which", ["ch8-water", "ch8-dolphin", "ch9-dancer", "ch10-face"])
@pytest.mark.parametrize("method", ["texture", "streams"])
def test_cpu_equals_gpu_on_cd_meshes(renderer, which: str, method: str) -> None:
    from kinema.render.morph import gpu_morph

    if which == "ch8-water":
        scene = _cd_scene("Chap08", "Water1.x", ["Water2.x"])
    elif which == "ch8-dolphin":
        scene = _cd_scene("Chap08", "Dolphin1.x", ["Dolphin3.x"])
    elif which == "ch9-dancer":
        scene = kinema.load(shared_path("book", "cd", "Chap09", "Data", "dummy.x"))
    else:
        scene = _cd_scene("Chap10", "Base.x", ["Mesh1.x", "Mesh2.x", "Mesh3.x", "Mesh4.x"])
    mesh = scene.meshes[0]
    cpu = MorphAnimator(scene)
    src = renderer.mesh_gpu(mesh).source
    for w in _moments(scene):
        p, n = cpu.morph(0, w)
        gp, gn = gpu_morph(renderer, mesh, w, method=method)
        scale = float(np.abs(p).max())
        assert np.abs(gp - p[src]).max() <= 1e-5 * scale
        if n is not None:
            assert np.abs(gn - n[src]).max() <= 1e-5
        # and an independent float64 reference of B + sum w D
        ref = blend_numpy(mesh.positions, mesh.morph_deltas, w)
        assert np.abs(gp - ref[src]).max() <= 1e-5 * scale


def test_64_channels_on_gpu(renderer) -> None:
    # §4.24: N >= 64 targets through the texture path, against B + sum w_k (T_k - B)
    from kinema.render.morph import gpu_morph
    from kinema.scene import Mesh

    rng = np.random.default_rng(7)
    nv = 600
    pos = rng.standard_normal((nv, 3))
    tris = rng.integers(0, nv, (400, 3))
    d = (rng.standard_normal((64, nv, 3)) * 0.2).astype(np.float32)
    mesh = Mesh("m", pos, np.full(400, 3), tris.reshape(-1), morph_deltas=d)
    w = rng.random(64).astype(np.float32) * (rng.random(64) > 0.3)
    gp, _ = gpu_morph(renderer, mesh, w, method="texture")
    src = renderer.mesh_gpu(mesh).source
    ref = blend_numpy(pos, d, w)[src]
    assert np.abs(gp - ref).max() <= 1e-5 * np.abs(ref).max()


def test_morph_then_skin_matches_reference(renderer) -> None:
    # morph in NumPy, then the existing LBS reference; against kinema's CPU path and the GPU shader
    from kinema.anim import SceneAnimator, lbs_numpy
    from kinema.assets import character
    from kinema.render.morph import gpu_morph
    from kinema.render.player import ScenePlayer

    scene = character()
    i = next(k for k, m in enumerate(scene.meshes) if m.is_skinned)
    mesh = scene.meshes[i]
    rng = np.random.default_rng(3)
    deltas = (rng.standard_normal((3, mesh.n_vertices, 3)) * 0.05).astype(np.float32)
    import dataclasses

    scene.meshes[i] = mesh = dataclasses.replace(mesh, morph_deltas=deltas, morph_names=["a", "b", "c"])
    w = np.array([0.7, 0.0, 0.4], np.float32)
    anim = SceneAnimator(scene, dtype=np.float64)
    pose = anim.evaluate(0.4)
    b = anim.skins[i]
    pal = b.full_palette(pose.model)
    morphed = blend_numpy(mesh.positions, deltas, w)
    ref, _ = lbs_numpy(morphed, None, b.indices, b.weights, pal)
    # kinema's CPU path: ScenePlayer morphs, then skins
    player = ScenePlayer(scene, skinning="cpu")
    d = player.drawables(pose, morph={i: w})[i]
    assert d.positions is not None
    got = np.asarray(d.positions, dtype=np.float64)
    if len(got) != mesh.n_vertices:  # split vertices: compare through the render map
        ref_c = ref[renderer.mesh_gpu(mesh).source]
    else:
        ref_c = ref
    scale = np.abs(ref).max()
    assert np.abs(got - ref_c).max() <= 1e-5 * scale
    # the GPU: morph, then skin in the same shader
    gp, _ = gpu_morph(renderer, mesh, w, bones=anim.drawables(pose, skinning="gpu")[i].bones)
    assert np.abs(gp - ref[renderer.mesh_gpu(mesh).source]).max() <= 1e-5 * scale


@pytest.mark.shared
def test_rendered_picture_cpu_equals_gpu(renderer) -> None:
    # the same moment drawn from CPU-morphed vertices and by the GPU morph: identical pictures
    from kinema.render.player import ScenePlayer
    from kinema.scene import Camera

    scene = kinema.load(shared_path("book", "cd", "Chap09", "Data", "dummy.x"))
    cam = Camera(eye=np.array([1100.0, 600, -1200]), target=np.array([0.0, 400, 0]))
    imgs = []
    for mode in ("cpu", "gpu"):
        snap = ScenePlayer(scene, skinning=mode).snapshot(1.25, cam, set_name="dance")
        assert (snap.drawables[0].positions is not None) == (mode == "cpu")
        imgs.append(renderer.render_image(snap).astype(int))
    assert imgs[0].std() > 5  # something was drawn
    assert np.abs(imgs[0] - imgs[1]).max() <= 2


def test_split_vertices_keep_targets_aligned(renderer) -> None:
    # §4.11: the GPU's vertex order differs from the file's (a cube with per-face normals splits every
    # corner); the deltas follow the same permutation, so GPU == CPU[source] exactly as a permutation
    from kinema.render.morph import gpu_morph
    from kinema.scene import Mesh

    p = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    normals = np.array([[-1.0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]])
    fni = np.repeat(np.arange(6), 4)
    rng = np.random.default_rng(5)
    d = (rng.standard_normal((2, 8, 3)) * 0.3).astype(np.float32)
    mesh = Mesh("cube", p, np.full(6, 4), np.array(quads).reshape(-1), normals=normals, face_normal_indices=fni, morph_deltas=d)
    src = renderer.mesh_gpu(mesh).source
    assert len(src) == 24  # split: 3 render vertices per corner
    w = np.array([0.25, 0.8], np.float32)
    for method in ("streams", "texture"):
        gp, _ = gpu_morph(renderer, mesh, w, method=method)
        np.testing.assert_allclose(gp, blend_numpy(p, d, w)[src], atol=1e-6)


def test_stream_weights_of_a_key_segment(renderer) -> None:
    # §4.8: a segment between two targets at s = 0.3 sets the stream weights (0.7, 0.3, 0, 0)
    from kinema.morph import set_weights
    from kinema.render.morph import morph_frame
    from kinema.scene import Mesh
    from kinema.scene.morph import MorphAnimationSet

    mesh = Mesh("m", np.eye(3), [3], [0, 1, 2], morph_deltas=np.ones((3, 3, 3), np.float32))
    ms = MorphAnimationSet("s", 0, [0, 1000], [1, 2])
    w = set_weights(ms, 3, 300)
    mf = morph_frame(renderer, mesh, renderer.mesh_gpu(mesh), w)
    assert mf is not None and mf.variant == "streams2" and mf.targets.tolist() == [1, 2]
    np.testing.assert_allclose(mf.weights, [0.7, 0.3], atol=1e-7)


def test_book_stream_limit_then_texture(renderer) -> None:
    # §4.24: the book-compatible stream shader takes at most 4 targets; more go through the texture path
    from kinema.render.morph import STREAM_LIMIT, gpu_morph, morph_frame
    from kinema.scene import Mesh

    rng = np.random.default_rng(9)
    d = rng.standard_normal((6, 3, 3)).astype(np.float32)
    mesh = Mesh("m", np.eye(3), [3], [0, 1, 2], morph_deltas=d)
    g = renderer.mesh_gpu(mesh)
    assert STREAM_LIMIT == 4
    assert morph_frame(renderer, mesh, g, [1, 1, 1, 1, 0, 0], "streams").variant == "streams4"
    assert morph_frame(renderer, mesh, g, [1, 1, 1, 1, 1, 0], "streams").variant == "texture"
    w = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.0], np.float32)
    gp, _ = gpu_morph(renderer, mesh, w, method="streams")
    np.testing.assert_allclose(gp, blend_numpy(np.eye(3), d, w)[g.source], atol=1e-5)
