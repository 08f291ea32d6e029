"""Offscreen render fps of one animated tiny.x at 640x480, kinema (moderngl/llvmpipe) vs Panda3D.

Both sides render the same frame budget the same way (peer-baselines §3c): 10 warm-up frames,
then reps × frames, kinema's and Panda's repetitions alternating (the machine is shared, so both
see the same load; the figure is the best repetition); the pose changes every frame ("anim":
joints and skinning each frame) or is held ("static"); every frame is copied to RAM (readback),
which also forces it to finish. The camera
looks at the model's tight bounds from 3.6 × their bounding radius, with Panda's default vertical
field of view (30°), so the character covers about the same ~9 % of the pixels on both sides.

kinema: ``SceneAnimator.evaluate`` + ``drawables`` (CPU skinning with the numba kernel, or the
GPU palette) + ``Renderer.render`` + ``read``; directional light, texture (trilinear, no
anisotropic filtering), no multisampling. Panda: ``Actor`` through its own DirectX loader
(``load-file-type p3ptloader`` first), ``ctrl.pose(f % n)`` in a sort -100 task, CPU skinning
(Panda's GPU skinning is unavailable on llvmpipe), textured, unlit; pipes ``p3headlessgl``
(the same llvmpipe) and ``p3tinydisplay`` (Panda's own software rasteriser). Each Panda case
runs in its own process (one ShowBase per process), kept alive between repetitions.

Like with like (issue #11): ``..._vs_lit_panda`` lights Panda's model as kinema lights its own
(``light_like_kinema``: one white directional light from above and in front plus ambient 0.3,
per-vertex fixed-function lighting, the model's white material with specular off as in kinema and
D3D: Panda would otherwise add the file's specular colour at power 0, white everywhere), and
``..._unlit`` draws kinema unlit (``Renderer(lighting=False)``: colour = diffuse x texture) against
Panda unlit. The same on both sides: scene, camera, frame count, 640x480 RGBA8 colour, no
multisampling, no anisotropic filtering, no vsync, every frame read back to RAM, the environment
(Panda's process inherits kinema's: LP_NUM_THREADS, GALLIUM_* alike). What still differs: with CPU
skinning kinema drops the back faces and the triangles that cover no pixel centre before llvmpipe
sees them (``kinema.render.cull``, the same picture; about half of Tiny's triangles here); kinema
filters the texture trilinearly with mipmaps where Panda's default is bilinear without mipmaps
(kinema's look is kept; ``..._vs_lit_trilinear_panda`` gives Panda kinema's filter too); kinema's
depth buffer is 24-bit, Panda's 32; kinema returns the picture top row first as an (H, W, 3)
array, Panda keeps its RAM copy bottom row first; the light's direction is the same in each
side's own axes. Each fps line has a ``..._cpu_time`` twin: CPU milliseconds per frame of each
whole process (all threads, llvmpipe's included), the work done, which the shared machine's load
disturbs much less than the frame rate.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

from .common import REPO, Result, book_file, serve_reps

NAME = "render"

SIZE = (640, 480)
DIST_RADII = 3.6
FOV_Y_DEG = 30.0  # Panda's default lens: 40° x 30°


def _save(img, name: str) -> None:  # type: ignore[no-untyped-def]
    """With ``KINEMA_BENCH_PICTURES=<folder>``, each side's last frame as ``<folder>/<name>.png``
    (to look at what the two sides drew)."""
    import os

    folder = os.environ.get("KINEMA_BENCH_PICTURES")
    if folder:
        from PIL import Image

        Path(folder).mkdir(parents=True, exist_ok=True)
        Image.fromarray(img).save(Path(folder) / f"{name}.png")


def light_like_kinema(base, actors) -> None:  # type: ignore[no-untyped-def]
    """Panda lit as kinema lights a Snapshot by default: one white directional light travelling
    (0.3, -1, 0.5) in .X axes (Panda: x right, y forward, z up), ambient 0.3, per-vertex
    fixed-function lighting, the model's white material with specular off (kinema's and D3D's
    default; Panda would add the file's specular colour at power 0: white everywhere)."""
    from panda3d.core import AmbientLight, DirectionalLight, Material, Vec3

    sun = DirectionalLight("sun")
    sun.setColor((1, 1, 1, 1))
    sun.setDirection(Vec3(0.3, 0.5, -1.0).normalized())
    amb = AmbientLight("ambient")
    amb.setColor((0.3, 0.3, 0.3, 1))
    base.render.setLight(base.render.attachNewNode(sun))
    base.render.setLight(base.render.attachNewNode(amb))
    mat = Material("as kinema")
    mat.setAmbient((1, 1, 1, 1))
    mat.setDiffuse((1, 1, 1, 1))
    mat.setSpecular((0, 0, 0, 1))
    for a in actors:
        a.setMaterial(mat, 1)


def _panda_server(path: str, pipe: str, mode: str, readback: bool, lit: bool = False, mipmaps: bool = False) -> None:
    """Runs in a subprocess: sets Panda3D up, then renders ``N`` frames per ``rep N`` line on stdin
    and answers ``fps F``; ``quit`` answers with the pixel coverage and the GL renderer."""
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
    if mipmaps:  # kinema's filtering (trilinear, mipmapped) instead of Panda's default bilinear
        from panda3d.core import SamplerState

        for t in actor.findAllTextures():
            t.setMinfilter(SamplerState.FT_linear_mipmap_linear)
    ctrl = actor.getAnimControl(actor.getAnimNames()[0])
    nf = ctrl.getNumFrames()
    lo, hi = actor.getTightBounds()
    center = (lo + hi) / 2
    radius = (hi - lo).length() / 2
    base.camLens.setFov(FOV_Y_DEG * SIZE[0] / SIZE[1], FOV_Y_DEG)
    base.camLens.setNearFar(radius * 0.5, radius * 10)
    base.cam.setPos(center + Vec3(0, -DIST_RADII * radius, 0))
    base.cam.lookAt(center)
    if lit:
        light_like_kinema(base, [actor])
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
    serve_reps(base.taskMgr.step, None if readback else base.graphicsEngine.syncFrame)
    coverage = None
    if tex is not None:
        import numpy as np

        img = np.frombuffer(bytes(tex.getRamImageAs("RGB")), np.uint8).reshape(tex.getYSize(), tex.getXSize(), 3)
        bg = img[0, 0].astype(int)
        coverage = float((np.abs(img.astype(int) - bg).sum(axis=2) > 24).mean())
        _save(img[::-1], f"panda_{pipe}_{mode}{'_lit' if lit else ''}")
    info = {"coverage": coverage, "renderer": base.win.getGsg().getDriverRenderer(), "frames_in_anim": nf}
    print("done " + json.dumps(info), flush=True)


class PandaRunner:
    """A Panda3D process kept alive so its repetitions can alternate with kinema's (fair under load)."""

    def __init__(self, path: Path, pipe: str, mode: str, readback: bool = True, code: str | None = None, lit: bool = False,
                 mipmaps: bool = False) -> None:
        if code is None:
            code = f"import bench.bench_render as b; b._panda_server({str(path)!r}, {pipe!r}, {mode!r}, {readback}, {lit}, {mipmaps})"
        self.proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.fps: list[float] = []
        self.cpu_ms: list[float] = []  # CPU time per frame of the whole Panda process (all threads)
        self.info: dict = {}
        line = self._line()
        if line != "ready":
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"Panda3D ({pipe}, {mode}) did not start: {err.strip().splitlines()[-1:] or line}")

    def _line(self) -> str:
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if not line:
                return ""
            if line.startswith(("ready", "fps ", "done ")):
                return line.strip()

    def rep(self, frames: int) -> float:
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"rep {frames}\n")
        self.proc.stdin.flush()
        words = self._line().split()
        fps = float(words[1])
        self.fps.append(fps)
        if len(words) >= 4 and words[2] == "cpu_ms":
            self.__dict__.setdefault("cpu_ms", []).append(float(words[3]))  # (subclasses may skip __init__)
        return fps

    def close(self) -> dict:
        assert self.proc.stdin is not None
        self.proc.stdin.write("quit\n")
        self.proc.stdin.flush()
        line = self._line()
        self.info = json.loads(line[5:]) if line.startswith("done ") else {}
        self.proc.wait(timeout=60)
        return self.info


class KinemaRunner:
    """kinema's side of one case: load, pose (CPU or GPU skinning), render and read back each frame."""

    def __init__(self, path: Path, mode: str, skinning: str = "cpu", lighting: bool = True) -> None:
        import numpy as np

        import kinema
        from kinema.anim import SceneAnimator
        from kinema.render.renderer import Renderer
        from kinema.scene import Camera, Snapshot

        self.np, self.Snapshot = np, Snapshot
        scene = kinema.load(path)
        self.anim = anim = SceneAnimator(scene)
        lo, hi = anim.bounds()
        center = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo)) / 2
        self.camera = Camera(eye=center + np.array([0.0, 0.0, -DIST_RADII * radius]), target=center,
                             fov_y=math.radians(FOV_Y_DEG), near=radius * 0.5, far=radius * 10)
        self.renderer = Renderer(SIZE, samples=0, texture_dirs=[path.parent], lighting=lighting)
        self.mode, self.skinning = mode, skinning
        self.clip_seconds = anim.clips[0].length / anim.clips[0].ticks_per_second
        self.fixed = anim.drawables(anim.evaluate(0.0), skinning=skinning)
        self.count = 0
        self.fps: list[float] = []
        self.cpu_ms: list[float] = []
        for _ in range(10):
            self.frame()

    def frame(self) -> None:
        if self.mode == "anim":
            # A new pose every frame, stepping through the clip like Panda's pose(f % n).
            t = (self.count % 62) / 62 * self.clip_seconds
            drawables = self.anim.drawables(self.anim.evaluate(t), skinning=self.skinning)
        else:
            drawables = self.fixed
        self.count += 1
        self.renderer.render(self.Snapshot(drawables, self.camera))
        self.renderer.read()

    def rep(self, frames: int) -> float:
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(frames):
            self.frame()
        fps = frames / (time.perf_counter() - t0)
        self.fps.append(fps)
        self.__dict__.setdefault("cpu_ms", []).append((time.process_time() - c0) * 1e3 / frames)  # all threads, llvmpipe's too
        return fps

    def close(self) -> dict:
        from kinema.render.context import describe

        img = self.renderer.read()
        coverage = float((self.np.abs(img.astype(int) - (0, 0, 64)).sum(axis=2) > 24).mean())
        _save(img, f"kinema_{self.mode}_{self.skinning}{'' if self.renderer.lighting else '_unlit'}")
        info = {"coverage": coverage, "renderer": describe(self.renderer.ctx), "gpu_skinned": self.renderer.stats.gpu_skinned}
        self.renderer.release()
        return info


def run(quick: bool = False) -> list[Result]:
    tiny = book_file(4, "tiny.x")  # KINEMA_BOOK_DATA, then ../shared (Unavailable says where it looked)
    reps, frames = (3, 50) if quick else (7, 200)
    results: list[Result] = []
    # (mode, kinema skinning, Panda pipe, Panda lit, kinema lit, Panda mipmapped): kinema lit vs
    # Panda unlit are the original lines; the later ones compare like with like (issue #11).
    cases = [("anim", "cpu", "p3headlessgl", False, True, False), ("anim", "gpu", "p3headlessgl", False, True, False),
             ("static", "cpu", "p3headlessgl", False, True, False), ("anim", "gpu", "p3tinydisplay", False, True, False),
             ("anim", "gpu", "p3headlessgl", True, True, False), ("anim", "cpu", "p3headlessgl", True, True, False),
             ("anim", "gpu", "p3headlessgl", False, False, False), ("anim", "gpu", "p3headlessgl", True, True, True)]
    for mode, skinning, pipe, panda_lit, kinema_lit, panda_mip in cases:
        try:
            peer: PandaRunner | None = PandaRunner(tiny, pipe, mode, lit=panda_lit, mipmaps=panda_mip)
        except (RuntimeError, OSError) as e:
            sys.stderr.write(f"bench render: {e}\n")
            peer, peer_error = None, str(e)
        ours = KinemaRunner(tiny, mode, skinning, lighting=kinema_lit)
        for _ in range(reps):  # alternate, so both sides see the same machine load
            ours.rep(frames)
            if peer is not None:
                peer.rep(frames)
        k_info = ours.close()
        p_info = peer.close() if peer is not None else {}
        label = f"render_tiny_640x480_{mode}" + (f"_{skinning}_skinning" if mode == "anim" else "")
        if pipe != "p3headlessgl":
            label += "_vs_tinypanda"
        if panda_lit:
            label += "_vs_lit_panda"
        if panda_mip:
            label = label.replace("_vs_lit_panda", "_vs_lit_trilinear_panda")
        if not kinema_lit:
            label += "_unlit"
        notes = f"readback, median {statistics.median(ours.fps):.0f} fps, coverage {k_info['coverage']:.1%}"
        if peer is not None:
            notes += f"; Panda median {statistics.median(peer.fps):.0f} fps, coverage {p_info.get('coverage') or 0:.1%}"
        if peer is None:
            notes += f"; peer not run: {peer_error}"
        notes += "; both lit" if panda_lit and kinema_lit else ("; both unlit" if not (panda_lit or kinema_lit) else "; kinema lit, Panda unlit")
        peer_name = {"p3headlessgl": "Panda3D p3headlessgl (llvmpipe)", "p3tinydisplay": "Panda3D p3tinydisplay (software)"}[pipe]
        if panda_lit:
            peer_name = peer_name.replace("Panda3D", "Panda3D lit")
        results.append(Result(label, max(ours.fps), "fps", peer=peer_name if peer else f"{peer_name} (failed)",
                              peer_value=max(peer.fps) if peer else None, notes=notes))
        if peer is not None and peer.cpu_ms:
            results.append(cpu_time_result(label, ours.cpu_ms, peer.cpu_ms, peer_name))
    return results


def cpu_time_result(label: str, ours: list[float], peer: list[float], peer_name: str) -> Result:
    """The same case as CPU time per frame (each whole process, all threads, llvmpipe's included;
    best repetition): the work done, which the shared machine's load disturbs far less than fps."""
    return Result(label + "_cpu_time", min(ours), "CPU ms/frame", peer=peer_name, peer_value=min(peer), higher_is_better=False,
                  notes=f"median {statistics.median(ours):.2f} vs {statistics.median(peer):.2f} ms")


if __name__ == "__main__":  # pragma: no cover
    for res in run(quick="--quick" in sys.argv):
        print(res.line())
