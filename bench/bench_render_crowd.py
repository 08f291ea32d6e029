"""100 animated tiny.x in one 640x480 frame, read back: kinema (moderngl/llvmpipe) vs Panda3D Actors.

A 10 x 10 wall of Tinys, each at its own frame of the clip (character ``i`` at frame ``f + i``),
seen from the front so the whole wall fills the view with Panda's default 30° vertical field of
view; a new pose for every character every frame, every frame read back to RAM.

* kinema ``gpu``: :class:`kinema.anim.crowd.Crowd` poses the 100 skeletons and builds their palettes
  (one call, ``skin=False``); the renderer skins in the vertex shader, one palette upload and one
  draw per character and material, all characters sharing the mesh's buffers.
* kinema ``cpu``: the same Crowd also skins positions and normals (all cores); the renderer
  uploads each character's vertices and, on a software rasteriser (``Renderer(cull=None)``, the
  default), gives llvmpipe only the triangles that can make a pixel: back faces and triangles
  whose box holds no pixel centre are dropped first, all 100 characters in one compiled call over
  the cores (``kinema.render.cull``; about 1 triangle in 8 of this wall stays). The picture is
  the same, bit for bit (``tests/render/test_cull.py``); Panda gives llvmpipe every triangle.
* Panda3D: 100 ``Actor``s of the same file (its own DirectX loader), ``pose()`` per actor per
  frame, CPU skinning (its GPU skinning is unavailable on llvmpipe), unlit textured, p3headlessgl
  (the same llvmpipe). Its repetitions alternate with kinema's so both see the same load.
  ``..._vs_lit_panda``: the same Panda crowd lit as kinema lights its own (``bench_render.light_like_kinema``).
  Still different: kinema's trilinear mipmapped texture filter against Panda's bilinear one.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from pathlib import Path

from .bench_render import FOV_Y_DEG, SIZE, PandaRunner, cpu_time_result, light_like_kinema
from .common import Result, book_file, coverage, serve_reps

NAME = "render_crowd"

GRID = 10  # GRID x GRID characters
SPACING = 1.1  # times the character's largest extent


def _panda_server(path: str, n: int, lit: bool = False) -> None:
    """Subprocess: GRID x GRID Actors; ``rep N`` renders N frames and answers ``fps F``."""
    from panda3d.core import loadPrcFileData

    loadPrcFileData("", "\n".join([
        "load-file-type p3ptloader", "window-type offscreen", f"win-size {SIZE[0]} {SIZE[1]}", "sync-video false",
        "load-display p3headlessgl", "audio-library-name null", "notify-level-device fatal", "notify-level-chan error",
        "model-cache-dir ", "hardware-animated-vertices false", "notify-level error", "default-directnotify-level error",
    ]))
    from direct.actor.Actor import Actor
    from direct.showbase.ShowBase import ShowBase
    from panda3d.core import GraphicsOutput, Texture, Vec3

    base = ShowBase()
    base.disableMouse()
    actors = [Actor(path) for _ in range(n)]
    lo, hi = actors[0].getTightBounds()
    ext = hi - lo
    step = SPACING * max(ext[0], ext[2])
    ctrls = []
    for i, a in enumerate(actors):
        a.reparentTo(base.render)
        a.setPos((i % GRID) * step, 0.0, (i // GRID) * step)
        ctrls.append(a.getAnimControl(a.getAnimNames()[0]))
    nf = ctrls[0].getNumFrames()
    if lit:
        light_like_kinema(base, actors)
    glo, ghi = base.render.getTightBounds()
    center = (glo + ghi) / 2
    radius = (ghi - glo).length() / 2
    base.camLens.setFov(FOV_Y_DEG * SIZE[0] / SIZE[1], FOV_Y_DEG)
    base.camLens.setNearFar(radius * 0.2, radius * 10)
    base.cam.setPos(center + Vec3(0, -radius / math.tan(math.radians(FOV_Y_DEG) / 2) * 0.75, 0))
    base.cam.lookAt(center)
    tex = Texture()
    base.win.addRenderTexture(tex, GraphicsOutput.RTMCopyRam)
    counter = [0]

    def pose_task(task):  # type: ignore[no-untyped-def]
        f = counter[0]
        for i, c in enumerate(ctrls):
            c.pose((f + i) % nf)
        counter[0] += 1
        return task.cont

    base.taskMgr.add(pose_task, "pose", sort=-100)
    for _ in range(5):
        base.taskMgr.step()
    serve_reps(base.taskMgr.step)
    import numpy as np

    img = np.frombuffer(bytes(tex.getRamImageAs("RGB")), np.uint8).reshape(tex.getYSize(), tex.getXSize(), 3)
    print("done " + json.dumps({"coverage": coverage(img), "actors": n}), flush=True)


def panda_crowd(path: Path, n: int, lit: bool = False) -> PandaRunner:
    """The Panda3D process (kept alive so its repetitions alternate with kinema's)."""
    return PandaRunner(path, "p3headlessgl", "anim", code=f"import bench.bench_render_crowd as b; b._panda_server({str(path)!r}, {n}, {lit})")


class KinemaCrowd:
    """kinema's side: Crowd poses (and for ``cpu`` skins), the renderer draws 100 drawables."""

    def __init__(self, path: Path, n: int, skinning: str) -> None:
        import numpy as np

        import kinema
        from kinema.anim import SceneAnimator
        from kinema.anim.crowd import Crowd
        from kinema.math import mat4
        from kinema.render.renderer import Renderer
        from kinema.scene import Camera

        self.np = np
        an = SceneAnimator(kinema.load(path), matrix_interpolation="rigid", normalize_rotations=True, warn=False)
        self.crowd = Crowd(an, [None], n=n, skin=(skinning == "cpu"))
        self.mesh = an.scene.meshes[self.crowd.mesh_index]
        lo, hi = an.bounds()
        ext = hi - lo
        step = SPACING * max(ext[0], ext[1])
        self.worlds = [mat4.translation([(i % GRID) * step, (i // GRID) * step, 0.0]) for i in range(n)]
        # the mesh frame's rest transform is inside the palette / skinned positions (model space)
        glo = lo
        ghi = hi + np.array([(GRID - 1) * step, (GRID - 1) * step, 0.0])
        center = (glo + ghi) / 2
        radius = float(np.linalg.norm(ghi - glo)) / 2
        dist = radius / math.tan(math.radians(FOV_Y_DEG) / 2) * 0.75
        self.camera = Camera(eye=center + np.array([0.0, 0.0, -dist]), target=center, fov_y=math.radians(FOV_Y_DEG),
                             near=radius * 0.2, far=radius * 10)
        self.renderer = Renderer(SIZE, samples=0, texture_dirs=[path.parent])
        self.skinning = skinning
        self.key_dt = 80.0
        self.n_frames = int(round(self.crowd.clips[0].length / self.key_dt)) + 1
        self.phase = np.arange(n)
        self.count = 0
        self.fps: list[float] = []
        self.cpu_ms: list[float] = []
        for _ in range(5):
            self.frame()

    def frame(self) -> None:
        from kinema.scene import Drawable, Snapshot

        np = self.np
        ticks = (((self.count + self.phase) % self.n_frames) * self.key_dt)[:, None]
        self.count += 1
        cr = self.crowd
        cr.update_ticks(ticks, np.ones((cr.n, 1)))
        if self.skinning == "gpu":
            pal = cr.palettes()
            ds = [Drawable(self.mesh, world=w, bones=pal[i]) for i, w in enumerate(self.worlds)]
        else:
            ds = [Drawable(self.mesh, world=w, positions=cr.positions[i], normals=cr.normals[i]) for i, w in enumerate(self.worlds)]
        self.renderer.render(Snapshot(ds, self.camera))
        self.renderer.read()

    def rep(self, frames: int) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(frames):
            self.frame()
        self.fps.append(frames / (time.perf_counter() - t0))
        self.cpu_ms.append((time.process_time() - c0) * 1e3 / frames)

    def close(self) -> dict:
        info = {"coverage": coverage(self.renderer.read()), "gpu_skinned": self.renderer.stats.gpu_skinned, "cpu_skinned": self.renderer.stats.cpu_skinned,
                "draw_calls": self.renderer.stats.draw_calls}
        self.renderer.release()
        self.crowd.close()
        return info


def run(quick: bool = False) -> list[Result]:
    tiny = book_file(4, "tiny.x")
    n = GRID * GRID
    reps, frames = (2, 5) if quick else (5, 20)
    peers: dict[bool, PandaRunner | None] = {}
    errors: dict[bool, str] = {}
    for lit in (False, True):  # Panda unlit (the original yardstick) and lit as kinema lights
        try:
            peers[lit] = panda_crowd(tiny, n, lit)
        except (RuntimeError, OSError) as e:
            peers[lit], errors[lit] = None, str(e)
    ours = {s: KinemaCrowd(tiny, n, s) for s in ("gpu", "cpu")}
    for _ in range(reps):  # alternate, so all see the same machine load
        for k in ours.values():
            k.rep(frames)
        for peer in peers.values():
            if peer is not None:
                peer.rep(frames)
    p_infos = {lit: (peer.close() if peer is not None else {}) for lit, peer in peers.items()}
    results = []
    for s, k in ours.items():
        info = k.close()
        for lit, peer in peers.items():
            notes = (f"{n} characters, readback, best of {reps} x {frames} frames, median {statistics.median(k.fps):.1f} fps, "
                     f"coverage {info['coverage']:.1%}, {info['draw_calls']} draw calls")
            if peer is not None:
                notes += f"; Panda median {statistics.median(peer.fps):.1f} fps, coverage {p_infos[lit].get('coverage', 0):.1%}"
            else:
                notes += f"; peer not run: {errors[lit]}"
            notes += "; both lit" if lit else "; kinema lit, Panda unlit"
            results.append(Result(f"render_crowd_{n}_{s}_skinning" + ("_vs_lit_panda" if lit else ""), max(k.fps), "fps",
                                  peer=f"Panda3D 100 {'lit ' if lit else ''}Actors, p3headlessgl (llvmpipe)",
                                  peer_value=max(peer.fps) if peer is not None else None, notes=notes))
            if peer is not None and peer.cpu_ms:
                results.append(cpu_time_result(results[-1].name, k.cpu_ms, peer.cpu_ms, results[-1].peer or ""))
    return results


if __name__ == "__main__":  # pragma: no cover
    for res in run(quick="--quick" in sys.argv):
        print(res.line())
