"""The window under Xvfb: ``kinema view`` and a demo, driven by scripted frames and keys, screenshotted."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from .helpers import tiny_or_skip

BG = np.array([0, 0, 64])


@pytest.fixture(scope="module")
def xvfb(gl_context):  # no Mesa, no window either: skip with the EGL reason
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("needs Xvfb (apt-get install xvfb) to open a window without a screen")
    r, w = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    if not number:
        proc.kill()
        pytest.fail("Xvfb is installed but did not start")
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def run(display, *args, timeout=120, state=None):
    env = {**os.environ, "DISPLAY": display}
    if state is not None:
        env["KINEMA_WINDOW_STATE"] = str(state)
    env.pop("WAYLAND_DISPLAY", None)
    # A window that cannot open is a failure (the caller asserts the return code), never a skip.
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, timeout=timeout)


def shot(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def model_pixels(img):
    """Pixels of the 3-D view that are not background (above the one-line help box at the bottom)."""
    view = img[:-24]
    return (np.abs(view - BG).sum(axis=2) > 40) & ~((view.max(axis=2) - view.min(axis=2) < 8) & (view.max(axis=2) < 8))


def test_view_builtin_character_in_a_window(xvfb, tmp_path):
    """Each scripted key's effect, read from the window's per-frame state log
    (``KINEMA_WINDOW_STATE``): keys of frame F act before frame F is drawn."""
    import json

    out = tmp_path / "view.png"
    log = tmp_path / "state.jsonl"
    keys = "2:k,3:space,5:space,6:b,7:w,8:w,9:g,10:tab,11:1,12:2,13:[,14:n,15:n,16:.,18:-,19:l"
    r = run(xvfb, "-m", "kinema", "view", "builtin:character", "--size", "320x240", "--samples", "0",
            "--frames", "21", "--keys", keys, "--screenshot", str(out), state=log)
    assert r.returncode == 0, r.stderr
    s = [json.loads(line) for line in log.read_text().splitlines()]
    assert [x["frame"] for x in s] == list(range(21))
    dt = [round(b["t"] - a["t"], 9) for a, b in zip(s, s[1:])]  # dt[i]: what frame i+1 advanced
    step = 1 / 30
    assert not s[1]["skeleton"] and all(x["skeleton"] for x in s[2:])  # k: skeleton on
    assert dt[2] == 0 and dt[3] == 0 and not s[3]["playing"] and not s[4]["playing"]  # space: time stops
    assert s[5]["playing"] and dt[4] == pytest.approx(step)  # space again: it runs on
    assert not s[5]["bounds"] and s[6]["bounds"]  # b: bounding boxes
    assert s[7]["wireframe"] and not s[8]["wireframe"]  # w twice: on, off
    assert "CPU skinning" in s[8]["help"] or "GPU skinning" in s[8]["help"]
    assert s[8]["help"].split(" skinning")[0][-3:] != s[9]["help"].split(" skinning")[0][-3:]  # g: the other skinning
    assert "(1/2)" in s[9]["help"] and "(2/2)" in s[10]["help"]  # tab: the next set
    anim = [x["help"].split(": ", 1)[1].split(",")[0] for x in s]  # "set walk (1/2)" / "blend a 0.50 + b 0.50"
    assert anim[11].startswith("set ") and "(1/2)" in anim[11]  # 1: set 1 alone in the blend
    assert anim[12].startswith("blend ") and anim[12].count("0.50") == 2  # 2: two sets blended equally
    w = [float(v) for v in anim[13].split() if v.replace(".", "").isdigit()]
    assert w == pytest.approx([1 / 1.9, 0.9 / 1.9], abs=0.006)  # [: the selected set's weight 1 -> 0.9
    assert s[14]["normals"] and not s[15]["normals"]  # n twice
    assert s[16]["speed"] == 2 and dt[15] == pytest.approx(2 * step)  # .: twice as fast
    assert s[18]["speed"] == 1 and dt[17] == pytest.approx(step)  # - (or ,): back to normal
    assert s[18]["lighting"] and not s[19]["lighting"]  # l: lighting off
    img = shot(out)
    assert img.shape == (240, 320, 3)
    mask = model_pixels(img)
    assert mask.sum() > 400, "the character is not visible in the window"
    ys, xs = np.nonzero(mask)
    assert 80 < xs.mean() < 240  # roughly centred by the automatic camera
    # The help line is drawn at the bottom left (text box over the background).
    assert (np.abs(img[-20:-2, 2:200] - BG).sum(axis=2) > 40).mean() > 0.05


@pytest.mark.shared
def test_view_tiny_in_a_window(xvfb, tmp_path):
    scene = tiny_or_skip(4)
    out = tmp_path / "tiny.png"
    r = run(xvfb, "-m", "kinema", "view", str(scene.source), "--size", "320x240", "--samples", "0",
            "--frames", "8", "--keys", "3:k,5:space", "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    assert model_pixels(shot(out)).sum() > 400


def test_window_passes_keys_to_any_demo(xvfb, tmp_path):
    out = tmp_path / "demo.png"
    script = textwrap.dedent(f"""
        import numpy as np
        from kinema.demos import Demo
        from kinema.render.window import Script, run_window
        from kinema.scene import Camera, Drawable, Material, Mesh, Snapshot

        class Square(Demo):
            name, title, keys = "sq", "square", {{"x": "turn red"}}
            def __init__(self):
                super().__init__(None)
                self.pressed = []
                self.mat = Material()
                self.mesh = Mesh("sq", [[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], [4], [0, 1, 2, 3], None, [self.mat])
            def on_key(self, key):
                self.pressed.append(key)
                self.mat.diffuse[:] = (1, 0, 0, 1)
            def snapshot(self, t):
                return Snapshot([Drawable(self.mesh)], Camera(eye=np.array([0, 0, -4.0])), background=(0, 0, 0.25))

        d = Square()
        run_window(d, (200, 150), "t", samples=0, script=Script(6, {{2: ["x"], 3: ["k"]}}, {str(out)!r}))
        print("pressed", d.pressed)
    """)
    r = run(xvfb, "-c", script)
    assert r.returncode == 0, r.stderr
    assert "pressed ['x']" in r.stdout  # the demo's own key reached it; the window kept 'k'
    img = shot(out)
    centre = img[110, 100]
    assert centre[0] > 100 and centre[1] < 30 and centre[2] < 30  # the square turned red
    # The demo's help line is on screen: text pixels in the bottom-left box.
    assert (np.abs(img[-20:-2, 2:150] - BG).sum(axis=2) > 40).mean() > 0.05
