"""kinema: real-time character animation in Python.

The complete animation system of *Advanced Animation with DirectX* (J. Adams, 2003) -- .X files,
skeletal and key-framed animation, blending, rag dolls, morphing, facial animation, particles,
cloth, animated textures -- on NumPy arrays, headless or in a window.

>>> import kinema
>>> scene = kinema.load("tiny.x")          # doctest: +SKIP
>>> scene = kinema.assets.character()      # the built-in skinned character
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from . import _jitcache

_jitcache.guard()  # before any kernel loads from numba's cache (see kinema._jitcache)

from . import conventions, errors, math, timing  # noqa: E402
from .errors import InputError, KinemaError, XFileError
from .scene.loading import load

if TYPE_CHECKING:  # pragma: no cover
    from . import assets, scene

__all__ = ["__version__", "load", "InputError", "KinemaError", "XFileError", "conventions", "errors", "math", "timing"]


def __getattr__(name: str) -> Any:
    import importlib

    if name in {"assets", "scene", "anim", "io", "physics", "paths", "demos", "render"}:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'kinema' has no attribute {name!r}")
