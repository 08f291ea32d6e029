"""Route and Cinematic rendered to MP4 and decoded with PyAV (kinema.render must import; EGL too under CI)."""

import av
import numpy as np
import pytest

from kinema import demos

pytestmark = pytest.mark.gl


def _render():
    from kinema import render

    ok, why = render.gl_available()
    if not ok:
        pytest.skip(f"no headless OpenGL: {why}")  # not on the CI allow-list: fails under CI
    return render


def _decode(path):
    with av.open(str(path)) as f:
        return [fr.to_ndarray(format="rgb24") for fr in f.decode(video=0)]


@pytest.mark.parametrize("name", ["route", "cinematic"])
def test_render_demo_frames_to_mp4(tmp_path, monkeypatch, name):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    render = _render()
    demo = demos.get(name)(None)
    r = render.Renderer((160, 120))
    times = [0.0, 1.0, 2.0, 3.0]
    images = [r.render_image(demo.snapshot(t))[..., :3] for t in times]
    out = render.write_video(tmp_path / f"{name}.mp4", images, fps=4)
    frames = _decode(out)
    assert len(frames) == len(times) and frames[0].shape == (120, 160, 3)
    bg = np.array([0, 0, 64])  # the demos' dark blue background
    for f in frames:
        assert (np.abs(f.astype(int) - bg).sum(axis=2) > 60).mean() > 0.05  # something is drawn
    # Things move: consecutive frames differ (route: the robot, ~40 pixels; cinematic: the whole view).
    changed = [int((np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 60).sum()) for a, b in zip(frames, frames[1:])]
    assert min(changed) > (1000 if name == "cinematic" else 15), changed


@pytest.mark.parametrize("name", ["route", "cinematic"])
def test_cli_demo_headless_mp4(tmp_path, monkeypatch, name):
    """``kinema demo route --headless -o route.mp4`` (and cinematic), short."""
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    _render()
    from kinema.cli import main

    out = tmp_path / f"{name}.mp4"
    assert main(["demo", name, "--headless", "-o", str(out), "--duration", "0.5", "--fps", "8", "--size", "160x120"]) == 0
    frames = _decode(out)
    assert len(frames) == 4 and frames[0].shape == (120, 160, 3)
