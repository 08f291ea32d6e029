"""The window under Xvfb: ``kinema view MODEL --texture NAME=VIDEO`` and the textureanim demo."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image
from render.test_window import xvfb  # noqa: F401 (fixture: an Xvfb display for the module)

from .test_cli_textures import CAM, model  # noqa: F401 (fixture)
from .videos import index_of

pytestmark = [pytest.mark.gl, pytest.mark.window]


def run(display, *args):
    env = {**os.environ, "DISPLAY": display, "KINEMA_AUDIO": "null"}
    env.pop("WAYLAND_DISPLAY", None)
    r = subprocess.run([sys.executable, "-m", "kinema", *args], capture_output=True, text=True, env=env, timeout=180)
    if r.returncode == 2 and "cannot open a window" in r.stderr:
        pytest.skip(f"Xvfb runs but has no OpenGL 3.3 window (GLX): {r.stderr.strip()}")
    return r


def test_view_plays_a_video_texture_at_the_window_clock(xvfb, model, tmp_path):  # noqa: F811
    out = tmp_path / "v.png"
    r = run(xvfb, "view", str(model / "quad.x"), "--texture", f"tile={model / 'count.mp4'}", *CAM,
            "--frames", "31", "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(out).convert("RGB"))
    assert abs(index_of(img[20:30, 24:40]) - 31) <= 1  # 31 scripted frames of 1/30 s: frame 31 of the video


def test_textureanim_demo_in_a_window(xvfb, shared, tmp_path):
    shared("book", "cd", "Chap14", "Data", "waterfall.avi")
    out = tmp_path / "w.png"
    r = run(xvfb, "demo", "textureanim", "--size", "160x120", "--samples", "0", "--frames", "6", "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (120, 160, 3) and img[:90].std() > 20  # the scene, not an empty window
