"""``kinema demo``: run the book's demos (and the default one) in a window or headless.

With no name it renders the default demo (the built-in character walking around a crate) to a
video and a contact sheet in ./kinema-out/ and prints both paths. ``kinema demo NAME`` opens a
window; ``--headless -o OUT`` writes OUT instead (.mp4, .gif, or .png: a contact sheet of the run,
or the moment --time). Existing files are never overwritten without --force.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from ..errors import InputError

DEFAULT_DEMO = "walk"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run a demo (default: the built-in character walking)", description=__doc__)
    p.add_argument("name", nargs="?", help="demo name (see --list); default: the built-in character walking")
    p.add_argument("--list", action="store_true", help="list the demos and exit")
    p.add_argument("--headless", action="store_true", help="render offscreen to a file instead of opening a window")
    p.add_argument("-o", "--output", type=Path, help="output video/image (.mp4, .gif, .png) for --headless")
    p.add_argument("--duration", type=float, help="seconds to render headless (default: the demo's own)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second for headless output (default 30)")
    p.add_argument("--size", default="640x480", help="image size WxH (default 640x480)")
    p.add_argument("--poses", type=Path, help="also save the per-frame poses (.npz) of a headless run")
    p.add_argument("--data", type=Path, help="book CD folder (holding Chap02 ...); default $KINEMA_BOOK_DATA")
    p.add_argument("--time", type=float, help="with a .png output: the one moment (seconds) to draw")
    p.add_argument("--skinning", choices=("cpu", "gpu"), help="where skinned meshes are skinned (default: the demo's)")
    p.add_argument("--samples", type=int, default=4, help="multisampling per pixel, 0 for none (default 4)")
    p.add_argument("--anisotropy", type=float, help="anisotropic filtering 1-16 (default: 8 on a GPU, 1 = off on llvmpipe, where it costs 1.4-4x: docs/rendering.md)")
    p.add_argument("--skeleton", action="store_true", help="draw the skeleton over the meshes (headless)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    # Driving the window without a user (tests under Xvfb):
    p.add_argument("--frames", type=int, help=argparse.SUPPRESS)
    p.add_argument("--keys", help=argparse.SUPPRESS)
    p.add_argument("--screenshot", type=Path, help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"bad --size {text!r}", expected="WIDTHxHEIGHT, e.g. 640x480") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"bad --size {text!r}", expected="each side between 16 and 8192")
    return w, h


def run(args: argparse.Namespace) -> int:
    from .. import demos

    if args.list:
        for name, cls in demos.registry().items():
            print(f"{name:20s} ch.{cls.chapter:<3d} {cls.title}")
        return 0
    name = args.name or DEFAULT_DEMO
    if args.fps <= 0:
        raise InputError(f"bad --fps {args.fps}", expected="a positive number")
    if args.duration is not None and args.duration <= 0:
        raise InputError(f"bad --duration {args.duration}", expected="a positive number of seconds")
    size = parse_size(args.size)
    if args.samples < 0 or args.samples > 16:
        raise InputError(f"bad --samples {args.samples}", expected="0 to 16")
    from .render import check_anisotropy

    check_anisotropy(args)
    if args.time is not None and args.time < 0:
        raise InputError(f"bad --time {args.time}", expected="a moment >= 0 seconds")
    if args.data is not None and not args.data.is_dir():
        raise InputError("book data folder not found", path=args.data)
    try:
        cls = demos.get(name)
    except InputError:
        if args.name is None:  # the default demo has not landed yet: show the built-in scene
            from ..assets import stage

            print(stage().summary())
            return 0
        raise
    demo = cls(args.data)
    duration = args.duration or cls.duration
    if importlib.util.find_spec("kinema.render") is not None:
        from ..render.demo_runner import run_demo  # type: ignore[import-not-found]

        return int(run_demo(demo, args, size=size, duration=duration) or 0)
    # No renderer yet: step the demo headless and record its poses.
    from ..progress import Progress

    frames = demos.run_headless(demo, duration, args.fps, progress=Progress(int(duration * args.fps), name, "frames"))
    out = args.poses or Path(f"{name}-poses.npz")
    frames.save(out, force=args.force)
    print(f"{demo.title}: {len(frames.times)} frames from {demo.source}; poses written to {out}")
    return 0
