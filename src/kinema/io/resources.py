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

__all__ = ["inside_roots", "refusal"]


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
