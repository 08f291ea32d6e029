"""Files a model names (textures, buffers) are read only from inside folders the user allowed.

Conversions run on files from anywhere and what they embed or copy leaves the machine, so a name
inside a model -- ``TextureFilename``, an MD2 skin path, a glTF image URI -- is followed only when
the file it reaches (after ``..`` and symbolic links are resolved) lies inside one of the *roots*:
the input model's folder (``convert``), the folder ``batch`` searched, and every ``--texture-dir``.
Anything else is refused with a warning naming the flag; nothing outside is opened.
"""

from __future__ import annotations

import os
from os import PathLike
from pathlib import Path

__all__ = ["inside_roots", "refusal", "find_texture"]


def inside_roots(path: str | PathLike[str], roots: list[Path]) -> Path | None:
    """``path`` resolved (symbolic links and ``..`` followed) if it lies inside one of ``roots``, else ``None``."""
    real = Path(os.path.realpath(path))
    for r in roots:
        if real.is_relative_to(Path(os.path.realpath(r))):
            return real
    return None


def refusal(name: str, what: str = "texture") -> str:
    """The warning for a ``name`` that reaches outside the allowed folders."""
    return (f"{what} {name!r} lies outside the input folder and was not read "
            f"(name its folder with --texture-dir to allow it)")


def _is_absolute(name: str) -> bool:
    return name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":")


def find_texture(name: str, found: Path | None, roots: list[Path]) -> tuple[Path | None, str | None]:
    """Where texture ``name`` may be read from: ``(path, None)``, or ``(None, warning)``.

    ``found`` is where the model's loader resolved it (``None`` if it did not). When it lies
    inside ``roots`` it is used; otherwise the name (absolute, or relative to each root, then its
    base name in each root -- ``--texture-dir`` works as a search path) is looked for inside the
    roots. A name that reaches outside them, by ``..``, an absolute path or a symbolic link, is
    refused with a warning naming ``--texture-dir``; nothing outside is opened.
    """
    if found is not None:
        real = inside_roots(found, roots)
        if real is not None:
            return real, None
    norm = name.replace("\\", "/")
    rel = Path(norm)
    candidates: list[Path] = []
    if _is_absolute(name):
        if not (len(norm) > 1 and norm[1] == ":"):
            candidates.append(rel)
    else:
        candidates += [r / rel for r in roots]
    candidates += [r / rel.name for r in roots]
    escaped = found is not None or _is_absolute(name) or ".." in rel.parts
    for c in candidates:
        real = inside_roots(c, roots)
        if real is not None and real.is_file():
            return real, None
        if c.exists():
            escaped = True
    if escaped:
        return None, refusal(name)
    return None, f"texture {name!r} not found"
