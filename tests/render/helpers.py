"""Helpers shared by the renderer tests (kinema's own modules import or the test fails)."""

from __future__ import annotations


def anim_or_skip():
    """``kinema.anim.SceneAnimator`` (the name is kept for the tests that call it: it never skips)."""
    from kinema.anim import SceneAnimator

    return SceneAnimator


def tiny_or_skip(chapter: int = 4):
    """The CD's tiny.x loaded by kinema; skips (outside CI) only when ../shared is absent."""
    from conftest import shared_path  # tests/conftest.py

    import kinema

    return kinema.load(shared_path("book", "cd", f"Chap{chapter:02d}", "Data", "tiny.x"))
