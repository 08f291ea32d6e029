"""kinema render FILE -o OUT: draw a model offscreen to a PNG (one moment), an MP4 or a GIF.

A .png shows one moment (--time, default 0) or, with --sheet, a contact sheet of moments over
--duration; a video (.mp4 H.264, .gif) plays --duration seconds (default: one loop of the set)
at --fps. --sheet with a video also writes OUT-sheet.png. FILE may be builtin:character,
builtin:stage, builtin:ground or builtin:crate.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .demo import parse_size

BUILTINS = ("character", "stage", "ground", "crate")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="render a model to a PNG, MP4 or GIF (offscreen)", description=__doc__)
    add_scene_arguments(p)
    when = p.add_mutually_exclusive_group()
    when.add_argument("--time", type=float, help="the moment to draw in a still, in seconds (default 0)")
    when.add_argument("--duration", type=float, help="seconds of animation for a video or sheet (default: one loop)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of a video (default 30)")
    p.add_argument("--size", default="640x480", help="image size WxH (default 640x480)")
    p.add_argument("--sheet", action="store_true", help="a contact sheet of moments (with a video: also OUT-sheet.png)")
    p.add_argument("--sheet-count", type=int, default=12, help="moments on a contact sheet (default 12)")
    p.add_argument("-o", "--output", type=Path, required=True, help="output file: .png, .mp4 or .gif")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(func=run)


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments ``render`` and ``view`` share."""
    p.add_argument("file", help="model file (.x, ...) or builtin:character|stage|ground|crate")
    p.add_argument("--set", dest="set_name", help="animation set to play (default: the first)")
    p.add_argument("--blend", help="blend sets with weights, e.g. walk=0.7,wave=0.3 (normalised)")
    p.add_argument("--camera", default="auto",
                   help="'auto' (frame the model), or eye=X,Y,Z [target=X,Y,Z] [fov=DEG] [up=X,Y,Z], or orbit=YAW,PITCH[,DIST]")
    p.add_argument("--skinning", choices=("cpu", "gpu"), default="gpu", help="skin on the CPU or in the vertex shader (default gpu)")
    p.add_argument("--samples", type=int, default=4, help="multisampling per pixel, 0 for none (default 4)")
    p.add_argument("--anisotropy", type=float, help="anisotropic filtering 1-16 (default: 8 on a GPU, 1 = off on llvmpipe, where it costs 1.4-4x: docs/rendering.md)")
    p.add_argument("--background", default="0,0,0.25", help="background colour R,G,B in 0..1 (default the book's 0,0,0.25) or an image file")
    p.add_argument("--unlit", action="store_true", help="no lighting: diffuse x texture (the book's default render state)")
    p.add_argument("--specular", action="store_true", help="specular highlights (D3D's SPECULARENABLE; off as in the book)")
    # -- animated textures (kinema.render.texture_override) --
    p.add_argument("--texture", action="append", metavar="NAME=VIDEO|ANIM",
                   help="replace material/texture NAME by a video (NAME=clip.mp4) or animate it "
                        "(NAME=scroll:DU,DV+rotate:DEG+scale:S, per second); repeatable, NAME * for all")
    p.add_argument("--shading", choices=("vertex", "pixel"), default="vertex",
                   help="light per vertex (D3D's Gouraud, default) or per pixel")
    for name, what in (("skeleton", "the skeleton"), ("bounds", "bounding boxes"), ("wireframe", "triangle edges"), ("normals", "vertex normals")):
        p.add_argument(f"--{name}", action="store_true", help=f"draw {what} on top")


def load_scene(text: str):
    """A scene from a file name or ``builtin:NAME``."""
    if text.lower().startswith("builtin:"):
        from .. import assets

        name = text.split(":", 1)[1].lower()
        if name not in BUILTINS:
            raise InputError(f"no built-in scene {name!r}", expected="one of " + ", ".join(BUILTINS))
        return getattr(assets, name)()
    from .. import load

    path = Path(text)
    if not path.exists():
        raise InputError("file not found", path=path)
    return load(path)


def parse_blend(text: str | None) -> dict[str, float] | None:
    if not text:
        return None
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, w = item.partition("=")
        try:
            weight = float(w) if sep else 1.0
        except ValueError:
            raise InputError(f"bad --blend item {item!r}", expected="NAME=WEIGHT, e.g. walk=0.7,wave=0.3") from None
        if weight < 0:
            raise InputError(f"bad --blend weight {weight}", expected="a weight >= 0")
        out[name.strip()] = weight
    if sum(out.values()) <= 0:
        raise InputError("--blend weights add up to 0")
    return out


def parse_background(text: str):
    """``(colour, image or None)`` from ``R,G,B`` or an image file."""
    parts = text.split(",")
    if len(parts) == 3:
        try:
            rgb = tuple(float(v) for v in parts)
        except ValueError:
            rgb = None
        if rgb is not None:
            if not all(0 <= c <= 1 for c in rgb):
                raise InputError(f"bad --background {text!r}", expected="three numbers in 0..1")
            return rgb, None
    path = Path(text)
    if not path.is_file():
        raise InputError(f"bad --background {text!r}", expected="R,G,B in 0..1 or an image file")
    from ..render.textures import load_image

    return (0.0, 0.0, 0.0), load_image(path)


def check_common(args: argparse.Namespace) -> None:
    if not 0 <= args.samples <= 16:
        raise InputError(f"bad --samples {args.samples}", expected="0 to 16")
    check_anisotropy(args)


def check_anisotropy(args: argparse.Namespace) -> None:
    a = getattr(args, "anisotropy", None)
    if a is not None and not 1.0 <= a <= 16.0:
        raise InputError(f"bad --anisotropy {a:g}", expected="1 (off) to 16")


def run(args: argparse.Namespace) -> int:
    from ..render.context import GLUnavailable

    try:
        return _run(args)
    except GLUnavailable as e:
        raise InputError(f"cannot render: {e}") from None


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..render.camera import parse_camera
    from ..render.offscreen import check_output, frame_times, render_sheet, render_still, render_video, sheet_times
    from ..render.player import ScenePlayer
    from ..render.renderer import Overlays, Renderer
    from ..render.texture_override import TextureOverrides
    from ..render.video import output_kind

    check_common(args)
    size = parse_size(args.size)
    if args.fps <= 0:
        raise InputError(f"bad --fps {args.fps}", expected="a positive number")
    if args.duration is not None and args.duration <= 0:
        raise InputError(f"bad --duration {args.duration}", expected="a positive number of seconds")
    if args.time is not None and args.time < 0:
        raise InputError(f"bad --time {args.time}", expected="a moment >= 0 seconds")
    if args.sheet_count < 1 or args.sheet_count > 100:
        raise InputError(f"bad --sheet-count {args.sheet_count}", expected="1 to 100")
    out = check_output(args.output, args.force)
    kind = output_kind(out)
    if kind == "image" and args.duration is not None and not args.sheet:
        raise InputError("a still shows one moment: use --time S, add --sheet for a contact sheet, or write .mp4/.gif")
    if kind == "video" and args.time is not None:
        raise InputError("--time picks one moment for a still: a video takes --duration")
    sheet_out = None
    if kind == "video" and args.sheet:
        sheet_out = check_output(out.with_name(out.stem + "-sheet.png"), args.force)
    if kind == "video" and out.suffix.lower() != ".gif" and (size[0] % 2 or size[1] % 2):
        raise InputError(f"H.264 video needs an even width and height, got {size[0]}x{size[1]}", expected="e.g. 640x480")
    background, bg_image = parse_background(args.background)
    blend = parse_blend(args.blend)

    scene = load_scene(args.file)
    textures = TextureOverrides.parse(getattr(args, "texture", None))  # --texture NAME=VIDEO|ANIM
    textures.apply(scene)
    player = ScenePlayer(scene, skinning=args.skinning)
    set_name = player.check_set(args.set_name)
    if blend:
        blend = {player.check_set(k) or k: w for k, w in blend.items()}
    length = player.length_seconds(set_name if not blend else next(iter(blend)))
    if kind == "video" or args.sheet:
        duration = args.duration or (length if length > 0 else 3.0)
        times = frame_times(duration, args.fps) if kind == "video" else sheet_times(duration, args.sheet_count)
    else:
        duration = 0.0
        times = np.array([args.time or 0.0])
    sample = times if len(times) <= 16 else times[np.linspace(0, len(times) - 1, 16).astype(int)]
    lo, hi = player.posed_bounds(sample, set_name, blend)
    camera = parse_camera(args.camera, lo, hi, size[0] / size[1])
    dirs = [scene.source.parent] if getattr(scene, "source", None) else []
    renderer = Renderer(size, samples=args.samples, texture_dirs=dirs, lighting=not args.unlit, background_image=bg_image,
                        anisotropy=args.anisotropy, shading=args.shading, specular=args.specular)
    overlays = Overlays(skeleton=args.skeleton, bounds=args.bounds, wireframe=args.wireframe, normals=args.normals, text=False)

    def snap(t: float):
        return player.snapshot(t, camera, set_name=set_name, weights=blend, lines=args.skeleton, background=background)

    snap = textures.wrap(snap)

    written = []
    if kind == "image":
        if args.sheet:
            render_sheet(renderer, snap, times, out, overlays, force=args.force)
            written.append(("contact sheet", out))
        else:
            render_still(renderer, snap(float(times[0])), out, overlays, force=args.force)
            written.append(("picture", out))
    else:
        label = Path(args.file).name
        idx = set(np.unique(np.floor(np.arange(min(args.sheet_count, len(times))) * len(times) / min(args.sheet_count, len(times))).astype(int)).tolist()) if sheet_out else set()
        kept: dict[float, np.ndarray] = {}
        render_video(renderer, snap, times, args.fps, out, overlays, label=label,
                     on_frame=lambda i, t, img: kept.__setitem__(t, img) if i in idx else None, force=args.force)
        written.append(("video", out))
        if sheet_out is not None:
            render_sheet(renderer, snap, times[sorted(idx)], sheet_out, overlays, images=kept, force=args.force)
            written.append(("contact sheet", sheet_out))
    for w in renderer.textures.warnings:
        print(f"warning: {w}")
    if not player.animated:
        what = "rest pose"
    elif blend:
        what = "blend " + ",".join(f"{k or '(unnamed)'}={v:g}" for k, v in blend.items())
    else:
        shown = set_name if set_name is not None else (player.set_names[0] if player.set_names else None)
        what = f"set {shown or '(unnamed)'}"
    skin = f", {args.skinning} skinning" if any(m.is_skinned for m in scene.meshes) else ""
    print(f"{Path(args.file).name}: {len(times)} moment{'s' if len(times) != 1 else ''}, {what}{skin}, {size[0]}x{size[1]}")
    for label, p in written:
        print(f"  {label}: {p}")
    renderer.release()
    return 0
