"""``kinema demo``: the default demo writes a video and a contact sheet; any Demo renders headless."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from kinema.cli import main
from kinema.demos import Demo
from kinema.scene import Camera, Drawable, Material, Mesh, Snapshot

SMALL = ["--duration", "0.4", "--fps", "5", "--size", "96x64", "--samples", "0"]


def decode(path):
    import av  # a dependency of kinema: it imports or the test fails
    with av.open(str(path)) as f:
        return [fr.to_ndarray(format="rgb24") for fr in f.decode(video=0)]


def test_default_demo_writes_video_and_sheet_without_overwriting(tmp_path, monkeypatch, capsys, gl_context):
    monkeypatch.chdir(tmp_path)
    assert main(["demo", *SMALL]) == 0
    out = capsys.readouterr().out
    video, sheet = Path("kinema-out/walk.mp4"), Path("kinema-out/walk-sheet.png")
    assert f"video: {video}" in out and f"contact sheet: {sheet}" in out
    frames = decode(video)
    assert len(frames) == 2 and frames[0].shape == (64, 96, 3)
    from PIL import Image

    assert Image.open(sheet).size[0] > 96
    # A second run never overwrites: it picks the next free names.
    assert main(["demo", *SMALL]) == 0
    out = capsys.readouterr().out
    assert "kinema-out/walk-2.mp4" in out and "kinema-out/walk-2-sheet.png" in out
    assert len(decode(video)) == 2


def test_demo_output_needs_force_to_overwrite(tmp_path, capsys, gl_context):
    out = tmp_path / "w.mp4"
    out.write_bytes(b"mine")
    assert main(["demo", "walk", "--headless", "-o", str(out), *SMALL]) == 2
    assert "--force" in capsys.readouterr().err and out.read_bytes() == b"mine"
    assert main(["demo", "walk", "--headless", "-o", str(out), "--force", *SMALL]) == 0
    assert len(decode(out)) == 2


def test_named_demo_png_is_a_sheet_or_one_moment(tmp_path, gl_context):
    from PIL import Image

    sheet, one = tmp_path / "sheet.png", tmp_path / "one.png"
    assert main(["demo", "walk", "--headless", "-o", str(sheet), *SMALL]) == 0
    assert main(["demo", "walk", "--headless", "-o", str(one), "--time", "1.5", *SMALL]) == 0
    assert Image.open(one).size == (96, 64) and Image.open(sheet).size[0] > 96


def test_demo_poses_are_recorded(tmp_path, gl_context):
    poses = tmp_path / "p.npz"
    assert main(["demo", "walk", "--headless", "-o", str(tmp_path / "w.gif"), "--poses", str(poses), *SMALL]) == 0
    data = np.load(poses)
    assert data["times"].shape == (2,) and data["root"].shape == (2, 4, 4)
    # The root moves along the circle around the crate at the demo's speed.
    from kinema.demos.walk import CRATE_AT, Walk

    p = data["root"][:, 3, :3]
    np.testing.assert_allclose(np.linalg.norm((p - CRATE_AT)[:, [0, 2]], axis=1), Walk.radius, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(p[1] - p[0]), 2 * Walk.radius * np.sin(Walk.speed * 0.2 / Walk.radius / 2), rtol=1e-9)


class Square(Demo):
    """A GL-free demo written the way other chapters write theirs: it only builds Snapshots."""

    name = "square-test"
    title = "test square"
    keys = {"x": "turn red"}

    def __init__(self, data_dir=None):
        super().__init__(data_dir)
        self.red = False
        self.mesh = Mesh("sq", [[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], [4], [0, 1, 2, 3], None, [Material()])

    def on_key(self, key):
        if key == "x":
            self.red = not self.red
            self.mesh.materials[0].diffuse[:] = (1, 0, 0, 1) if self.red else (1, 1, 1, 1)

    def snapshot(self, t):
        return Snapshot([Drawable(self.mesh)], Camera(eye=np.array([0, 0, -4.0 - 2 * t])), background=(0, 0, 0))


def test_runner_draws_any_demo_headless(tmp_path, gl_context, capsys):
    from kinema.render.demo_runner import run_demo

    out = tmp_path / "sq.gif"
    args = argparse.Namespace(name="square-test", headless=True, output=out, fps=4.0, force=False, samples=0, time=None,
                              poses=None, skinning=None)
    assert run_demo(Square(), args, (64, 48), 1.0) == 0
    from PIL import Image

    with Image.open(out) as im:
        assert im.n_frames == 4
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
    c = first[24, 32].astype(int)
    assert c[0] == c[1] == c[2] > 100 and first[2, 2].tolist() == [0, 0, 0]  # a lit white square on black
    assert "square-test: 4/4 frames" in capsys.readouterr().err  # the progress bar


def test_window_needs_a_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["demo", "walk"]) == 2
    assert "--headless" in capsys.readouterr().err


def test_view_needs_a_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "builtin:character"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kinema render builtin:character -o OUT.mp4" in err
