"""Quake 2 ``.md2`` files as kinema scenes: frames become morph targets, frame names animation sets.

Mapping (the book's MeshConv, spec ch04-06 §3.4, with its choices made explicit):

* axes: Quake ``(x, y, z)`` → .X ``(-y, z, x)`` (right-handed Z-up to left-handed Y-up);
  triangles keep their corner order; ``u = s / skin width``, ``v = t / skin height``;
* vertices: one per distinct (vertex, texture coordinate) pair, in first-use order
  (``weld=False``: MeshConv's three unshared vertices per triangle); every frame uses the same
  order, so frames stay aligned with the base;
* frame 0 is the base mesh; frame ``f > 0`` is morph target ``f - 1`` named after the frame;
  normals are each frame's smooth (area-weighted) vertex normals, computed from its triangles;
* animation sets: consecutive frames whose names agree once trailing digits are stripped
  (``stand01..stand40`` → ``stand``, ``death101..death308`` → ``death``); frame ``k`` of a set
  sits at ``k / fps`` seconds (``fps=10``, Quake 2's rate; MeshConv's 200 ms is ``fps=5``) and
  a last key at ``N / fps`` repeats the set's first frame so the loop closes (MeshConv);
* one white material with the skin as texture: the header's first skin name, else an image next
  to the file named like it (``gun.md2`` → ``gun.jpg``, ``faerie.md2`` → ``faerie2.bmp``), or
  ``texture=``.
"""

from __future__ import annotations

import re
from os import PathLike
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.md2 import MD2File, read_md2
from .mesh import Material, Mesh, vertex_normals
from .morph import BASE, MorphAnimationSet, with_targets
from .scene import Scene

__all__ = ["load_md2", "scene_from_md2", "md2_axes", "group_frames"]

_DIGITS = re.compile(r"\d+$")
_IMAGES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".pcx")


def md2_axes(p: np.ndarray) -> np.ndarray:
    """Quake ``(x, y, z)`` → .X ``(-y, z, x)`` (last axis)."""
    p = np.asarray(p)
    return np.stack([-p[..., 1], p[..., 2], p[..., 0]], axis=-1)


def group_frames(names: list[str]) -> list[tuple[str, list[int]]]:
    """``[(set name, frame indices)]``: runs of frames equal without trailing digits (unique names)."""
    groups: list[tuple[str, list[int]]] = []
    for i, n in enumerate(names):
        key = _DIGITS.sub("", n) or n or "frames"
        if groups and groups[-1][0] == key and groups[-1][1][-1] == i - 1:
            groups[-1][1].append(i)
        else:
            groups.append((key, [i]))
    seen: dict[str, int] = {}
    out = []
    for key, idx in groups:
        k = seen.get(key, 0)
        seen[key] = k + 1
        out.append((key if k == 0 else f"{key}_{k + 1}", idx))
    return out


def _find_skin(path: Path | None, skins: list[str]) -> tuple[str | None, Path | None]:
    if path is None:
        return (skins[0] if skins else None), None
    folder = path.parent
    try:
        listing = {e.lower(): e for e in (p.name for p in folder.iterdir())}
    except OSError:
        listing = {}
    for s in skins:
        rel = Path(s.replace("\\", "/"))
        for cand in (folder / rel, folder / rel.name):
            if cand.is_file():
                return cand.name, cand
        real = listing.get(rel.name.lower())
        if real:
            return real, folder / real
        for ext in _IMAGES:  # e.g. skin.pcx shipped as skin.png
            real = listing.get((rel.stem + ext).lower())
            if real:
                return real, folder / real
    stem = path.stem.lower()
    for low, real in sorted(listing.items()):
        if low.startswith(stem) and low.endswith(_IMAGES):
            return real, folder / real
    return (Path(skins[0].replace("\\", "/")).name if skins else None), None


def _unique_names(names: list[str]) -> list[str]:
    seen: set[str] = set()
    out = []
    for i, n in enumerate(names):
        m = n or f"NoName{i:02d}"
        while m in seen:
            m += "_"
        seen.add(m)
        out.append(m)
    return out


def scene_from_md2(md2: MD2File, path: Path | None = None, *, weld: bool = True, fps: float = 10.0,
                   texture: str | PathLike[str] | None = None) -> Scene:
    """The scene of a decoded .md2 file (see the module docstring)."""
    if fps <= 0:
        raise InputError(f"bad MD2 frame rate {fps}", expected="frames per second > 0")
    tv, ts = md2.tri_vertices, md2.tri_st
    if weld:
        key = tv.reshape(-1).astype(np.int64) * (len(md2.st) + 1) + ts.reshape(-1)
        _, first, inv = np.unique(key, return_index=True, return_inverse=True)
        order = np.argsort(first, kind="stable")  # first-use order
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        corners = rank[inv.reshape(-1)]
        src_v = tv.reshape(-1)[first[order]]
        src_st = ts.reshape(-1)[first[order]]
    else:
        corners = np.arange(tv.size)
        src_v, src_st = tv.reshape(-1), ts.reshape(-1)
    faces = corners.reshape(-1, 3).astype(np.int32)
    uv = md2.st[src_st].astype(np.float64) / np.array([max(md2.skin_width, 1), max(md2.skin_height, 1)], np.float64)
    names = _unique_names(md2.frame_names)
    if texture is not None:
        tex_name, tex_path = Path(texture).name, Path(texture)
    else:
        tex_name, tex_path = _find_skin(path, md2.skins)
    material = Material(name="md2_skin", texture=tex_name, texture_path=tex_path)
    pos_all = md2_axes(md2.positions.astype(np.float64))[:, src_v]  # (F, V, 3) in .X axes
    sizes = np.full(len(faces), 3, np.int32)

    def frame_mesh(f: int) -> Mesh:
        p = pos_all[f]
        n = vertex_normals(p, faces)
        return Mesh(names[f], p, sizes, faces.reshape(-1), None, [material], None, n, None, uv.copy())

    base = frame_mesh(0)
    if md2.n_frames > 1:
        base = with_targets(base, [frame_mesh(f) for f in range(1, md2.n_frames)], context=f"MD2 {path.name if path else ''}".strip())
    sets = []
    for name, idx in group_frames(md2.frame_names):
        frames = idx + [idx[0]]
        times = np.arange(len(frames), dtype=np.float64) * (1000.0 / fps)
        targets = np.array([BASE if f == 0 else f - 1 for f in frames], np.int32)
        sets.append(MorphAnimationSet(name, 0, times, targets, [names[f] for f in frames], loop=True))
    return Scene(meshes=[base], source=path, format="md2", name=path.stem if path else "", morph_sets=sets)


def load_md2(path: str | PathLike[str], *, weld: bool = True, fps: float = 10.0, texture: str | PathLike[str] | None = None) -> Scene:
    """Load an .md2 file as a scene (``kinema.load`` calls this for files starting ``IDP2``)."""
    p = Path(path)
    return scene_from_md2(read_md2(p), p, weld=weld, fps=fps, texture=texture)
