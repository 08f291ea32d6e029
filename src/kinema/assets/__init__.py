"""Built-in assets generated in code: a skinned character, a ground plane, a textured crate.

``stage()`` puts all three in one scene (the default demo's content).
"""

from __future__ import annotations

from ..scene import Scene
from .character import BONES, TICKS_PER_SECOND, character
from .props import checker_image, crate, crate_image, ground

__all__ = ["character", "ground", "crate", "stage", "checker_image", "crate_image", "BONES", "TICKS_PER_SECOND"]


def stage() -> Scene:
    """Character, ground and crate merged into one scene (three root frames)."""
    s = Scene.merged([character(), ground(), crate()])
    s.name = "builtin-stage"
    return s
