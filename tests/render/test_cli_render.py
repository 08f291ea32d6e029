"""``kinema render``: stills where the model is where its posed vertices project, videos PyAV decodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.cli import main
from kinema.scene import Camera

from .helpers import anim_or_skip, tiny_or_skip

BG = np.array([0, 0, 64])  # the book's clear colour RGB(0, 0, 64), kinema render's default


def decode(path):
    import av  # a dependency of kinema: it imports or the test fails
    with av.open(str(path)) as f:
        return [fr.to_ndarray(format="rgb24") for fr in f.decode(video=0)]


def read_png(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


def projected_box(points, cam: Camera, w, h):
    m = cam.view() @ cam.projection(w / h)
    c = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ m
    ndc = c[:, :2] / c[:, 3:4]
    x = (ndc[:, 0] + 1) / 2 * w
    y = (1 - ndc[:, 1]) / 2 * h
    return x.min(), x.max(), y.min(), y.max()


def explicit_camera(lo, hi, direction=(0.4, 0.25, -1.0)):
    center = (lo + hi) / 2
    r = np.linalg.norm(hi - lo) / 2
    d = np.asarray(direction) / np.linalg.norm(direction)
    eye = center + d * r * 3.0
    return Camera(eye=eye, target=center), f"eye={','.join(map(str, eye))} target={','.join(map(str, center))}"


def check_silhouette(png, vertices, cam, w, h):
    img = read_png(png)
    assert img.shape == (h, w, 3)
    mask = np.abs(img.astype(int) - BG).sum(axis=2) > 24
    ys, xs = np.nonzero(mask)
    assert mask.mean() > 0.02, "the model is not visible"
    x0, x1, y0, y1 = projected_box(vertices, cam, w, h)
    # Every silhouette pixel lies inside the projected bounds of the posed vertices ...
    assert xs.min() >= math.floor(x0) - 1 and xs.max() <= math.ceil(x1) and ys.min() >= math.floor(y0) - 1 and ys.max() <= math.ceil(y1)
    # ... and the silhouette reaches those bounds (so it is the posed model, not some other shape).
    assert xs.min() - x0 < 3 and x1 - xs.max() < 4 and ys.min() - y0 < 3 and y1 - ys.max() < 4


@pytest.mark.shared
@pytest.mark.parametrize("skinning", ["gpu", "cpu"])
def test_render_tiny_png_shows_the_posed_character(tmp_path, skinning, gl_context):
    scene = tiny_or_skip(4)
    SceneAnimator = anim_or_skip()
    anim = SceneAnimator(scene)
    t = 1.1
    verts = anim.posed_vertices(anim.evaluate(t))
    rest = anim.posed_vertices(anim.rest_pose())
    assert np.abs(verts - rest).max() > 1.0  # the moment is really posed
    lo, hi = verts.min(0), verts.max(0)
    cam, arg = explicit_camera(lo, hi)
    out = tmp_path / "tiny.png"
    w, h = 200, 150
    rc = main(["render", str(scene.source), "--time", str(t), "--size", f"{w}x{h}", "--samples", "0",
               "--camera", arg, "--skinning", skinning, "-o", str(out)])
    assert rc == 0
    check_silhouette(out, verts, cam, w, h)
    # Textured: Tiny_skin.bmp gives the skin many colours, an untextured white model would not.
    img = read_png(out)
    mask = np.abs(img.astype(int) - BG).sum(axis=2) > 24
    assert len(np.unique(img[mask] // 16, axis=0)) > 20


@pytest.mark.shared
def test_render_tiny_mp4_has_the_asked_frames_and_size(tmp_path, gl_context):
    scene = tiny_or_skip(4)
    out = tmp_path / "tiny.mp4"
    rc = main(["render", str(scene.source), "--duration", "0.6", "--fps", "10", "--size", "128x96", "--samples", "0", "-o", str(out)])
    assert rc == 0
    frames = decode(out)
    assert len(frames) == 6 and frames[0].shape == (96, 128, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum(axis=2).max() > 60  # it moves


def test_render_builtin_still_video_gif_and_sheet(tmp_path, capsys, gl_context):
    anim_or_skip()
    png = tmp_path / "c.png"
    assert main(["render", "builtin:character", "--set", "WALK", "--time", "0.3", "--size", "120x90", "--samples", "0", "-o", str(png)]) == 0
    from kinema.anim import SceneAnimator
    from kinema.assets import character

    a = SceneAnimator(character())
    verts = a.posed_vertices(a.evaluate(0.3, "walk"))
    from kinema.render.camera import auto_camera

    check_silhouette(png, verts, auto_camera(verts.min(0), verts.max(0), 120 / 90), 120, 90)
    gif = tmp_path / "c.gif"
    assert main(["render", "builtin:character", "--blend", "walk=0.5,wave=0.5", "--duration", "0.5", "--fps", "8",
                 "--size", "64x48", "--samples", "0", "-o", str(gif)]) == 0
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 4 and im.size == (64, 48)
    mp4 = tmp_path / "c.mp4"
    assert main(["render", "builtin:stage", "--duration", "0.4", "--fps", "5", "--size", "64x48", "--samples", "0",
                 "--sheet", "--sheet-count", "2", "--skeleton", "-o", str(mp4)]) == 0
    assert len(decode(mp4)) == 2 and (tmp_path / "c-sheet.png").is_file()
    sheet = tmp_path / "s.png"
    assert main(["render", "builtin:stage", "--sheet", "--sheet-count", "4", "--size", "64x48", "--samples", "0", "-o", str(sheet)]) == 0
    assert read_png(sheet).shape[1] > 2 * 64
    out = capsys.readouterr().out
    assert "picture:" in out and "video:" in out and "contact sheet:" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--size", "65x48", "-o", "{tmp}/odd.mp4"], "even width"),
        (["--duration", "1", "-o", "{tmp}/a.png"], "one moment"),
        (["--time", "1", "-o", "{tmp}/a.mp4"], "--time"),
        (["--camera", "eye=1,2", "-o", "{tmp}/a.png"], "camera eye"),
        (["--camera", "zoom=3", "-o", "{tmp}/a.png"], "unknown --camera key"),
        (["--set", "dance", "-o", "{tmp}/a.png"], "no animation set"),
        (["-o", "{tmp}/a.xyz"], "cannot tell"),
        (["-o", "{tmp}/exists.png"], "--force"),
        (["-o", "{tmp}/nodir/a.png"], "folder does not exist"),
        (["--background", "2,0,0", "-o", "{tmp}/a.png"], "background"),
    ],
)
def test_render_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, message):
    (tmp_path / "exists.png").write_bytes(b"x")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(["render", "builtin:character", "--samples", "0", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert (tmp_path / "exists.png").read_bytes() == b"x"


def test_render_missing_file(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.x"), "-o", str(tmp_path / "a.png")]) == 2
    assert "file not found" in capsys.readouterr().err
