"""``kinema info FILE [--json]``: what a model file holds -- the book's ParseFrame and ParseMesh demos.

Text output: the frame tree indented by depth (unnamed frames shown as ``No Name``, as the
book's frame loader names them), one line per mesh (standard or skinned, vertices, faces,
triangles, materials, bones), the animation sets and the templates the file declares.
``--json`` prints one JSON object::

    {"format": "txt|bin|tzip|bzip", "float_size": 32|64,
     "frames": [{"name": str, "parent": int}],                      # depth-first, -1 for roots
     "meshes": [{"name": str, "frame": int|null, "vertices": int, "faces": int, "triangles": int,
                 "materials": int, "bones": [str], "normals": bool, "uvs": bool, "morph_targets": int}],
     "animation_sets": [{"name": str, "ticks_per_second": float|null,
                         "animations": [{"frame": str, "keys": {"rotation": int, "scale": int,
                                                                 "position": int, "matrix": int}}]},
                        # then the morph sets (book ch. 9): no animations, their keys and mesh
                        {"name": str, "ticks_per_second": float, "animations": [],
                         "morph_keys": int, "morph_mesh": str}],
     "templates": [str], "warnings": [str]}

``vertices``/``faces`` count what the file stores, ``triangles`` what triangulation gives.
Unnamed frames, sets and animation targets are ``""``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="show the frames, meshes and animations of a model file", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", type=Path, help="an .X file (text, binary or compressed) or any format kinema.load reads")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--templates", type=Path, action="append", default=[], metavar="FILE.x",
                   help="register the templates of an .X file first (like RegisterTemplates; repeatable)")
    p.set_defaults(func=run)


def describe(scene: Any) -> dict[str, Any]:
    """The ``--json`` object for a loaded scene."""
    f = scene.frames
    frames = [{"name": n, "parent": int(p)} for n, p in zip(f.names, f.parents.tolist())]
    meshes = []
    for m in scene.meshes:
        meshes.append({
            "name": m.name or "",
            "frame": None if m.frame is None else int(m.frame),
            "vertices": int(m.n_vertices),
            "faces": int(m.n_faces),
            "triangles": int(m.n_triangles),
            "materials": len(m.materials),
            "bones": list(m.skin.bone_names) if m.skin is not None else [],
            "normals": m.normals is not None,
            "uvs": m.uvs is not None,
            "morph_targets": int(m.n_morph_targets),
        })
    sets = []
    for s in scene.animation_sets:
        sets.append({
            "name": s.name or "",
            "ticks_per_second": None if s.ticks_per_second is None else float(s.ticks_per_second),
            "animations": [{"frame": a.target or "", "keys": a.key_counts()} for a in s.animations],
        })
    for ms in scene.morph_sets:  # morph sets (kinema.scene.morph)
        sets.append({"name": ms.name, "ticks_per_second": float(ms.ticks_per_second), "animations": [],
                     "morph_keys": int(ms.n_keys), "morph_mesh": scene.meshes[ms.mesh].name})
    return {
        "format": scene.format,
        "float_size": scene.float_size,
        "frames": frames,
        "meshes": meshes,
        "animation_sets": sets,
        "templates": list(scene.templates),
        "warnings": [str(w) for w in scene.extras.get("warnings", [])],
    }


def text(scene: Any, path: Path) -> str:
    lines = []
    fmt = f"{scene.format}, {scene.float_size}-bit floats" if scene.float_size else f"{scene.format}"
    lines.append(f"{path.name}: {fmt}")
    lines.append(f"Frames ({len(scene.frames)}):")
    if len(scene.frames):
        lines += ["  " + ln for ln in scene.frames.tree_text("  ").splitlines()]
    lines.append(f"Meshes ({len(scene.meshes)}):")
    for m in scene.meshes:
        frame = scene.frames.names[m.frame] or "No Name" if m.frame is not None else None
        kind = f"skinned, {m.skin.n_bones} bones" if m.is_skinned else "standard"
        extras = [x for x, on in (("normals", m.normals is not None), ("uvs", m.uvs is not None), ("colours", m.colors is not None)) if on]
        lines.append(
            f"  {m.name or 'No Name'}{' on ' + frame if frame else ''}: {kind}, {m.n_vertices} vertices, {m.n_faces} faces, "
            f"{m.n_triangles} triangles, {len(m.materials)} materials" + (f" ({', '.join(extras)})" if extras else "")
            + (f", {m.n_morph_targets} morph targets" if m.n_morph_targets else "")
        )
    lines.append(f"Animation sets ({len(scene.animation_sets)}):")
    for s in scene.animation_sets:
        tps = f"{s.ticks_per_second:g} ticks/s" if s.ticks_per_second else "ticks/s not given"
        lines.append(f"  {s.name or 'No Name'}: {len(s.animations)} animations, length {s.length:g} ticks, {tps}")
        for a in s.animations:
            counts = ", ".join(f"{k} {v}" for k, v in a.key_counts().items() if v)
            lines.append(f"    {a.target or '(no frame)'}: {counts or 'no keys'}")
    if scene.morph_sets:
        lines.append(f"Morph animation sets ({len(scene.morph_sets)}):")
        for ms in scene.morph_sets:
            lines.append(f"  {ms.name or 'No Name'} on {scene.meshes[ms.mesh].name or 'No Name'}: {ms.n_keys} keys, length {ms.length:g} ticks, {ms.ticks_per_second:g} ticks/s")
    if scene.templates:
        lines.append(f"Templates declared ({len(scene.templates)}): {', '.join(scene.templates)}")
    extras = [k for k in scene.extras if k != "warnings"]
    if extras:
        lines.append("Other data objects: " + ", ".join(f"{k} x{len(scene.extras[k])}" for k in extras))
    for w in scene.extras.get("warnings", []):
        lines.append(f"warning: {w}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import kinema

    path: Path = args.file
    if not path.exists():
        raise InputError("no such file", path=path)
    options = {}
    if args.templates:  # issue #10: the Wine vectors' objects need their template file first
        from ..io.x import TemplateRegistry

        reg = TemplateRegistry.standard()
        for t in args.templates:
            if not t.is_file():
                raise InputError("no such template file", path=t)
            reg.register(t.read_bytes())
        options["templates"] = reg
    scene = kinema.load(path, **options)
    if args.json:
        print(json.dumps(describe(scene), indent=1))
    else:
        print(text(scene, path))
    return 0
