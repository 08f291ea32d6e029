"""Headless demo frame time: skeletalanimblend against skeletalanim (issue #10's acceptance).

Both demos run on the CD's tiny.x (``../shared/book/cd``) for their whole default duration (6 s
at 30 fps = 180 frames), 640x480, with the CLI's defaults (4 samples, anisotropy auto: off on
llvmpipe), snapshot + draw + read-back per frame, no encoding. Issue #10: one frame of
skeletalanimblend took 165 s in llvmpipe's anisotropic filter; the goal is a run under 3x the
skeletalanim run of the same length, measured in the same process. The figure is ms per frame
(lower is better); the peer is skeletalanim; the worst single frame is in the notes.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from .common import Result

NAME = "demo_frames"

CD = Path(__file__).resolve().parents[1].parent / "shared" / "book" / "cd"


def _run(name: str, seconds: float) -> tuple[float, float]:
    from kinema.demos import get
    from kinema.render.offscreen import frame_times
    from kinema.render.renderer import Renderer

    demo = get(name)(CD)
    renderer = Renderer((640, 480), samples=4, anisotropy=None)
    try:
        renderer.render_image(demo.snapshot(0.0))  # compile the shaders first
        times = frame_times(seconds, 30.0)
        worst = 0.0
        start = time.perf_counter()
        for t in times:
            t0 = time.perf_counter()
            renderer.render_image(demo.snapshot(float(t)))
            worst = max(worst, time.perf_counter() - t0)
        return (time.perf_counter() - start) / len(times) * 1000.0, worst * 1000.0
    finally:
        renderer.release()


def run(quick: bool = False) -> list[Result]:
    if not CD.is_dir():
        raise RuntimeError(f"needs the book CD at {CD}")
    os.environ.setdefault("KINEMA_BOOK_DATA", str(CD))
    seconds = 1.5 if quick else 6.0
    base, base_worst = _run("skeletalanim", seconds)
    blend, blend_worst = _run("skeletalanimblend", seconds)
    return [Result("skeletalanimblend frame", blend, "ms", peer="skeletalanim", peer_value=base, higher_is_better=False,
                   notes=f"{seconds:g} s at 30 fps, 640x480, defaults; worst frame {blend_worst:.0f} ms vs {base_worst:.0f} ms; goal: ratio > 1/3")]
