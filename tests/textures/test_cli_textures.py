"""``kinema render MODEL --texture NAME=VIDEO|ANIM`` and the chapter-14 demos, headless."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from kinema.cli import main

from .videos import index_of, make_video, quadrants

pytestmark = pytest.mark.gl

QUAD_X = """xof 0303txt 0032
Material Tile { 1.0;1.0;1.0;1.0;; 0.0; 0.0;0.0;0.0;; 0.0;0.0;0.0;; TextureFilename { "tile.png"; } }
Mesh quad {
 4; -1.0;1.0;0.0;, 1.0;1.0;0.0;, 1.0;-1.0;0.0;, -1.0;-1.0;0.0;;
 1; 4;0,1,2,3;;
 MeshNormals { 1; 0.0;0.0;-1.0;; 1; 4;0,0,0,0;; }
 MeshMaterialList { 1; 1; 0;; { Tile } }
 MeshTextureCoords { 4; 0.0;0.0;, 1.0;0.0;, 1.0;1.0;, 0.0;1.0;; }
}
"""
CAM = ["--camera", "eye=0,0,-1;target=0,0,0;fov=90", "--unlit", "--samples", "0", "--size", "64x64"]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    d = tmp_path_factory.mktemp("m")
    Image.fromarray(quadrants()).save(d / "tile.png")
    (d / "quad.x").write_text(QUAD_X)
    make_video(d / "count.mp4", frames=300, fps=30)
    return d


def decode(path):
    import av

    with av.open(str(path)) as f:
        return [fr.to_ndarray(format="rgb24") for fr in f.decode(video=0)]


@pytest.mark.parametrize("fps, seconds", [(30, 10.5), (12, 2)])
def test_render_with_a_video_texture(model, tmp_path, gl_context, fps, seconds):
    """Every output frame k shows video frame ⌊t·30⌋ (mod 300) at t = k / fps, ±1: 315 frames at
    the video's own rate (one loop and the wrap), and 24 at 12 fps (frames dropped)."""
    out = tmp_path / "v.mp4"
    assert main(["render", str(model / "quad.x"), "--texture", f"tile={model / 'count.mp4'}", "--duration", str(seconds),
                 "--fps", str(fps), *CAM, "-o", str(out)]) == 0
    frames = decode(out)
    assert len(frames) == round(fps * seconds)
    for k, img in enumerate(frames):
        assert abs(index_of(img[24:40, 24:40]) - math.floor(k / fps * 30 + 1e-6) % 300) <= 1, k


def test_render_with_a_texture_animation(model, tmp_path, gl_context):
    """scroll:0.5,0 per second: at t = 1 s the quadrants have swapped left and right."""
    out0, out1 = tmp_path / "a0.png", tmp_path / "a1.png"
    for out, t in ((out0, "0"), (out1, "1")):
        assert main(["render", str(model / "quad.x"), "--texture", "tile=scroll:0.5,0", "--time", t, *CAM, "-o", str(out)]) == 0
    a, b = np.asarray(Image.open(out0)).astype(int), np.asarray(Image.open(out1)).astype(int)
    assert np.abs(a[16, 16] - (255, 0, 0)).max() <= 3 and np.abs(b[16, 16] - (0, 255, 0)).max() <= 3
    assert np.abs(b[48, 48] - (0, 0, 255)).max() <= 3


def test_bad_texture_options_are_one_line_errors(model, tmp_path, capsys):
    q = str(model / "quad.x")
    out = str(tmp_path / "x.png")
    assert main(["render", q, "--texture", "nothing=scroll:0,1", "-o", out]) == 2
    assert "no material or texture" in capsys.readouterr().err
    assert main(["render", q, "--texture", "tile=absent.mp4", "-o", out]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["render", q, "--texture", "tile=spin:3", "-o", out]) == 2
    assert "texture animation" in capsys.readouterr().err
    assert main(["render", q, "--texture", "tile", "-o", out]) == 2
    assert "NAME=VIDEO" in capsys.readouterr().err


# -- the demos -----------------------------------------------------------------------------------
def _demo_frames(name, tmp_path, duration="1", fps="10"):
    out = tmp_path / f"{name}.mp4"
    assert main(["demo", name, "--headless", "-o", str(out), "--duration", duration, "--fps", fps, "--size", "160x120",
                 "--samples", "0"]) == 0
    return out, decode(out)


def test_transformations_demo_scrolls_with_the_book_period(shared, tmp_path, gl_context):
    """v' = v − t/500 ms: the picture repeats every 0.5 s and differs in between; the wav is muxed."""
    shared("book", "cd", "Chap14", "Data", "land.x")
    from kinema.demos import get
    from kinema.render.renderer import Renderer

    demo = get("transformations")()
    assert demo.source.startswith("book data") and demo.audio_track().name == "waterfall.wav"
    r = Renderer((160, 120), ctx=gl_context)
    img = {t: r.render_image(demo.snapshot(t)) for t in (0.0, 0.25, 0.5, 1.5, 1.75)}
    r.release()
    assert np.array_equal(img[0.0], img[0.5]) and np.array_equal(img[0.0], img[1.5])
    assert np.array_equal(img[0.25], img[1.75])
    assert np.abs(img[0.0].astype(int) - img[0.25]).max() > 40
    np.testing.assert_allclose(demo.poses(0.25)["water_texture"][2, :2], [0, 0.5])


def test_textureanim_demo_shows_the_avi_and_carries_the_wav(shared, tmp_path, gl_context):
    """The water shows waterfall.avi at ⌊t·30⌋ mod 10 (its frame 9 repeats frame 0); the MP4 holds the wav."""
    shared("book", "cd", "Chap14", "Data", "waterfall.avi")
    from kinema.demos import get
    from kinema.render.renderer import Renderer

    demo = get("textureanim")()
    assert "waterfall.avi" in demo.source
    r = Renderer((160, 120), ctx=gl_context)

    def at(t):
        r.animated.at(t)
        return r.render_image(demo.snapshot(t)).astype(int)

    a, b, c = at(0.0), at(5 / 30), at(9 / 30)
    r.release()
    assert np.abs(a - b).max() > 40 and np.abs(a - c).max() <= 2
    out, frames = _demo_frames("textureanim", tmp_path, duration="1.5")
    assert len(frames) == 15
    streams = _probe(out)
    assert streams["video"] == (0.0, 1.5) and streams["audio"][0] == 0.0
    assert streams["audio"][1] == pytest.approx(1.5, abs=0.025)  # the wav (under 1 s) looped to the video's length


def _probe(path):
    import shutil
    import subprocess

    out = subprocess.run([shutil.which("ffprobe"), "-v", "error", "-show_entries", "stream=codec_type,start_time,duration",
                          "-of", "csv=p=0", str(path)], capture_output=True, text=True, check=True).stdout
    return {k: (float(s), float(d)) for k, s, d in (line.split(",") for line in out.split())}


def test_builtin_fallbacks_animate(tmp_path, gl_context, monkeypatch):
    """Without the CD: scrolled stripes, and generated frames through Drawable.texture_images."""
    from kinema.demos import get
    from kinema.render.renderer import Renderer

    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    r = Renderer((96, 72), ctx=gl_context)
    for name in ("transformations", "textureanim"):
        demo = get(name)()
        assert demo.source == "built-in assets" and demo.audio_track() is None
        r.animated.at(0.0)
        a = r.render_image(demo.snapshot(0.0)).astype(int)
        r.animated.at(0.2)
        b = r.render_image(demo.snapshot(0.2)).astype(int)
        assert np.abs(a - b)[:, 40:56].max() > 30, name
    r.release()
