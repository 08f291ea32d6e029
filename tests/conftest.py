"""Shared test fixtures: where ../shared lives, and skips when it is absent."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("KINEMA_SHARED", REPO.parent / "shared"))
BOOK_CD = SHARED / "book" / "cd"
CORPUS = SHARED / "corpus"

# Demos look for the book's CD data here during tests (spec: default only in tests).
if BOOK_CD.is_dir():
    os.environ.setdefault("KINEMA_BOOK_DATA", str(BOOK_CD))


def shared_path(*parts: str) -> Path:
    """A path under ../shared, or skip the test with the reason."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"needs ../shared data ({p} is absent; users without the book data skip this)")
    return p


def need_assimp() -> str:
    exe = shutil.which("assimp")
    if exe is None:
        pytest.skip("needs the assimp CLI (apt-get install assimp-utils)")
    return exe


@pytest.fixture
def shared():
    return shared_path
