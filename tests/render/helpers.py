"""Helpers shared by the renderer tests."""

from __future__ import annotations

import pytest


def anim_or_skip():
    try:
        from kinema.anim import SceneAnimator
    except ImportError as e:
        pytest.skip(f"needs kinema.anim (issue 4): {e}")
    return SceneAnimator


def tiny_or_skip(chapter: int = 4):
    """The CD's tiny.x loaded by kinema, or a skip (data absent, or the .X reader not there yet)."""
    from conftest import shared_path  # tests/conftest.py

    import kinema
    from kinema.errors import InputError

    path = shared_path("book", "cd", f"Chap{chapter:02d}", "Data", "tiny.x")
    try:
        return kinema.load(path)
    except InputError as e:
        if "not supported yet" in str(e):
            pytest.skip(f"needs the .X reader (issue 3): {e}")
        raise
