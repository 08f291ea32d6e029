"""``--texture NAME=VIDEO.mp4`` / ``--texture NAME=scroll:0,-2+rotate:30``: a material's texture
replaced by a video, or animated by a texture matrix, for ``kinema render`` and ``kinema view``.

``NAME`` matches a material by its name or by its texture file's name (with or without the
extension), case-insensitively; ``*`` matches every textured material. A video becomes the
material's texture file (the renderer's :mod:`~kinema.render.animtex` plays it at the frame's
time); an animation spec (:func:`kinema.math.texmat.parse_animation`) sets the drawables' texture
matrices each moment.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable

from ..errors import InputError
from ..math.texmat import TextureAnimation, parse_animation
from ..scene import Material, Scene, Snapshot
from .videodecode import VideoDecoder, is_video_file

__all__ = ["TextureOverrides"]


def _matches(name: str, mat: Material) -> bool:
    n = name.lower()
    if n == "*":
        return bool(mat.texture or mat.texture_path or mat.image is not None)
    names = {mat.name.lower()} if mat.name else set()
    for t in (mat.texture, str(mat.texture_path) if mat.texture_path else None):
        if t:
            base = Path(t.replace("\\", "/")).name.lower()
            names |= {base, Path(base).stem}
    return n in names


@dataclass
class TextureOverrides:
    videos: dict[str, Path] = field(default_factory=dict)
    animations: dict[str, TextureAnimation] = field(default_factory=dict)

    @classmethod
    def parse(cls, items: Iterable[str] | None) -> "TextureOverrides":
        out = cls()
        for item in items or ():
            name, sep, value = item.partition("=")
            name, value = name.strip(), value.strip()
            if not sep or not name or not value:
                raise InputError(f"bad --texture {item!r}", expected="NAME=VIDEO.mp4 or NAME=scroll:DU,DV (rotate:DEG, scale:S)")
            if is_video_file(value) or Path(value).suffix and not value.split("+")[0].partition(":")[1]:
                p = Path(value)
                if not is_video_file(p):
                    raise InputError(f"--texture {name}: {value!r} is not a video file name", path=p,
                                     expected="a video (.mp4, .avi, .mkv, .mov, .webm ...) or an animation such as scroll:0,-2")
                VideoDecoder(p).close()  # a missing or unreadable video is a clear error now, not a black texture
                out.videos[name] = p
            else:
                out.animations[name] = parse_animation(value)
        return out

    def __bool__(self) -> bool:
        return bool(self.videos or self.animations)

    def apply(self, scene: Scene) -> None:
        """Point matching materials at their videos; an InputError when a NAME matches nothing."""
        mats = [m for mesh in scene.meshes for m in mesh.material_list()]
        for name in list(self.videos) + list(self.animations):
            if not any(_matches(name, m) for m in mats):
                known = sorted({m.name for m in mats if m.name} | {Path(str(m.texture)).name for m in mats if m.texture})
                raise InputError(f"--texture {name}: no material or texture of that name",
                                 expected="one of " + (", ".join(known) or "(the model has no materials)"))
        for mesh in scene.meshes:
            if mesh.materials:
                mesh.materials = [self._video_material(m) for m in mesh.materials]

    def _video_material(self, m: Material) -> Material:
        for name, path in self.videos.items():
            if _matches(name, m):
                return replace(m, texture=path.name, texture_path=path.resolve(), image=None)
        return m

    def wrap(self, snapshot_at: Callable[[float], Snapshot]) -> Callable[[float], Snapshot]:
        """``snapshot_at`` with the texture matrices of the animated materials set for each moment."""
        if not self.animations:
            return snapshot_at

        def snap(t: float) -> Snapshot:
            s = snapshot_at(t)
            for d in s.drawables:
                mats = d.mesh.material_list()
                for mi, m in enumerate(mats):
                    for name, anim in self.animations.items():
                        if _matches(name, m):
                            d.texture_matrices = dict(d.texture_matrices or {})
                            d.texture_matrices[mi] = anim.matrix(t)
            return s

        return snap
