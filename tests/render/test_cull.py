"""Triangles dropped before a software rasteriser sees them (render/cull.py) change no pixel: the
kernel's cases worked out by hand, and whole frames drawn with and without it compared bit for bit
(close-ups with vertices behind the eye, odd sizes, multisampling, a crowd of one mesh)."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.render.cull import BackgroundCull, visible_triangles, visible_triangles_many

W, H = 10, 10  # pixel centres at 0.5 .. 9.5


def _window(points: list[tuple[float, float]], w: float = 1.0) -> np.ndarray:
    """Positions whose window coordinates (identity matrix: clip = position, w = 1) are ``points``;
    ``w`` scales a vertex to that clip w (the window point stays; negative: behind the eye)."""
    out = []
    for x, y in points:
        out.append([(2.0 * x / W - 1.0) * w, (2.0 * y / H - 1.0) * w, 0.0])
    return np.array(out, np.float32)


def _kept(points, *, centres: bool = True, w_last: float = 1.0) -> bool:
    pos = _window(points)
    m = np.eye(4)
    if w_last != 1.0:  # the last vertex at clip w = w_last: scale it and put w in its z
        pos[2] *= w_last
        pos[2, 2] = w_last - 1.0
        m[2, 3] = 1.0  # w = 1 + z
    tris, subs = visible_triangles(pos, m, np.array([[0, 1, 2]], np.int32), [(0, 0, 3)], (W, H), pixel_centres=centres)
    assert subs == [(0, 0, 3 * len(tris))]
    return len(tris) == 1


def test_front_faces_are_clockwise_and_back_faces_go():
    cw = [(1.0, 1.0), (1.0, 4.0), (4.0, 1.0)]  # clockwise on screen (y up), covers (1.5, 1.5) ...
    assert _kept(cw)
    assert not _kept([cw[0], cw[2], cw[1]])  # the same triangle wound the other way: GL culls it


def test_a_triangle_between_pixel_centres_goes_and_one_reaching_a_centre_stays():
    assert not _kept([(1.6, 1.6), (1.6, 2.4), (2.4, 1.6)])  # inside the square between four centres
    assert _kept([(1.6, 1.6), (1.6, 2.6), (2.6, 1.6)])  # its box holds (2.5, 2.5) ... kept (box test)
    assert _kept([(2.5, 1.6), (2.5, 2.5), (2.6, 1.6)])  # a vertex on a centre: within the margin, kept
    assert _kept([(2.51, 1.6), (2.51, 2.6), (2.7, 1.6)])  # 1/100 px right of the centre column 2.5: within 1/64, kept
    assert not _kept([(2.55, 1.6), (2.55, 2.6), (2.9, 1.6)])  # 1/20 px right of it, and short of 3.5: gone


def test_off_screen_goes_and_behind_the_eye_stays():
    assert not _kept([(11.0, 1.0), (11.0, 4.0), (14.0, 1.0)])  # right of the viewport
    assert not _kept([(-4.0, -4.0), (-4.0, -1.0), (-1.0, -4.0)])  # below and left of it
    assert _kept([(1.6, 1.6), (1.6, 2.4), (2.4, 1.6)], w_last=-0.5)  # a vertex behind the eye: GL clips, kept as is
    assert _kept([(1.6, 1.6), (1.6, 2.4), (2.4, 1.6)], w_last=0.0)  # on the eye plane


def test_multisampling_keeps_every_front_face_on_screen():
    tiny = [(1.6, 1.6), (1.6, 2.4), (2.4, 1.6)]  # no pixel centre, but samples elsewhere in the pixel
    assert _kept(tiny, centres=False)
    assert not _kept([(11.0, 1.0), (11.0, 4.0), (14.0, 1.0)], centres=False)
    assert not _kept([tiny[0], tiny[2], tiny[1]], centres=False)  # back faces still go


def test_subsets_renumbered_and_many_draws_equal_one_at_a_time():
    rng = np.random.default_rng(4)
    pos = rng.normal(size=(3, 200, 3)).astype(np.float32) * 0.6
    tris = rng.integers(0, 200, (500, 3)).astype(np.int32)
    subsets = [(0, 0, 300), (2, 300, 600), (1, 900, 600)]
    mats = np.stack([np.eye(4)] * 3)
    mats[:, 2, 3] = 0.3
    mats[:, 3, 3] = 2.0  # w = 2 + 0.3 z: perspective
    many, many_subs = visible_triangles_many(pos, mats, tris, subsets, (64, 48))
    for d in range(3):
        one, one_subs = visible_triangles(pos[d], mats[d], tris, subsets, (64, 48))
        assert one_subs == many_subs[d]
        assert np.array_equal(many[d, : len(one)], one)
        assert [mi for mi, _, _ in one_subs] == [0, 2, 1] and sum(c for _, _, c in one_subs) == 3 * len(one)
        for (mi, f, c), (_, f0, c0) in zip(one_subs, subsets):  # each subset keeps its own triangles, in order
            src = tris[f0 // 3 : (f0 + c0) // 3]
            got = one[f // 3 : (f + c) // 3]
            assert len(got) < len(src)
            assert np.array_equal(got, src[np.isin(src.view("V12").ravel(), got.view("V12").ravel())])


def test_background_culling_equals_culling_at_once():
    """The worker thread's draws, taken in order, out of order and again, equal the one-call result;
    its output array is the one given (reused frame to frame)."""
    rng = np.random.default_rng(5)
    n_draws = 9
    pos = rng.normal(size=(n_draws, 300, 3)).astype(np.float32) * 0.6
    tris = rng.integers(0, 300, (700, 3)).astype(np.int32)
    subsets = [(1, 0, 900), (0, 900, 1200)]
    mats = np.stack([np.eye(4)] * n_draws)
    mats[:, 2, 3] = 0.3
    mats[:, 3, 3] = 2.0 + 0.1 * np.arange(n_draws)
    many, many_subs = visible_triangles_many(pos, mats, tris, subsets, (80, 60))
    out = np.full((n_draws + 2, len(tris), 3), -1, np.int32)
    for order in (range(n_draws), reversed(range(n_draws))):
        job = BackgroundCull(pos, mats, tris, subsets, (80, 60), out=out)
        for d in order:
            got, subs = job.wait(d)
            assert subs == many_subs[d]
            assert np.array_equal(got, many[d, : len(got)]) and len(got) == sum(c for _, _, c in subs) // 3
            assert got.base is out or got.base is out.base
        job.finish()
    assert 0 < sum(len(job.wait(d)[0]) for d in range(n_draws)) < n_draws * len(tris)  # (some kept, some dropped)


def test_waiting_on_a_stopped_culling_thread_is_an_error_not_a_hang():
    import threading

    rng = np.random.default_rng(8)
    pos = rng.normal(size=(2, 30, 3)).astype(np.float32)
    tris = rng.integers(0, 30, (40, 3)).astype(np.int32)
    job = BackgroundCull(pos, np.stack([np.eye(4)] * 2), tris, [(0, 0, 120)], (32, 24))
    job.finish()
    dead = threading.Thread(target=lambda: None)
    dead.start()
    dead.join()
    job._worker, job._done[0] = dead, 0  # as if the worker had stopped before announcing draw 0
    with pytest.raises(RuntimeError, match="culling thread stopped"):
        job.wait(0)


def test_background_culling_works_in_a_forked_process():
    """A process forked after the worker thread started (Dask, multiprocessing) starts its own."""
    import os
    import signal

    rng = np.random.default_rng(6)
    pos = rng.normal(size=(5, 50, 3)).astype(np.float32)
    tris = rng.integers(0, 50, (80, 3)).astype(np.int32)
    mats = np.stack([np.eye(4)] * 5)
    mats[:, 3, 3] = 2.0
    subsets = [(0, 0, 240)]
    BackgroundCull(pos, mats, tris, subsets, (40, 30)).finish()  # the parent's worker exists now
    ref, _ = visible_triangles_many(pos, mats, tris, subsets, (40, 30))
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child reports through its exit status
        signal.alarm(30)  # a child waiting on a worker that never runs is killed, and the test fails
        try:
            job = BackgroundCull(pos, mats, tris, subsets, (40, 30))
            same = all(np.array_equal(job.wait(d)[0], ref[d, : len(job.wait(d)[0])]) for d in range(5))
            os._exit(0 if same else 3)
        finally:
            os._exit(4)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


def _pictures(gl_context, size, samples, snaps, background: bool | None = None):
    from kinema.render.renderer import Renderer

    on = Renderer(size, ctx=gl_context, samples=samples, cull=True)
    if background is not None:  # the crowd's culling on the worker thread (2+ cores) or all at once
        on._cores = 2 if background else 1
    off = Renderer(size, ctx=gl_context, samples=samples, cull=False)
    try:
        for snap in snaps:
            a = on.render_image(snap)
            culled = on.stats.culled
            b = off.render_image(snap)
            yield a, b, culled, off.stats
    finally:
        on.release()
        off.release()


@pytest.mark.parametrize("size,samples", [((160, 120), 0), ((37, 23), 0), ((161, 97), 4)])
def test_culled_frames_are_bit_identical(gl_context, size, samples):
    """The built-in character, CPU-skinned, from far (sub-pixel triangles), from near and from inside
    its bounds (vertices behind the eye and on screen edges)."""
    from kinema.anim import SceneAnimator
    from kinema.assets import character
    from kinema.scene import Camera, Snapshot

    anim = SceneAnimator(character())
    snaps = []
    for i, (dist, dx) in enumerate([(12.0, 0.0), (1.2, 0.3), (0.25, 0.05), (0.02, 0.0)]):
        pose = anim.evaluate(0.1 + 0.2 * i, set_name="walk")
        lo, hi = anim.bounds(pose)
        c = (lo + hi) / 2
        r = float(np.linalg.norm(hi - lo)) / 2
        cam = Camera(eye=c + np.array([dx * r, 0.1 * r, -dist * r]), target=c, fov_y=0.8, near=0.01 * r, far=40 * r)
        snaps.append(Snapshot(anim.drawables(pose, skinning="cpu"), cam))
    total = 0
    for a, b, culled, stats in _pictures(gl_context, size, samples, snaps):
        assert np.array_equal(a, b)
        total += culled
    assert total > 0  # (something was dropped: the comparison means something)


@pytest.mark.parametrize("background", [True, False])
def test_a_crowd_of_one_mesh_is_bit_identical(gl_context, background, monkeypatch):
    """Many draws of one mesh (culled on the worker thread while drawing, or in one call over the
    cores) against drawing every triangle."""
    import kinema.render.renderer as renderer_module

    jobs = []
    monkeypatch.setattr(renderer_module, "BackgroundCull", lambda *a, **k: jobs.append(BackgroundCull(*a, **k)) or jobs[-1])
    from kinema.anim import SceneAnimator
    from kinema.assets import character
    from kinema.math import mat4
    from kinema.scene import Camera, Drawable, Snapshot

    anim = SceneAnimator(character())
    pose = anim.evaluate(0.3, set_name="walk")
    base = anim.drawables(pose, skinning="cpu")
    lo, hi = anim.bounds(pose)
    step = float(np.max(hi - lo)) * 1.5
    ds = [Drawable(d.mesh, world=d.world @ mat4.translation([(i % 6) * step, (i // 6) * step, 0.0]), positions=d.positions, normals=d.normals)
          for i in range(24) for d in base]
    c = (lo + hi) / 2 + np.array([2.5 * step, 1.5 * step, 0.0])
    cam = Camera(eye=c + np.array([0.0, 0.0, -10 * step]), target=c, fov_y=0.8, near=0.1, far=100 * step)
    for a, b, culled, stats in _pictures(gl_context, (200, 150), 0, [Snapshot(ds, cam)], background):
        assert np.array_equal(a, b)
        assert culled > 0.3 * stats.triangles
    assert len(jobs) == (1 if background else 0)
