"""1000 copies of tiny.x sampled, blended (2 sets) and CPU-skinned per frame: kinema vs Panda3D.

The same clip is played twice per character, half a cycle apart, blended 50/50 (Panda's own
benchmark blend, peer-baselines §3b), and every character is at its own frame (phase ``i``).
Both sides produce posed positions and normals of all 4432 vertices of every character.

* kinema: :class:`kinema.anim.crowd.Crowd` -- one numba call per frame for all characters
  (key search, rigid matrix-key interpolation, normalised blend, hierarchy, palettes, LBS), on one
  thread and on all cores; on all cores also with plain instead of streaming output stores.
* Panda3D 1.10 (peer), in a subprocess kept alive, its repetitions alternating with kinema's: ``Actor(tiny.x)`` via Panda's own DirectX loader
  (``load-file-type p3ptloader`` first), ``hardware-animated-vertices false``, blending by binding
  the animation twice with ``setAnimBlendFlag``/``setControlEffect(0.5)``; per frame
  ``clock.tick()``, ``pose()`` both controls, ``Character.update()``,
  ``Geom.getAnimatedVertexData()`` (the CPU skinning the renderer would trigger).

Needs the book's ``Chap04/Data/tiny.x`` (``KINEMA_BOOK_DATA`` or ``../shared/book/cd``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time

import numpy as np

from .common import Result, book_file

NAME = "characters"

PANDA = textwrap.dedent(
    r"""
    import json, sys, time
    from panda3d.core import loadPrcFileData
    loadPrcFileData("", "load-file-type p3ptloader\nwindow-type none\naudio-library-name null\n"
                        "notify-level-device fatal\nmodel-cache-dir \nhardware-animated-vertices false\n"
                        "notify-level error\ndefault-directnotify-level error")
    from direct.showbase.ShowBase import ShowBase
    from panda3d.core import ClockObject, Thread, Filename, GeomVertexReader
    base = ShowBase(windowType="none")
    from direct.actor.Actor import Actor
    path, N, frames, reps = Filename.fromOsSpecific(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    t0 = time.perf_counter()
    actors = [Actor(path) for _ in range(N)]
    create = time.perf_counter() - t0
    ctrls, chars, geoms = [], [], []
    for a in actors:
        c1 = a.getAnimControl(a.getAnimNames()[0])
        pb = a.getPartBundle("modelRoot")
        c2 = pb.bindAnim(c1.getAnim(), -1)
        pb.setAnimBlendFlag(True); pb.setControlEffect(c1, 0.5); pb.setControlEffect(c2, 0.5)
        ctrls.append((c1, c2))
        chars += [n.node() for n in a.findAllMatches("**/+Character")]
        for g in a.findAllMatches("**/+GeomNode"):
            geoms += [g.node().getGeom(i) for i in range(g.node().getNumGeoms())]
    nf = ctrls[0][0].getNumFrames()
    clock = ClockObject.getGlobalClock(); clock.setMode(ClockObject.MNonRealTime); clock.setFrameRate(60)
    thread = Thread.getCurrentThread()
    def frame(f):
        clock.tick()
        for i, (c1, c2) in enumerate(ctrls):
            c1.pose((f + i) % nf); c2.pose((f + i + nf // 2) % nf)
        for ch in chars: ch.update()
        for g in geoms: g.getAnimatedVertexData(True, thread)
    def verts(g):
        r = GeomVertexReader(g.getAnimatedVertexData(True, thread), "vertex"); out = []
        while not r.isAtEnd():
            v = r.getData3(); out.append((v[0], v[1], v[2]))
        return out
    frame(0); a = verts(geoms[0]); frame(1); b = verts(geoms[0])
    moved = sum(1 for p, q in zip(a, b) if max(abs(p[k] - q[k]) for k in range(3)) > 1e-6) / len(a)
    print(json.dumps({"create": create, "moved": moved, "verts": len(a), "chars": len(chars), "geoms": len(geoms)}), flush=True)
    for r in range(reps):  # one repetition per line read, so the caller can alternate with kinema
        sys.stdin.readline()
        t = time.perf_counter()
        for f in range(frames):
            frame(2 + r * frames + f)
        print(json.dumps({"rep": (time.perf_counter() - t) / frames}), flush=True)
    """
)


def run(quick: bool = False) -> list[Result]:
    import kinema
    from kinema.anim import SceneAnimator
    from kinema.anim.crowd import Crowd

    tiny = book_file(4, "tiny.x")
    n = 100 if quick else 1000
    frames, reps = (3, 3) if quick else (10, 5)
    an = SceneAnimator(kinema.load(tiny), matrix_interpolation="rigid", warn=False)
    clip = an.clips[0]
    key_dt = 80.0  # tiny's keys are every 80 ticks: Panda's "frames"
    n_frames = int(round(clip.length / key_dt)) + 1
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    crowds = {1: Crowd(an, [None, None], n=n, threads=1), cores: Crowd(an, [None, None], n=n, threads=cores)}
    crowd = crowds[cores]
    # the same work with plain (cache-allocating) output stores: what the streaming stores give on all cores
    plain = Crowd(an, [None, None], n=n, threads=cores, stream=False)
    weights = np.full((n, 2), 0.5)
    phase = np.arange(n)

    def ticks_at(f: int) -> np.ndarray:
        a = ((f + phase) % n_frames) * key_dt
        b = ((f + phase + n_frames // 2) % n_frames) * key_dt
        return np.stack([a, b], axis=1)

    for c in [*crowds.values(), plain]:
        c.update_ticks(ticks_at(0), weights)  # compile / load the cached kernel
    p0 = crowd.positions[0].copy()
    crowd.update_ticks(ticks_at(1), weights)
    moved = float((np.abs(crowd.positions[0] - p0).max(axis=1) > 1e-6).mean())
    crowds[1].update_ticks(ticks_at(1), weights)
    plain.update_ticks(ticks_at(1), weights)
    if not (np.array_equal(crowds[1].positions, crowd.positions) and np.array_equal(plain.normals, crowd.normals)):
        raise RuntimeError("Crowd with one thread, with all threads and with plain stores disagree")
    proc = subprocess.Popen([sys.executable, "-c", PANDA, str(tiny), str(n), str(frames), str(reps)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        if not line:
            raise RuntimeError(f"Panda3D run failed: {proc.stderr.read().strip().splitlines()[-1:]}")  # type: ignore[union-attr]
        panda = json.loads(line)
        runs: dict = {**crowds, "plain": plain}
        ktimes: dict = {k: [] for k in runs}
        kcpu: dict = {k: [] for k in runs}  # process CPU time per frame (all threads): the load disturbs it less
        ptimes = []
        for r in range(reps):  # alternate kinema (1 core, all cores, plain stores) and Panda repetitions so all see the same load
            for k, c in runs.items():
                t, cpu = time.perf_counter(), time.process_time()
                for f in range(frames):
                    c.update_ticks(ticks_at(2 + r * frames + f), weights)
                ktimes[k].append((time.perf_counter() - t) / frames)
                kcpu[k].append((time.process_time() - cpu) / frames)
            proc.stdin.write("go\n")  # type: ignore[union-attr]
            proc.stdin.flush()  # type: ignore[union-attr]
            ptimes.append(json.loads(proc.stdout.readline())["rep"])  # type: ignore[union-attr]
    finally:
        proc.kill()
        proc.wait()
    panda["best"], panda["median"] = min(ptimes), float(np.median(ptimes))
    V = crowd.binding.n_vertices
    one_best, one_med = min(ktimes[1]), float(np.median(ktimes[1]))
    k_best, k_med = min(ktimes[cores]), float(np.median(ktimes[cores]))
    shared = float(crowd.shared.mean())
    pl_best = min(ktimes["plain"])

    def cpu_at_best(k: object) -> float:  # the CPU time of the repetition with the best wall time
        return kcpu[k][int(np.argmin(ktimes[k]))] * 1e3
    return [
        Result(
            f"characters_{n}_fps_1core", 1.0 / one_best, "frames/s", peer="Panda3D Actor blend + CPU skinning (1 core)", peer_value=1.0 / panda["best"],
            notes=f"kinema on one thread: {one_best * 1e3:.1f} ms/frame (median {one_med * 1e3:.1f}, CPU {cpu_at_best(1):.1f} ms); normals from the position blend for {shared:.0%} of the characters",
        ),
        Result(
            f"characters_{n}_fps", 1.0 / k_best, "frames/s", peer="Panda3D Actor blend + CPU skinning", peer_value=1.0 / panda["best"],
            notes=f"kinema on {cores} threads (goal 60 fps); {n} x tiny.x ({V} vertices, <=2 influences, positions+normals), 2-set blend; kinema {k_best * 1e3:.1f} ms/frame "
            f"(median {k_med * 1e3:.1f}, CPU of all threads {cpu_at_best(cores):.1f} ms), Panda {panda['best'] * 1e3:.1f} ms (median {panda['median'] * 1e3:.1f}); "
            f"moved fraction kinema {moved:.3f} / Panda {panda['moved']:.3f}; Panda created {panda['chars']} actors in {panda['create']:.1f} s",
        ),
        Result(
            f"characters_{n}_fps_plain_stores", 1.0 / pl_best, "frames/s", peer="kinema with streaming stores (the line above)", peer_value=1.0 / k_best,
            notes=f"the same crowd on {cores} threads with plain output stores: {pl_best * 1e3:.1f} ms/frame (median {float(np.median(ktimes['plain'])) * 1e3:.1f}, "
            f"CPU {cpu_at_best('plain'):.1f} ms); a ratio < 1: the streaming (non-temporal) stores help",
        ),
        Result(
            f"characters_{n}_us_per_character", k_best / n * 1e6, "us", peer="Panda3D", peer_value=panda["best"] / n * 1e6, higher_is_better=False,
            notes="sample 2 clips + blend + 48-frame hierarchy + 35-bone palette + skin 4432 vertices",
        ),
    ]
