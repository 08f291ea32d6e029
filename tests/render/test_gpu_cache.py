"""The renderer's per-mesh GPU cache lets a mesh and its buffers go once the mesh is dropped."""

from __future__ import annotations

import gc
import weakref

from kinema.scene import Drawable, Mesh, Snapshot

from .test_image import BG, front_camera, quad


def _draw(renderer, mesh: Mesh):
    return renderer.render_image(Snapshot([Drawable(mesh)], front_camera(), background=BG))


def test_dropped_mesh_frees_its_gpu_buffers(make_renderer) -> None:
    r = make_renderer()
    mesh = quad(-1, -1, 1, 1)
    assert _draw(r, mesh).any()
    g = r.mesh_gpu(mesh)
    assert g.mesh is mesh
    buf = g.static_vbo
    probe = weakref.ref(mesh)
    del mesh, g
    gc.collect()
    assert probe() is None, "the renderer's GPU cache keeps the mesh alive"
    assert len(r._meshes) == 0
    assert type(buf.mglo).__name__ == "InvalidObject", "the mesh's vertex buffer was not released"


def test_cached_buffers_are_reused_while_the_mesh_lives(make_renderer) -> None:
    r = make_renderer()
    mesh = quad(-1, -1, 1, 1)
    first = _draw(r, mesh)
    g = r.mesh_gpu(mesh)
    again = _draw(r, mesh)
    assert r.mesh_gpu(mesh) is g
    assert (first == again).all()
