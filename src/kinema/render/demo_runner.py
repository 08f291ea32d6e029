"""Runs any :class:`~kinema.demos.Demo` (GL-free, snapshot per moment): in a window or to files.

``kinema demo NAME`` opens the window (keys the demo declares go to ``demo.on_key``, its
``help_line()`` is shown); ``--headless`` renders offscreen to ``-o OUT`` (.mp4, .gif, or .png:
a contact sheet of the run, or the moment ``--time``). The default demo (no name) writes a
video *and* a contact sheet into ``./kinema-out/`` and prints both paths.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..demos import Demo, DemoFrames
from ..errors import InputError
from ..outputs import check_writable
from .context import GLUnavailable
from .offscreen import check_output, frame_times, free_name, render_sheet, render_video, render_still
from .renderer import Overlays, Renderer
from .video import output_kind

__all__ = ["run_demo", "DEFAULT_FOLDER", "SHEET_FRAMES"]

DEFAULT_FOLDER = Path("kinema-out")
SHEET_FRAMES = 12


def _opt(args: argparse.Namespace, name: str, default=None):
    return getattr(args, name, default) if getattr(args, name, None) is not None else default


def run_demo(demo: Demo, args: argparse.Namespace, size: tuple[int, int], duration: float) -> int:
    skinning = _opt(args, "skinning")
    if skinning is not None and hasattr(demo, "skinning"):
        demo.skinning = skinning  # type: ignore[attr-defined]
    default_demo = getattr(args, "name", None) is None
    try:
        if default_demo or getattr(args, "headless", False):
            return _headless(demo, args, size, duration, default_demo)
        return _window(demo, args, size)
    except GLUnavailable as e:
        raise InputError(f"cannot render: {e}") from None


def _window(demo: Demo, args: argparse.Namespace, size: tuple[int, int]) -> int:
    from .window import Script, check_display, run_window

    if getattr(args, "output", None) is not None:
        raise InputError("-o/--output needs --headless (the window shows the demo instead)")
    check_display()
    script = None
    if _opt(args, "frames") is not None:
        script = Script.parse(int(args.frames), _opt(args, "keys"), _opt(args, "screenshot"))
    return run_window(demo, size, f"{demo.title} - kinema", samples=int(_opt(args, "samples", 4)), script=script,
                      anisotropy=_opt(args, "anisotropy", getattr(demo, "anisotropy", None)))


def _headless(demo: Demo, args: argparse.Namespace, size: tuple[int, int], duration: float, default_demo: bool) -> int:
    fps = float(_opt(args, "fps", 30.0))
    force = bool(_opt(args, "force", False))
    moment = _opt(args, "time")
    out = _opt(args, "output")
    sheet_path: Path | None = None
    if out is None:
        DEFAULT_FOLDER.mkdir(parents=True, exist_ok=True)
        video_path, sheet_path = free_name(DEFAULT_FOLDER, demo.name, (".mp4", "-sheet.png"))
    else:
        video_path = check_output(out, force)
        if default_demo and output_kind(video_path) == "video":
            sheet_path = check_output(video_path.with_name(video_path.stem + "-sheet.png"), force)
    kind = output_kind(video_path)
    if _opt(args, "poses") is not None:
        check_writable(_opt(args, "poses"), force=force)  # before rendering, not after
    if moment is not None and kind != "image":
        raise InputError("--time picks one moment: it needs a .png (or other image) output")
    if kind == "video" and video_path.suffix.lower() != ".gif" and (size[0] % 2 or size[1] % 2):
        raise InputError(f"H.264 video needs an even width and height, got {size[0]}x{size[1]}", expected="e.g. 640x480")

    # --anisotropy, else the demo's own (a demo may lower it), else auto (off on llvmpipe: issue #10)
    aniso = _opt(args, "anisotropy", getattr(demo, "anisotropy", None))
    renderer = Renderer(size, samples=int(_opt(args, "samples", 4)), anisotropy=None if aniso is None else float(aniso),
                        specular=bool(getattr(demo, "specular", False)))
    overlays = Overlays(skeleton=bool(_opt(args, "skeleton", False)))
    records: dict[str, list[np.ndarray]] = {}
    times = frame_times(duration, fps)

    def snap(t: float):
        s = demo.snapshot(t)
        for k, v in demo.poses(t).items():
            records.setdefault(k, []).append(np.asarray(v))
        return s

    written: list[tuple[str, Path]] = []
    if kind == "image":
        if moment is not None:
            render_still(renderer, snap(float(moment)), video_path, overlays, time=float(moment), force=force)
            written.append(("picture", video_path))
            times = np.array([float(moment)])
        else:
            idx = _sheet_indices(len(times))
            render_sheet(renderer, snap, times[idx], video_path, overlays, force=force)
            times = times[idx]
            written.append(("contact sheet", video_path))
    else:
        idx = set(_sheet_indices(len(times)).tolist()) if sheet_path is not None else set()
        kept: dict[float, np.ndarray] = {}

        def keep(i: int, t: float, img: np.ndarray) -> None:
            if i in idx:
                kept[t] = img

        render_video(renderer, snap, times, fps, video_path, overlays, label=demo.name, on_frame=keep,
                     audio=demo.audio_track(), audio_loop=demo.audio_loop, force=force)
        written.append(("video", video_path))
        if sheet_path is not None:
            sel = times[sorted(idx)]
            render_sheet(renderer, snap, sel, sheet_path, overlays, images=kept, force=force)
            written.append(("contact sheet", sheet_path))
    pose_path = _opt(args, "poses")
    if pose_path is not None and records:
        n = len(times)
        DemoFrames(np.asarray(times), {k: np.stack(v[:n]) for k, v in records.items()}).save(pose_path, force=force)
        written.append(("poses", Path(pose_path)))
    for warning in renderer.textures.warnings:
        print(f"warning: {warning}")
    renderer.release()
    w, h = size
    print(f"{demo.title}: {len(times)} frame{'s' if len(times) != 1 else ''} at {w}x{h} from {demo.source}")
    for what, p in written:
        print(f"  {what}: {p}")
    return 0


def _sheet_indices(n: int) -> np.ndarray:
    k = min(SHEET_FRAMES, n)
    return np.unique(np.floor(np.arange(k) * n / k).astype(int))
