"""Offscreen render fps of one animated tiny.x at 640x480, kinema (moderngl/llvmpipe) vs Panda3D.

Both sides render the same frame budget the same way (peer-baselines §3c): 10 warm-up frames,
then reps × frames; the pose changes every frame ("anim": joints and skinning each frame) or is
held ("static"); "readback" copies every frame to RAM, which also forces it to finish. The camera
looks at the model's tight bounds from 3.6 × their bounding radius, with Panda's default vertical
field of view (30°), so the character covers about the same ~9 % of the pixels on both sides.

kinema: ``SceneAnimator.evaluate`` + ``drawables`` (CPU skinning with the numba kernel, or the
GPU palette) + ``Renderer.render`` + ``read``; directional light, texture (trilinear, no
anisotropic filtering), no multisampling. Panda: ``Actor`` through its own DirectX loader
(``load-file-type p3ptloader`` first), ``ctrl.pose(f % n)`` in a sort -100 task, CPU skinning
(Panda's GPU skinning is unavailable on llvmpipe), textured, unlit; pipes ``p3headlessgl``
(the same llvmpipe) and ``p3tinydisplay`` (Panda's own software rasteriser). Each Panda case
runs in a fresh process (ShowBase is one per process).
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

from .common import Result

NAME = "render"

REPO = Path(__file__).resolve().parents[1]
TINY = REPO.parent / "shared" / "book" / "cd" / "Chap04" / "Data" / "tiny.x"
SIZE = (640, 480)
DIST_RADII = 3.6
FOV_Y_DEG = 30.0  # Panda's default lens: 40° x 30°


def _panda_child(path: str, pipe: str, mode: str, readback: bool, reps: int, frames: int) -> dict:
    """Runs in a subprocess: Panda3D renders tiny.x offscreen, returns fps per rep and coverage."""
    from panda3d.core import loadPrcFileData

    loadPrcFileData("", "\n".join([
        "load-file-type p3ptloader",  # first: Panda's own DirectX loader wins the .x extension
        "window-type offscreen", f"win-size {SIZE[0]} {SIZE[1]}", "sync-video false", f"load-display {pipe}",
        "audio-library-name null", "notify-level-device fatal", "notify-level-chan error", "model-cache-dir ",
        "hardware-animated-vertices false",
    ]))
    from direct.actor.Actor import Actor
    from direct.showbase.ShowBase import ShowBase
    from panda3d.core import GraphicsOutput, Texture, Vec3

    base = ShowBase()
    base.disableMouse()
    actor = Actor(path)
    actor.reparentTo(base.render)
    names = actor.getAnimNames()
    ctrl = actor.getAnimControl(names[0])
    nf = ctrl.getNumFrames()
    lo, hi = actor.getTightBounds()
    center = (lo + hi) / 2
    radius = (hi - lo).length() / 2
    base.camLens.setFov(FOV_Y_DEG * SIZE[0] / SIZE[1], FOV_Y_DEG)
    base.camLens.setNearFar(radius * 0.5, radius * 10)
    base.cam.setPos(center + Vec3(0, -DIST_RADII * radius, 0))
    base.cam.lookAt(center)
    tex = None
    if readback:
        tex = Texture()
        base.win.addRenderTexture(tex, GraphicsOutput.RTMCopyRam)
    counter = [0]
    ctrl.pose(0)

    def pose_task(task):
        if mode == "anim":
            ctrl.pose(counter[0] % nf)
        counter[0] += 1
        return task.cont

    base.taskMgr.add(pose_task, "pose", sort=-100)
    for _ in range(10):
        base.taskMgr.step()
    fps = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(frames):
            base.taskMgr.step()
        if not readback:
            base.graphicsEngine.syncFrame()
        fps.append(frames / (time.perf_counter() - t0))
    coverage = None
    if tex is not None:
        import numpy as np

        img = np.frombuffer(bytes(tex.getRamImageAs("RGB")), np.uint8).reshape(tex.getYSize(), tex.getXSize(), 3)
        bg = img[0, 0].astype(int)
        coverage = float((np.abs(img.astype(int) - bg).sum(axis=2) > 24).mean())
    info = base.win.getGsg().getDriverRenderer()
    return {"fps": fps, "coverage": coverage, "renderer": info, "frames_in_anim": nf}


def panda(path: Path, pipe: str, mode: str, readback: bool, reps: int, frames: int) -> dict | None:
    code = (f"import json, bench.bench_render as b; "
            f"print('RESULT', json.dumps(b._panda_child({str(path)!r}, {pipe!r}, {mode!r}, {readback}, {reps}, {frames})))")
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=600)
    except subprocess.TimeoutExpired:
        return None
    for line in r.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    sys.stderr.write(f"bench render: Panda3D ({pipe}, {mode}) failed: {r.stderr.strip().splitlines()[-1:]}\n")
    return None


def kinema_fps(path: Path, mode: str, reps: int, frames: int, skinning: str = "cpu") -> dict:
    import numpy as np

    import kinema
    from kinema.anim import SceneAnimator
    from kinema.render.renderer import Renderer
    from kinema.scene import Camera, Snapshot

    scene = kinema.load(path)
    anim = SceneAnimator(scene)
    lo, hi = anim.bounds()
    center = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2
    cam = Camera(eye=center + np.array([0.0, 0.0, -DIST_RADII * radius]), target=center, fov_y=math.radians(FOV_Y_DEG),
                 near=radius * 0.5, far=radius * 10)
    r = Renderer(SIZE, samples=0, texture_dirs=[path.parent])
    clip_seconds = anim.clips[0].length / anim.clips[0].ticks_per_second
    fixed = anim.drawables(anim.evaluate(0.0), skinning=skinning)
    count = [0]

    def frame() -> None:
        if mode == "anim":
            # A new pose every frame, stepping through the clip like Panda's pose(f % n).
            t = (count[0] % 62) / 62 * clip_seconds
            drawables = anim.drawables(anim.evaluate(t), skinning=skinning)
        else:
            drawables = fixed
        count[0] += 1
        r.render(Snapshot(drawables, cam))
        r.read()

    for _ in range(10):
        frame()
    fps = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(frames):
            frame()
        fps.append(frames / (time.perf_counter() - t0))
    img = r.read()
    bg = np.array([0, 0, 64])
    coverage = float((np.abs(img.astype(int) - bg).sum(axis=2) > 24).mean())
    from kinema.render.context import describe

    out = {"fps": fps, "coverage": coverage, "renderer": describe(r.ctx), "gpu_skinned": r.stats.gpu_skinned}
    r.release()
    return out


def run(quick: bool = False) -> list[Result]:
    if not TINY.is_file():
        raise FileNotFoundError(f"{TINY} (the book's CD data) is needed for the render benchmark")
    reps, frames = (3, 50) if quick else (7, 200)
    results: list[Result] = []
    cases = [("anim", "cpu"), ("anim", "gpu"), ("static", "cpu")]
    peers = {}
    for mode in ("anim", "static"):
        peers[("p3headlessgl", mode)] = panda(TINY, "p3headlessgl", mode, True, reps, frames)
    peers[("p3tinydisplay", "anim")] = panda(TINY, "p3tinydisplay", "anim", True, reps, frames)
    for mode, skinning in cases:
        k = kinema_fps(TINY, mode, reps, frames, skinning)
        best, med = max(k["fps"]), statistics.median(k["fps"])
        p = peers.get(("p3headlessgl", mode))
        label = f"render_tiny_640x480_{mode}" + (f"_{skinning}_skinning" if mode == "anim" else "")
        notes = f"readback, median {med:.0f} fps, coverage {k['coverage']:.1%}; {k['renderer']}"
        if p is not None:
            notes += f"; Panda median {statistics.median(p['fps']):.0f} fps, coverage {p['coverage']:.1%}"
        results.append(Result(label, best, "fps", peer="Panda3D p3headlessgl (llvmpipe)" if p else "Panda3D (failed)",
                              peer_value=max(p["fps"]) if p else None, notes=notes))
        if mode == "anim":
            t = peers.get(("p3tinydisplay", "anim"))
            if t is not None:
                results.append(Result(label + "_vs_tinypanda", best, "fps", peer="Panda3D p3tinydisplay (software)",
                                      peer_value=max(t["fps"]), notes=f"Panda median {statistics.median(t['fps']):.0f} fps"))
    return results


if __name__ == "__main__":  # pragma: no cover
    for res in run(quick="--quick" in sys.argv):
        print(res.line())
