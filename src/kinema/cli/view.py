"""kinema view FILE: play a model's animation in a window (pyglet + OpenGL).

Keys: [space] play/pause, [,]/[.] speed, [tab] next set, [1]-[9] blend sets in/out, [ and ]
weight of the last one, [g] CPU/GPU skinning, [k] skeleton, [b] bounds, [w] wireframe,
[n] normals, [l] lighting, [s] specular, [c] camera reset, [h] all keys, [F12] screenshot,
[Esc] quit.
Mouse: drag to orbit, right-drag to pan, wheel to zoom.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .demo import parse_size
from .render import add_scene_arguments, check_common, load_scene, parse_background, parse_blend


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="play a model in a window", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scene_arguments(p)
    p.add_argument("--size", default="800x600", help="window size WxH (default 800x600)")
    # Driving the window without a user (tests under Xvfb):
    p.add_argument("--frames", type=int, help=argparse.SUPPRESS)
    p.add_argument("--keys", help=argparse.SUPPRESS)
    p.add_argument("--screenshot", type=Path, help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..render.context import GLUnavailable
    from ..render.window import Script, check_display

    check_common(args)
    size = parse_size(args.size)
    hint = f"'kinema render {args.file} -o OUT.mp4'"
    check_display(hint)
    script = Script.parse(args.frames, args.keys, args.screenshot) if args.frames is not None else None
    scene = load_scene(args.file)
    from ..render.texture_override import TextureOverrides

    textures = TextureOverrides.parse(getattr(args, "texture", None))  # --texture NAME=VIDEO|ANIM
    textures.apply(scene)
    from ..render.camera import parse_camera
    from ..render.scene_app import SceneApp
    from ..render.window import run_window

    app = SceneApp(scene, set_name=args.set_name, skinning=args.skinning, aspect=size[0] / size[1],
                   title=Path(args.file).name, lines=True)
    app.snapshot = textures.wrap(app.snapshot)  # type: ignore[method-assign]
    if args.camera and args.camera != "auto":
        app.camera = parse_camera(args.camera, *app.bounds, size[0] / size[1])
    blend = parse_blend(args.blend)
    if blend:
        app.blend = {app.player.check_set(k) or k: w for k, w in blend.items()}
        app.selected = next(reversed(app.blend))
    app.background, bg_image = parse_background(args.background)
    from ..render.renderer import Overlays

    overlays = Overlays(skeleton=args.skeleton, bounds=args.bounds, wireframe=args.wireframe, normals=args.normals)
    dirs = [scene.source.parent] if getattr(scene, "source", None) else []
    try:
        return run_window(app, size, f"{Path(args.file).name} - kinema view", samples=args.samples, script=script, anisotropy=args.anisotropy,
                          texture_dirs=dirs, shading=args.shading, lighting=not args.unlit, overlays=overlays,
                          background_image=bg_image, specular=args.specular, headless_hint=hint)
    except GLUnavailable as e:
        raise InputError(f"cannot render: {e}") from None
