"""The renderer never freezes on one frame (issue #10): every demo, the frame that took 165 s, the
``render_video`` warning, the texture footprint bound and the anisotropy defaults."""

from __future__ import annotations

import time

import numpy as np
import pytest

from kinema.render.offscreen import frame_times

pytestmark = pytest.mark.gl

#: A frame slower than this fails the guard: a hang guard with a wide margin, not a speed claim.
HANG_SECONDS = 10.0


@pytest.mark.slow
def test_every_demo_renders_its_whole_default_run_without_a_hung_frame(gl_context):
    """Every registered demo (book data when present, built-in otherwise), its whole default
    duration at 30 fps, 160x120, with the CLI's defaults (4 samples, anisotropy auto). Each demo
    first steps three frames untimed (numba compiles its kernels then: 88 s for the rag doll on a
    loaded machine, once per cache). About 65 s on the shared 2-core machine for the 11
    demos of wave 1 (2026-12-17), nearly all of it drawing; the registry grows, so does this."""
    from kinema.demos import registry
    from kinema.render.renderer import Renderer

    renderer = Renderer((160, 120), ctx=gl_context, samples=4, anisotropy=None)
    worst: dict[str, tuple[float, int, float]] = {}
    try:
        for name, cls in registry().items():
            warm = cls()
            for t in frame_times(cls.duration, 30.0)[:3]:
                renderer.render_image(warm.snapshot(float(t)))
            demo = cls()
            renderer.specular = bool(getattr(demo, "specular", False))
            slowest = (0.0, -1, 0.0)
            for i, t in enumerate(frame_times(cls.duration, 30.0)):
                start = time.perf_counter()
                renderer.render_image(demo.snapshot(float(t)))
                took = time.perf_counter() - start
                slowest = max(slowest, (took, i, float(t)))
            worst[name] = slowest
    finally:
        renderer.release()
    assert len(worst) >= 11, f"the demo registry lost demos: {sorted(worst)}"
    hung = {n: w for n, w in worst.items() if w[0] > HANG_SECONDS}
    assert not hung, "; ".join(f"{n}: frame {i} (t = {t:.3f} s) took {s:.1f} s" for n, (s, i, t) in hung.items())


@pytest.mark.shared
def test_skeletalanimblend_frame_41_at_640x480_no_longer_freezes(gl_context, shared, monkeypatch):
    """The issue's frame: Chap06 tiny.x at t = 41/30 s, 640x480, multisampled, anisotropy 8. Its
    triangle 1895 (vertices 992, 965, 991) is a 0.04-pixel sliver there; with the old lookup it
    alone took over 40 s (the whole frame 165 s), now the frame draws in well under a second."""
    from kinema.demos import get
    from kinema.render.renderer import Renderer

    monkeypatch.setenv("KINEMA_BOOK_DATA", str(shared("book", "cd")))
    demo = get("skeletalanimblend")()
    assert demo.source.startswith("Chap06")
    renderer = Renderer((640, 480), ctx=gl_context, samples=2, anisotropy=8.0)
    try:
        start = time.perf_counter()
        img = renderer.render_image(demo.snapshot(41 / 30))
        took = time.perf_counter() - start
    finally:
        renderer.release()
    assert took < HANG_SECONDS, f"frame 41 took {took:.1f} s"
    assert (np.abs(img.astype(int) - (0, 0, 64)).max(axis=2) > 30).sum() > 5000  # Tiny is drawn


def test_a_footprint_wider_than_the_texture_shows_the_texture_mean(gl_context):
    """The bounded lookup: a quad repeating a red/green/blue/white texture 400 times across ~60
    pixels shows its mean (127.5 each channel) everywhere, with and without anisotropy, and the
    same quad at one repeat still shows the four quadrants."""
    from kinema.render.renderer import Renderer
    from kinema.scene import Drawable, Material, Snapshot

    from .test_image import check_quadrants, front_camera, quad, quadrant_texture

    mat = Material(diffuse=(1, 1, 1, 1), image=quadrant_texture())
    cam = front_camera(2.0)
    for aniso in (1.0, 8.0):
        r = Renderer((160, 120), ctx=gl_context, samples=4, anisotropy=aniso, lighting=False)
        try:
            wide = quad(-0.5, -0.5, 0.5, 0.5, material=mat)
            wide.uvs = wide.uvs * 400.0
            img = r.render_image(Snapshot([Drawable(wide)], cam, background=(0, 0, 0)))
            inner = img[45:75, 65:95].reshape(-1, 3).astype(float)
            np.testing.assert_allclose(inner, 127.5, atol=3.0)
            img1 = r.render_image(Snapshot([Drawable(quad(-0.5, -0.5, 0.5, 0.5, material=mat))], cam, background=(0, 0, 0)))
            check_quadrants(img1, cam)
        finally:
            r.release()


def test_render_video_names_a_slow_frame_and_its_time(make_renderer, tmp_path, capsys):
    from kinema.render.offscreen import render_video
    from kinema.scene import Camera, Snapshot

    r = make_renderer((32, 24))
    out = tmp_path / "v.mp4"
    times = frame_times(3 / 30, 30.0)
    render_video(r, lambda t: Snapshot([], Camera()), times, 30.0, out, progress=False, warn_after=0.0)
    err = capsys.readouterr().err
    for i, t in enumerate(times):
        assert f"warning: frame {i} (t = {t:.3f} s) took " in err
    render_video(r, lambda t: Snapshot([], Camera()), times, 30.0, out, progress=False, force=True)
    assert "warning" not in capsys.readouterr().err  # the default threshold is 2 s


def test_slow_frame_warning_says_how_much_was_compiling(make_renderer, tmp_path, capsys):
    """A first run compiles numba kernels inside its first frames: the warning says so, measured
    through numba's own compile events (here one that lasts 0.6 s, in frame 0 only)."""
    import time

    from numba.core.event import trigger_event

    from kinema.render.offscreen import render_video, slow_frame_cause
    from kinema.scene import Camera, Snapshot

    assert slow_frame_cause(0.1) == "" and "3.0 s of it compiling" in slow_frame_cause(3.04)

    def snapshot_at(t):
        if t == 0.0:
            with trigger_event("numba:compile", data={"dispatcher": None, "args": None, "return_type": None}):
                time.sleep(0.6)
        return Snapshot([], Camera())

    render_video(make_renderer((32, 24)), snapshot_at, frame_times(2 / 30, 30.0), 30.0, tmp_path / "v.mp4", progress=False, warn_after=0.0)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("warning: frame")]
    assert len(lines) == 2 and "s of it compiling kinema's kernels" in lines[0] and "compiling" not in lines[1]


def test_anisotropy_defaults_off_on_software_rasterisers_and_8_on_a_gpu(gl_context):
    from kinema.render.context import describe
    from kinema.render.renderer import Renderer
    from kinema.render.textures import default_anisotropy

    class Ctx:
        def __init__(self, name):
            self.info = {"GL_RENDERER": name}

    assert default_anisotropy(Ctx("llvmpipe (LLVM 15.0.6, 256 bits)")) == 1.0
    assert default_anisotropy(Ctx("NVIDIA GeForce RTX 4090/PCIe/SSE2")) == 8.0
    expected = 1.0 if "llvmpipe" in describe(gl_context).lower() else 8.0
    r = Renderer((16, 16), ctx=gl_context, anisotropy=None)
    try:
        assert r.textures.anisotropy == expected
    finally:
        r.release()
