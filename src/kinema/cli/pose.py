"""``kinema pose``: evaluate an animation set at one moment; print frame matrices, save vertices.

``--json`` prints ``{"frames": {name: [16 floats]}}``: every named frame's combined (model-space)
matrix, row-major, row-vector convention (translation in elements 12-14), as the file stores it
(left-handed; unnamed frames have no name to key them by and are left out; of frames sharing a
name the first, as D3DX's ``Find``). ``--vertices OUT.npy`` saves all meshes' posed positions
(morphed by the morph set of that name, then skinned or moved by their frame), concatenated in
file order, as an ``(N, 3)`` float64 array in the file's own space. ``--set`` may name a skeletal
set, a morph set (MD2 animations, the book's MorphAnimationSet) or both. Without ``--json`` a short
table of frame origins is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..errors import InputError
from ..outputs import atomic_output, check_writable


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("pose", help="evaluate an animation set at one time (frame matrices, posed vertices)", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", type=Path, help="a scene file (.x, .ms3d, ...)")
    p.add_argument("--set", dest="set_name", metavar="NAME", help="animation set (case-insensitive; default: the first)")
    when = p.add_mutually_exclusive_group(required=True)
    when.add_argument("--tick", type=float, metavar="T", help="time in the set's ticks")
    when.add_argument("--time", type=float, metavar="SECONDS", help="time in seconds (ticks = seconds x the set's ticks per second)")
    p.add_argument("--loop", default="book", choices=["book", "repeat", "pingpong", "clamp"],
                   help="how times past the end map into the set (default: book = wrap with period length+1)")
    p.add_argument("--json", action="store_true", help="print the combined frame matrices as JSON")
    p.add_argument("--vertices", type=Path, metavar="OUT.npy", help="save all meshes' posed positions as an (N, 3) .npy array")
    p.add_argument("--force", action="store_true", help="overwrite an existing --vertices file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from .. import load
    from ..anim import SceneAnimator

    t = args.tick if args.tick is not None else args.time
    if not math.isfinite(t):
        raise InputError(f"bad time {t}", expected="a finite number")
    if args.vertices is not None and args.vertices.suffix.lower() != ".npy":
        raise InputError("--vertices must name a .npy file", path=args.vertices)
    if args.vertices is not None:
        check_writable(args.vertices, force=args.force)
    scene = load(args.file)
    anim = SceneAnimator(scene, dtype=np.float64, warn=False)
    morph_set = _morph_set(scene, args.set_name)  # morph sets (kinema.morph) play beside skeletal ones
    if morph_set is not None and (args.set_name is None and not anim.clips or args.set_name is not None and not _has_clip(anim, args.set_name)):
        return _morph_pose(args, scene, morph_set, t)
    if args.set_name is not None or anim.clips:
        try:
            clip = anim.clip(args.set_name)
        except KeyError:
            names = ", ".join([repr(n) for n in anim.set_names] + [repr(m.name) for m in scene.morph_sets]) or "none"
            raise InputError(f"no animation set {args.set_name!r}", path=args.file, expected=f"one of {names}") from None
        ticks = t if args.tick is not None else t * clip.ticks_per_second
        pose = anim.evaluate_ticks(ticks, args.set_name, loop=args.loop)
        label = f"set {clip.name!r} at tick {float(pose.ticks[clip.name]):g}"
    else:
        pose = anim.rest_pose()
        label = "rest pose (the file has no animation sets)"
    if args.vertices is not None:
        if morph_set is not None:  # morph first, then skin
            from ..render.player import ScenePlayer

            ticks = float(pose.ticks[clip.name]) if pose.ticks else None
            verts = ScenePlayer(scene).posed_vertices(t, args.set_name, ticks=ticks, loop=args.loop)
        else:
            verts = anim.posed_vertices(pose)
        with atomic_output(args.vertices, force=args.force) as tmp, open(tmp, "wb") as fh:
            np.save(fh, verts.astype(np.float64))
    if args.json:
        frames: dict[str, list[float]] = {}
        for i, name in enumerate(anim.skeleton.names):
            if name and name not in frames:
                frames[name] = [float(x) for x in pose.model[i].reshape(-1)]
        json.dump({"frames": frames}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"{args.file.name}: {label}, {len(anim.skeleton)} frames")
    for i, name in enumerate(anim.skeleton.names):
        o = pose.model[i, 3, :3]
        print(f"  {name or '(unnamed)':32s} {o[0]:12.5g} {o[1]:12.5g} {o[2]:12.5g}")
    if args.vertices is not None:
        print(f"posed vertices written to {args.vertices}")
    return 0


def _has_clip(anim, name: str) -> bool:  # type: ignore[no-untyped-def]
    return any((n or "").lower() == name.lower() for n in anim.set_names)


def _morph_set(scene, name: str | None):  # type: ignore[no-untyped-def]
    from ..morph import find_set

    return find_set(scene.morph_sets, name)


def _morph_pose(args: argparse.Namespace, scene, ms, t: float) -> int:  # type: ignore[no-untyped-def]
    """A morph set alone (no skeletal set of that name): the key segment, and the morphed vertices."""
    import numpy as np

    from ..morph import segment
    from ..render.player import ScenePlayer

    ticks = t if args.tick is not None else t * ms.ticks_per_second
    k1, k2, s = segment(ms, ticks, args.loop)
    label = f"morph set {ms.name!r} at tick {ticks:g}: {ms.key_names[int(k1)]!r} -> {ms.key_names[int(k2)]!r}, s = {float(s):.6g}"
    if args.vertices is not None:
        verts = ScenePlayer(scene).posed_vertices(0.0, ms.name, ticks=ticks, loop=args.loop)
        with atomic_output(args.vertices, force=args.force) as tmp, open(tmp, "wb") as fh:
            np.save(fh, verts.astype(np.float64))
    if args.json:
        json.dump({"frames": {}, "morph": {"set": ms.name, "tick": float(ticks), "source": ms.key_names[int(k1)],
                                           "target": ms.key_names[int(k2)], "scalar": float(s)}}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"{args.file.name}: {label}")
    if args.vertices is not None:
        print(f"posed vertices written to {args.vertices}")
    return 0
