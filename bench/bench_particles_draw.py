"""particles_draw_100k: 100 k textured, moving billboards at 640x480, fps: kinema's instanced
path against its own CPU-quad path and point sprites, and against Panda3D drawing the same quads.

Scene: 100 k particles in a 20-unit cube 40 units in front of the camera (vertical FOV 45°),
0.4 units wide (~6 px), the 64x64 smoke image of the ch. 12 demo, additive blend, alpha test
8/255, depth test on and depth writes off. Every frame each particle moves (``pos += v·dt``,
NumPy, both sides), the frame is drawn and read back to RAM (which also makes it finish).
kinema: ``Renderer.render`` + ``read`` of a :class:`~kinema.scene.Snapshot` with one
:class:`~kinema.scene.ParticleBatch` (``method`` instanced / cpu / points). Panda3D 1.10
(``p3headlessgl``, the same llvmpipe): one ``Geom`` of 100 k quads (400 k vertices, 36 B each,
static index buffer) whose vertices are rewritten every frame through ``modifyArray`` with the
corners kinema's CPU path computes (the same numba kernel, so only the drawing differs); unlit,
the same texture, blend and alpha test, ``RTMCopyRam`` readback. The two run in separate
processes, their repetitions alternating (the machine is shared); each figure is the best.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import bench_render
from .common import Result, serve_reps

NAME = "particles_draw_100k"
REPO = Path(__file__).resolve().parents[1]
SIZE = (640, 480)
FOV_Y = math.pi / 4
DIST = 40.0
SIDE = 0.4


def _cloud(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
    vel = rng.normal(0, 1, (n, 3)).astype(np.float32)
    return pos, vel


def _camera():
    from kinema.scene import Camera

    return Camera(eye=np.array([0.0, 0.0, -DIST]), target=np.zeros(3), fov_y=FOV_Y, near=DIST - 20, far=DIST + 20)


def _image():
    from kinema.demos.chapter12 import builtin_images

    return builtin_images(64)[0]


def _panda_server(n: int) -> None:
    """Subprocess: Panda3D draws the quads; ``rep N`` renders N frames and answers ``fps F``."""
    from panda3d.core import loadPrcFileData

    loadPrcFileData("", "\n".join([
        "window-type offscreen", f"win-size {SIZE[0]} {SIZE[1]}", "sync-video false", "load-display p3headlessgl",
        "audio-library-name null", "notify-level-device fatal", "model-cache-dir ",
    ]))
    from direct.showbase.ShowBase import ShowBase
    from panda3d.core import (
        AlphaTestAttrib, ColorBlendAttrib, Geom, GeomNode, GeomTriangles, GeomVertexArrayFormat, GeomVertexData,
        GeomVertexFormat, GraphicsOutput, InternalName, Texture,
    )

    from kinema.render.particles import cpu_quads

    base = ShowBase()
    base.disableMouse()
    base.setBackgroundColor(0, 0, 0, 1)
    af = GeomVertexArrayFormat()
    af.addColumn(InternalName.getVertex(), 3, Geom.NTFloat32, Geom.CPoint)
    af.addColumn(InternalName.getColor(), 4, Geom.NTFloat32, Geom.CColor)
    af.addColumn(InternalName.getTexcoord(), 2, Geom.NTFloat32, Geom.CTexcoord)
    fmt = GeomVertexFormat.registerFormat(GeomVertexFormat(af))
    vdata = GeomVertexData("particles", fmt, Geom.UHDynamic)
    vdata.uncleanSetNumRows(4 * n)
    tris = GeomTriangles(Geom.UHStatic)
    tris.setIndexType(Geom.NTUint32)
    idx = tris.modifyVertices()
    idx.uncleanSetNumRows(6 * n)
    ib = (np.arange(n, dtype=np.uint32)[:, None] * 4 + np.array([0, 1, 2, 3, 2, 1], np.uint32)).ravel()
    np.frombuffer(memoryview(idx), np.uint32)[:] = ib
    geom = Geom(vdata)
    geom.addPrimitive(tris)
    node = GeomNode("cloud")
    node.addGeom(geom)
    cloud = base.render.attachNewNode(node)
    img = _image()
    tex = Texture("smoke")
    tex.setup2dTexture(img.shape[1], img.shape[0], Texture.TUnsignedByte, Texture.FRgba8)
    bgra = np.ascontiguousarray(img[::-1][..., [2, 1, 0, 3]])  # Panda: bottom row first, BGRA
    tex.setRamImage(bgra.tobytes())
    tex.setMinfilter(Texture.FTLinearMipmapLinear)
    cloud.setTexture(tex)
    cloud.setLightOff()
    cloud.setDepthWrite(False)
    cloud.setTwoSided(True)
    cloud.setAttrib(ColorBlendAttrib.make(ColorBlendAttrib.MAdd, ColorBlendAttrib.OIncomingAlpha, ColorBlendAttrib.OOne))
    cloud.setAttrib(AlphaTestAttrib.make(AlphaTestAttrib.MGreaterEqual, 8 / 255))
    vfov = math.degrees(FOV_Y)
    hfov = math.degrees(2 * math.atan(math.tan(FOV_Y / 2) * SIZE[0] / SIZE[1]))
    base.camLens.setFov(hfov, vfov)
    base.camLens.setNearFar(DIST - 20, DIST + 20)
    base.cam.setPos(0, -DIST, 0)   # kinema (x, y, z) -> Panda (x, z, y): same picture
    base.cam.lookAt(0, 0, 0)
    shot = Texture()
    base.win.addRenderTexture(shot, GraphicsOutput.RTMCopyRam)
    cam = _camera()
    view = cam.view()
    pos, vel = _cloud(n)
    rec = np.empty((n, 9), np.float32)
    rec[:, 3] = SIDE
    rec[:, 4:8] = 1.0
    rec[:, 8] = 0.0

    def update(task):
        np.add(pos, vel * np.float32(1 / 60), out=pos)
        rec[:, :3] = pos
        q = cpu_quads(rec, view)
        q[:, [1, 2]] = q[:, [2, 1]]
        np.frombuffer(memoryview(vdata.modifyArray(0)), np.float32)[:] = q.ravel()
        return task.cont

    base.taskMgr.add(update, "particles", sort=-100)
    for _ in range(5):
        base.taskMgr.step()
    serve_reps(base.taskMgr.step)
    pic = np.frombuffer(bytes(shot.getRamImageAs("RGB")), np.uint8).reshape(shot.getYSize(), shot.getXSize(), 3)
    info = {"coverage": float((pic.astype(int).sum(axis=2) > 24).mean()), "mean": float(pic.mean()),
            "renderer": base.win.getGsg().getDriverRenderer()}
    print("done " + json.dumps(info), flush=True)


class PandaRunner(bench_render.PandaRunner):
    """The Panda3D process of :mod:`bench.bench_render` (``rep N`` / ``quit`` protocol), running
    :func:`_panda_server` instead."""

    def __init__(self, n: int) -> None:  # noqa: D107 - the parent's I/O methods are reused as they are
        code = f"import bench.bench_particles_draw as b; b._panda_server({n})"
        self.proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.fps: list[float] = []
        self.info: dict = {}
        if self._line() != "ready":
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"Panda3D did not start: {err.strip().splitlines()[-3:]}")


class KinemaRunner(bench_render.KinemaRunner):
    """kinema's side: one particle batch moved, drawn and read back per frame (``rep`` inherited)."""

    def __init__(self, n: int, method: str, renderer) -> None:  # noqa: D107 - not the parent's set-up
        from kinema.scene import ParticleBatch, Snapshot

        self.renderer = renderer
        self.pos, self.vel = _cloud(n)
        self.batch = ParticleBatch(self.pos, np.full(n, SIDE, np.float32), np.ones((n, 4), np.float32), image=_image(),
                                   blend="additive", color_key=True, method=method)
        self.snap = Snapshot([], _camera(), background=(0.0, 0.0, 0.0), particles=[self.batch])
        self.fps: list[float] = []
        for _ in range(5):
            self.frame()

    def frame(self) -> None:
        np.add(self.pos, self.vel * np.float32(1 / 60), out=self.pos)
        self.renderer.render(self.snap)
        self.last = self.renderer.read()


def run(quick: bool = False) -> list[Result]:
    from kinema.render.renderer import Renderer

    n = 100_000
    reps, frames = (2, 5) if quick else (3, 10)
    renderer = Renderer(SIZE)
    try:
        peer: PandaRunner | None = PandaRunner(n)
    except (RuntimeError, OSError) as e:
        sys.stderr.write(f"bench {NAME}: {e}\n")
        peer = None
    ours = {m: KinemaRunner(n, m, renderer) for m in ("instanced", "cpu", "points")}
    for _ in range(reps):
        for r in ours.values():
            r.rep(frames)
        if peer is not None:
            peer.rep(frames)
    p_info = peer.close() if peer is not None else {}
    cover = {m: float((r.last.astype(int).sum(axis=2) > 24).mean()) for m, r in ours.items()}
    best = {m: max(r.fps) for m, r in ours.items()}
    base_notes = f"100k quads ~{SIDE * (1 / math.tan(FOV_Y / 2)) * SIZE[1] / 2 / DIST:.1f} px wide, additive, readback; coverage {cover['instanced']:.1%}"
    res = [
        Result("particles_draw_100k_instanced", best["instanced"], "fps", peer="kinema CPU quads", peer_value=best["cpu"],
               notes=base_notes + f"; cpu {best['cpu']:.1f} fps (coverage {cover['cpu']:.1%})"),
        Result("particles_draw_100k_points", best["points"], "fps", peer="kinema instanced", peer_value=best["instanced"],
               notes=f"point sprites, coverage {cover['points']:.1%}"),
    ]
    if peer is not None:
        pn = f"Panda median {statistics.median(peer.fps):.1f} fps, coverage {p_info.get('coverage', 0):.1%}, {p_info.get('renderer', '?')}"
        res.append(Result("particles_draw_100k_vs_panda3d", best["instanced"], "fps", peer="Panda3D p3headlessgl, 100k quads",
                          peer_value=max(peer.fps), notes=pn))
        res.append(Result("particles_draw_100k_cpu_vs_panda3d", best["cpu"], "fps", peer="Panda3D p3headlessgl, 100k quads",
                          peer_value=max(peer.fps), notes="the same CPU-built quads on both sides"))
    else:
        res.append(Result("particles_draw_100k_vs_panda3d", best["instanced"], "fps", peer="Panda3D (failed to start)"))
    renderer.release()
    return res
