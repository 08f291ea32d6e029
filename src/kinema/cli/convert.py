"""``kinema convert IN OUT``: load any model kinema reads and write it as .x, .glb or .gltf.

The output format comes from OUT's extension. glTF (see docs/gltf.md): ``.glb`` is one file with
textures embedded; ``.gltf`` writes ``OUT.bin`` and ``OUT_<n>.png`` beside it. Textures are read
only from inside IN's folder and the folders given with ``--texture-dir`` (a model's texture name
that escapes them, by ``..`` or an absolute path, is a warning, and that file is never opened).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError

OUTPUTS = (".x", ".glb", ".gltf")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert a model (any format kinema.load reads) to .x, .glb or .gltf", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", type=Path, help="input file (.x in any encoding, .ms3d, .md2, .glb, .gltf)")
    p.add_argument("output", type=Path, help="output file: .x, .glb or .gltf")
    p.add_argument("--format", choices=("txt", "bin", "tzip", "bzip"), default="txt", help=".x output encoding (default txt)")
    p.add_argument("--float-size", type=int, choices=(32, 64), default=32, help=".x float precision of the output (default 32)")
    p.add_argument("--texture-dir", type=Path, action="append", default=[], metavar="DIR",
                   help="another folder textures may be read from (repeatable; default: only the input's folder)")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run)


def convert_file(src: Path, out: Path, *, force: bool = False, texture_dirs: list[Path] | None = None, root: Path | None = None,
                 x_format: str = "txt", float_size: int = 32) -> tuple[str, list[str]]:
    """Convert one file; returns (a one-line summary, warnings). ``root``: the folder textures may
    come from (default ``src``'s folder), plus ``texture_dirs``."""
    import kinema

    suffix = out.suffix.lower()
    if suffix not in OUTPUTS:
        raise InputError("unknown output format", path=out, expected="a name ending in .x, .glb or .gltf")
    if not src.exists():
        raise InputError("no such file", path=src)
    if out.exists() and not force:
        raise InputError("output exists (use --force to overwrite)", path=out)
    if out.exists() and out.resolve() == src.resolve():
        raise InputError("output is the input file", path=out)
    from ..outputs import atomic_output

    scene = kinema.load(src)
    warnings = [str(w) for w in scene.extras.get("warnings", [])]
    if suffix == ".x":
        from ..scene.to_x import save_x

        with atomic_output(out, force=force) as tmp:  # never a half-written OUT
            save_x(scene, tmp, format=x_format, float_size=float_size)
        what = f"{x_format}, {float_size}-bit floats"
    else:
        from ..scene.to_gltf import save_gltf

        roots = [root or src.parent] + list(texture_dirs or [])
        doc = save_gltf(scene, out, force=force, texture_roots=roots)
        warnings += doc.warnings
        what = f"glTF 2.0 {'binary' if suffix == '.glb' else 'JSON'}"
    summary = (f"{src} -> {out} ({what}): {len(scene.frames)} frames, {len(scene.meshes)} meshes, "
               f"{len(scene.animation_sets)} animation sets" + (f", {len(scene.morph_sets)} morph sets" if scene.morph_sets else ""))
    return summary, warnings


def run(args: argparse.Namespace) -> int:
    summary, warnings = convert_file(args.input, args.output, force=args.force, texture_dirs=args.texture_dir,
                                     x_format=args.format, float_size=args.float_size)
    for w in warnings:
        print(f"kinema convert: warning: {w}", file=sys.stderr)
    print(summary)
    return 0
