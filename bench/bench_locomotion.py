"""1000 characters through a 2-D blend space + two-bone IK on both legs per frame, on both cores.

Each frame, for every character: its velocity picks weights among six gaits (idle, walk, run,
strafes, backward walk; gradient-band interpolation), the blended phase advances with heel strikes
synchronised, the root motion moves it, the pose is blended in place, and both feet are planted on
a rolling height field by two-bone IK (the pelvis follows the lower foot). This is the shape of
ozz-animation's samples (sampling job, blending job, two-bone IK job, local-to-model), which are
C++ and have no Python binding to run beside it here.

* kinema compiled: :class:`kinema.anim.locomotion.CompiledLocomotion` -- one numba call,
  ``prange`` over characters (NUMBA_NUM_THREADS = the cores; the harness's one-thread pin is lifted
  for this benchmark only, in a subprocess).
* peer: the same work with kinema's own NumPy path (:class:`~kinema.anim.locomotion.Locomotion`),
  in the same run; the goal is an absolute one (>= 30 fps on the 2 cores).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from .common import Result

NAME = "locomotion"

SCRIPT = textwrap.dedent(
    r"""
    import json, sys, time
    import numpy as np
    from kinema.anim import SceneAnimator
    from kinema.anim.blendspace import BlendSpace, Motion
    from kinema.anim.locomotion import CompiledLocomotion, HeightField, Locomotion
    from kinema.assets.gaits import GAITS, locomotion_character
    from kinema.demos.locomotion import ground_height
    import numba
    N, frames, numpy_frames = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    an = SceneAnimator(locomotion_character(), warn=False, normalize_rotations=True)
    g = {x.name: x for x in GAITS}
    names = ("idle", "walk_forward", "run", "strafe_left", "strafe_right", "walk_back")
    bs = BlendSpace(an, [Motion(n, g[n].velocity, g[n].contacts) for n in names], root_motion=True)
    rng = np.random.default_rng(0)
    hf = HeightField.sample(ground_height, (-80, -80), (80, 80), 0.25)
    world = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
    world[:, 3, [0, 2]] = rng.uniform(-30, 30, (N, 2))
    params = np.stack([rng.uniform(-0.8, 0.8, N), rng.uniform(-3.6, 0.9, N)], 1)
    fast = CompiledLocomotion(bs, N, height=hf, world=world)
    slow = Locomotion(bs, N, height=hf, world=world)
    fast.step(params, 1 / 30)  # compile / load the cache
    slow.step(params, 1 / 30)

    def run(loco, n):
        best = 1e9
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(n):
                loco.step(params, 1 / 30)
            best = min(best, (time.perf_counter() - t0) / n)
        return best

    tf, ts = [], []
    for _ in range(2):  # interleaved
        tf.append(run(fast, frames))
        ts.append(run(slow, numpy_frames))
    print(json.dumps({"compiled": min(tf), "numpy": min(ts), "threads": numba.get_num_threads()}))
    """
)


def run(quick: bool = False) -> list[Result]:
    n = 200 if quick else 1000
    env = dict(os.environ)
    cores = str(os.cpu_count() or 1)
    env["NUMBA_NUM_THREADS"] = cores
    env["OMP_NUM_THREADS"] = "1"
    env["OPENBLAS_NUM_THREADS"] = "1"
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(n), "5" if quick else "20", "1" if quick else "3"],
                       capture_output=True, text=True, env=env, timeout=1800)
    if r.returncode != 0:
        raise RuntimeError(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}")
    d = json.loads(r.stdout.strip().splitlines()[-1])
    fps, peer = 1.0 / d["compiled"], 1.0 / d["numpy"]
    return [Result(f"locomotion_{n}", fps, "fps", "kinema NumPy path", peer,
                   notes=f"{n} characters, 2-D blend space of 6 gaits + root motion + 2-leg IK on a height field; "
                         f"{d['threads']} numba threads; goal >= 30 fps")]
