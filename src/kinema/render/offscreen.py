"""Rendering moments to files: one still, a video, or a contact sheet, with a progress bar.

Shared by ``kinema render``, ``kinema demo --headless`` and the default demo. Files are never
overwritten silently: an existing explicit output needs ``force``; default names get a free
numbered variant (``walk-2.mp4``). Every file is written through
:func:`kinema.outputs.atomic_output`: it takes its name only once complete (``force`` replaces an
old file only then), and an interrupted run leaves no file under the asked name.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..errors import InputError
from ..outputs import atomic_output
from ..progress import Progress
from ..scene import Snapshot
from .renderer import Overlays, Renderer
from .video import VideoWriter, contact_sheet, output_kind, write_image

__all__ = ["check_output", "free_name", "render_still", "render_video", "render_sheet", "sheet_times", "frame_times",
           "SLOW_FRAME_SECONDS", "slow_frame_cause"]

#: :func:`render_video` warns (on stderr, naming the frame and its time) about a frame slower than this.
SLOW_FRAME_SECONDS = 2.0


def check_output(path: str | os.PathLike[str], force: bool) -> Path:
    """``path`` if it may be written (missing, or ``force``); its folder must exist."""
    p = Path(path)
    if p.exists() and p.is_dir():
        raise InputError("output is a directory", path=p, expected="a file name such as out.mp4")
    if p.exists() and not force:
        raise InputError("output file exists (use --force to overwrite it)", path=p)
    if not p.parent.exists():
        raise InputError("output folder does not exist", path=p.parent)
    output_kind(p)
    return p


def free_name(folder: Path, stem: str, suffixes: Sequence[str]) -> list[Path]:
    """``folder/stem{suffix}`` for each suffix, numbered (``stem-2``...) until none of them exists."""
    n = 1
    while True:
        s = stem if n == 1 else f"{stem}-{n}"
        paths = [folder / f"{s}{suf}" for suf in suffixes]
        if not any(p.exists() for p in paths):
            return paths
        n += 1


def frame_times(duration: float, fps: float, start: float = 0.0) -> np.ndarray:
    n = max(1, int(round(duration * fps)))
    return start + np.arange(n) / fps


def sheet_times(duration: float, count: int = 12, start: float = 0.0) -> np.ndarray:
    """``count`` moments spread over ``[start, start + duration)`` (the last one short of the end)."""
    return start + np.arange(count) * (duration / count)


def render_still(renderer: Renderer, snapshot: Snapshot, path: Path, overlays: Overlays | None = None,
                 time: float = 0.0, *, force: bool = False) -> Path:
    renderer.animated.at(time, sync=True)  # video textures: the frame for this moment
    image = renderer.render_image(snapshot, overlays)
    with atomic_output(path, force=force) as tmp:
        write_image(tmp, image)
    return Path(path)


def slow_frame_cause(compile_seconds: float) -> str:
    """What to add to a slow frame's warning when compiling kernels took part of it."""
    if compile_seconds < 0.5:
        return ""
    return (f", {compile_seconds:.1f} s of it compiling kinema's kernels on first use"
            " (later runs load them from numba's cache)")


def render_video(
    renderer: Renderer, snapshot_at: Callable[[float], Snapshot], times: Sequence[float], fps: float, path: Path,
    overlays: Overlays | None = None, *, label: str = "rendering", progress: bool = True,
    on_frame: Callable[[int, float, np.ndarray], None] | None = None,
    audio: Path | None = None, audio_loop: bool = False, force: bool = False,
    warn_after: float = SLOW_FRAME_SECONDS,
) -> Path:
    """Render each moment of ``times`` and encode them to ``path`` (MP4/GIF).

    ``audio`` (e.g. ``Demo.audio_track()``) is muxed in, starting with the first frame (see VideoWriter).
    A frame whose snapshot and drawing take more than ``warn_after`` seconds gets a warning on
    stderr naming its index and time (a hang guard for users: llvmpipe once took 165 s on one).
    """
    from numba.core.event import install_timer

    bar = Progress(len(times), label, "frames", enabled=progress)
    with atomic_output(path, force=force) as tmp, \
            VideoWriter(tmp, fps, renderer.size, audio=audio, audio_loop=audio_loop) as writer, bar:
        for i, t in enumerate(times):
            compiling: list[float] = []
            start = time.perf_counter()
            with install_timer("numba:compile", compiling.append):  # a first run compiles the kernels it meets
                renderer.animated.at(float(t), sync=True)  # video textures: the frame for t, exactly
                img = renderer.render_image(snapshot_at(float(t)), overlays)
            took = time.perf_counter() - start
            if took > warn_after:
                print(f"\nwarning: frame {i} (t = {float(t):.3f} s) took {took:.1f} s to render" + slow_frame_cause(sum(compiling)),
                      file=sys.stderr, flush=True)
            writer.write(img)
            if on_frame is not None:
                on_frame(i, float(t), img)
            bar.update(i + 1)
    return Path(path)


def render_sheet(
    renderer: Renderer, snapshot_at: Callable[[float], Snapshot], times: Sequence[float], path: Path,
    overlays: Overlays | None = None, *, images: dict[float, np.ndarray] | None = None, cols: int | None = None,
    force: bool = False,
) -> Path:
    """A contact sheet of ``times`` (labelled ``t = 1.25 s``); ``images`` holds moments already rendered."""
    pics = []
    for t in times:
        img = None if images is None else images.get(float(t))
        if img is None:
            renderer.animated.at(float(t), sync=True)  # video textures: the frame for t
            img = renderer.render_image(snapshot_at(float(t)), overlays)
        pics.append(img)
    sheet = contact_sheet(pics, [f"t = {t:.2f} s" for t in times], cols=cols)
    with atomic_output(path, force=force) as tmp:
        write_image(tmp, sheet)
    return Path(path)
