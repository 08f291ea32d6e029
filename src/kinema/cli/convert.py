"""``kinema convert IN OUT.x``: load any model kinema reads and write it as an .X file."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert a model (any format kinema.load reads) to an .X file", description=__doc__)
    p.add_argument("input", type=Path, help="input file (.x in any encoding, .ms3d, ...)")
    p.add_argument("output", type=Path, help="output .x file")
    p.add_argument("--format", choices=("txt", "bin", "tzip", "bzip"), default="txt", help="output encoding (default txt)")
    p.add_argument("--float-size", type=int, choices=(32, 64), default=32, help="float precision of the output (default 32)")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import kinema

    from ..scene.to_x import save_x

    src: Path = args.input
    out: Path = args.output
    if not src.exists():
        raise InputError("no such file", path=src)
    if out.suffix.lower() != ".x":
        raise InputError("the output must be an .x file", path=out, expected="a name ending in .x")
    if out.exists() and not args.force:
        raise InputError("output exists (use --force to overwrite)", path=out)
    if out.exists() and out.resolve() == src.resolve():
        raise InputError("output is the input file", path=out)
    from ..outputs import atomic_output

    scene = kinema.load(src)
    with atomic_output(out, force=args.force) as tmp:  # never a half-written OUT
        save_x(scene, tmp, format=args.format, float_size=args.float_size)
    print(f"{src} -> {out} ({args.format}, {args.float_size}-bit floats): {len(scene.frames)} frames, "
          f"{len(scene.meshes)} meshes, {len(scene.animation_sets)} animation sets"
          + (f", {len(scene.morph_sets)} morph sets" if scene.morph_sets else ""))
    return 0
