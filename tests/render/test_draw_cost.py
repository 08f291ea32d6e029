"""What makes a frame cheaper (issue #11) changes nothing in it: the vertex-sharing triangle order
(render/triorder.py), the RGBA readback (render/readback.py) and the compiled bone palette."""

from __future__ import annotations

import numpy as np
import pytest


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """An n x n quad grid: ``(n+1)^2`` vertices, ``2 n^2`` triangles."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    v = (i * (n + 1) + j).reshape(-1)
    tris = np.concatenate([np.stack([v, v + 1, v + n + 1], 1), np.stack([v + 1, v + n + 2, v + n + 1], 1)])
    pos = np.stack(np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij"), -1).reshape(-1, 2)
    return tris, pos


def test_batch_vertex_runs_counts_distinct_vertices_per_batch():
    from kinema.render.triorder import batch_vertex_runs

    # two batches of 2 triangles: {0,1,2,3} then {2,3,4,5} -> 4 + 4, a vertex shared across batches counts twice
    idx = np.array([[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5]])
    assert batch_vertex_runs(idx, batch=2) == 8
    assert batch_vertex_runs(idx, batch=4) == 6


def test_reuse_order_is_a_permutation_that_makes_compact_batches():
    from kinema.render.triorder import BATCH_TRIANGLES, batch_vertex_runs, reuse_order

    n = 40  # 3200 triangles, 1681 vertices
    tris, _ = grid(n)
    shuffled = tris[np.random.default_rng(3).permutation(len(tris))]
    order = reuse_order(shuffled, (n + 1) ** 2)
    assert np.array_equal(np.sort(order), np.arange(len(tris)))
    runs_before = batch_vertex_runs(shuffled)
    runs_after = batch_vertex_runs(shuffled[order])
    # A 341-triangle batch of a shuffled grid touches ~3 new vertices per triangle; a compact patch of
    # 341 grid triangles has about 341/2 + its border (~2 sqrt(341/2) * 2) ~ 225 vertices.
    n_batches = -(-len(tris) // BATCH_TRIANGLES)
    assert runs_before > 2.0 * len(tris) * 0.9
    assert runs_after < n_batches * 260
    assert runs_after < 0.5 * runs_before


def test_reuse_order_rejects_indices_outside_the_vertices():
    from kinema.render.triorder import reuse_order

    with pytest.raises(ValueError, match="outside"):
        reuse_order(np.array([[0, 1, 5]]), 3)


def test_reordered_triangles_draw_the_same_picture(make_renderer):
    """The same mesh drawn in the file's triangle order (written back into the index buffer) and in
    the batched order the renderer uses gives the same pixels."""
    from kinema.assets import character
    from kinema.anim import SceneAnimator
    from kinema.scene import Camera, Snapshot

    scene = character()
    anim = SceneAnimator(scene)
    r = make_renderer((200, 150))
    pose = anim.evaluate(0.4, set_name="walk")
    lo, hi = anim.bounds(pose)
    snap = Snapshot(anim.drawables(pose, skinning="gpu"), Camera.framing(lo, hi))
    batched = r.render_image(snap).astype(int)
    g = r.mesh_gpu(snap.drawables[0].mesh)
    ra = snap.drawables[0].mesh.render_arrays()
    mats = ra.material if len(ra.material) else np.zeros(len(ra.triangles), int)
    file_order = ra.triangles[np.argsort(mats, kind="stable")].astype(np.int32)
    assert not np.array_equal(np.frombuffer(g.ibo.read(), np.int32).reshape(-1, 3), file_order)  # it was reordered
    g.ibo.write(file_order.tobytes())
    try:
        plain = r.render_image(snap).astype(int)
    finally:
        r._meshes.pop(snap.drawables[0].mesh).release()
    assert (np.abs(batched - plain).max(axis=2) > 0).mean() < 0.001
    assert (np.abs(plain - plain[0, 0]).max(axis=2) > 30).mean() > 0.05  # the character is there


@pytest.mark.parametrize("width", [640, 642, 5])
def test_rgba_readback_flips_and_drops_alpha(width):
    from kinema.render.readback import rgba_rows_to_rgb_top_first

    rgba = np.random.default_rng(width).integers(0, 256, (7, width, 4), dtype=np.uint8)
    out = rgba_rows_to_rgb_top_first(rgba.tobytes(), width, 7)
    assert out.shape == (7, width, 3)
    np.testing.assert_array_equal(out, rgba[::-1, :, :3])
    unaligned = np.frombuffer(b"\0" + rgba.tobytes(), np.uint8)[1:]
    np.testing.assert_array_equal(rgba_rows_to_rgb_top_first(unaligned, width, 7), rgba[::-1, :, :3])


def test_renderer_read_equals_gl_rgb_readback(make_renderer):
    """Renderer.read (RGBA + compiled flip) against GL packing RGB itself, flipped by NumPy."""
    from kinema.assets import character
    from kinema.anim import SceneAnimator
    from kinema.scene import Camera, Snapshot

    anim = SceneAnimator(character())
    r = make_renderer((162, 121))  # a width that is no multiple of 4
    pose = anim.evaluate(0.2, set_name="walk")
    r.render(Snapshot(anim.drawables(pose), Camera.framing(*anim.bounds(pose))))
    ref = np.frombuffer(r._resolve.read(components=3, alignment=1), np.uint8).reshape(121, 162, 3)[::-1]
    np.testing.assert_array_equal(r.read(), ref)
    np.testing.assert_array_equal(r.read(alpha=True)[..., :3], ref)


def test_compiled_palette_texels_match_numpy_inverse():
    from kinema.render.meshgpu import palette_texels

    rng = np.random.default_rng(5)
    m = rng.normal(size=(20, 4, 4))
    m[:, :3, 3] = 0
    m[:, 3, 3] = 1
    t = palette_texels(m, 19)  # the 20th matrix is the unweighted vertices' slot
    np.testing.assert_allclose(t[:, :4], m.astype(np.float32))
    np.testing.assert_allclose(t[:, 4:7, :3], np.swapaxes(np.linalg.inv(m[:, :3, :3]), 1, 2), rtol=1e-5, atol=1e-5)
    assert np.all(t[:, 4:7, 3] == 0)
    m[4, :3, :3] = 0  # a zero-scale bone: the pseudo-inverse fallback, no NaN
    t = palette_texels(m, 19)
    assert np.isfinite(t).all() and np.all(t[4, 4:7, :3] == 0)


def test_a_camera_moved_in_place_is_seen_next_frame(make_renderer):
    """The renderer remembers the last camera's matrices; moving the same Camera object (its eye
    array changed in place) must still move the picture, to exactly what a fresh camera gives."""
    from kinema.assets import character
    from kinema.anim import SceneAnimator
    from kinema.scene import Camera, Snapshot

    anim = SceneAnimator(character())
    r = make_renderer((120, 90))
    pose = anim.evaluate(0.2, set_name="walk")
    ds = anim.drawables(pose)
    cam = Camera.framing(*anim.bounds(pose))
    first = r.render_image(Snapshot(ds, cam))
    cam.eye[0] += 0.5 * float(np.linalg.norm(cam.eye - cam.target))
    moved = r.render_image(Snapshot(ds, cam))
    fresh = r.render_image(Snapshot(ds, Camera(eye=cam.eye.copy(), target=cam.target.copy(), up=cam.up.copy(),
                                               fov_y=cam.fov_y, near=cam.near, far=cam.far)))
    assert (np.abs(moved.astype(int) - first).max(axis=2) > 30).mean() > 0.01
    np.testing.assert_array_equal(moved, fresh)


def test_material_uniforms_follow_each_draw_and_each_frame(make_renderer):
    """A program keeps the last material's uniforms within a frame (a crowd sets them once): draws
    that alternate materials, a material shared by two meshes, and a material changed between
    frames must each show their own colour."""
    from kinema.scene import Drawable, Material, Snapshot

    from .test_image import BG, front_camera, project, quad

    red, blue = Material(diffuse=(1.0, 0.0, 0.0, 1.0)), Material(diffuse=(0.0, 0.0, 1.0, 1.0))
    quads = [quad(-1.6 + 0.8 * i, -0.3, -1.0 + 0.8 * i, 0.3, material=m, uvs=False) for i, m in enumerate([red, blue, blue, red])]
    r = make_renderer()
    r.lighting = False
    cam = front_camera()

    def colours() -> list[tuple[int, ...]]:
        img = r.render_image(Snapshot([Drawable(q) for q in quads], cam, background=BG))
        centres = project(np.array([[-1.3 + 0.8 * i, 0.0, 0.0] for i in range(4)]), cam)
        return [tuple(int(c) for c in img[int(y), int(x)]) for x, y in centres]

    assert colours() == [(255, 0, 0), (0, 0, 255), (0, 0, 255), (255, 0, 0)]
    red.diffuse = np.array([0.0, 1.0, 0.0, 1.0])  # the same Material object, changed between frames
    assert colours() == [(0, 255, 0), (0, 0, 255), (0, 0, 255), (0, 255, 0)]  # (the frame ended and begins with it)
