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


# -- markers and the CI skip allow-list (issue #10) -----------------------------------------------
#
# Markers (registered in pyproject.toml) are applied here, where they work (a ``pytestmark`` in a
# conftest.py does nothing): ``gl`` for every test under tests/render/ and every test that makes a
# Renderer or a GL context; ``window`` for the Xvfb window tests; ``shared`` for tests that read
# ../shared (they call ``shared_path``/``shared``/``BOOK_CD``/``CORPUS``); ``assimp`` for tests that
# run the assimp CLI (``need_assimp``). Select with ``-m``, e.g. ``-m "not shared and not gl"``.

import inspect
import re as _re

_USES = {
    "shared": _re.compile(r"\bshared_path\(|\bshared\(|\bBOOK_CD\b|\bCORPUS\b|\btiny_or_skip\(|\bwine\(|\b_compare\("),
    "assimp": _re.compile(r"\bneed_assimp\(|\b_compare\("),
    "gl": _re.compile(r"\bRenderer\(|\bheadless_context\(|\bmake_renderer\b|\bgl_context\b|\brender_image\("),
}


def _source(obj) -> str:
    try:
        return inspect.getsource(obj)
    except (OSError, TypeError):
        return ""


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = Path(str(item.fspath)).resolve()
        rel = path.relative_to(REPO).as_posix() if path.is_relative_to(REPO) else path.name
        src = _source(getattr(item, "function", None))
        have = {m.name for m in item.iter_markers()}
        if rel.startswith("tests/render/") and "gl" not in have:
            item.add_marker(pytest.mark.gl)
        if rel == "tests/render/test_window.py" and "window" not in have:
            item.add_marker(pytest.mark.window)
        for name, pattern in _USES.items():
            if name not in have and pattern.search(src):
                item.add_marker(getattr(pytest.mark, name))


#: Under ``CI=true`` (``.ci/run`` installs every tool the tests use) a skip is allowed only when its
#: reason matches one of these patterns; any other skip fails the run. Each entry says why.
CI_SKIP_ALLOWED: list[tuple[str, str]] = [
    (r"no device GPU", "CUDA/Warp device tests: the CI machine has no GPU (llvmpipe only)"),
    (r"no audio output device", "sound playback: a CI machine has no sound card"),
]


def _skip_allowed(reason: str) -> bool:
    return any(_re.search(pattern, reason) for pattern, _ in CI_SKIP_ALLOWED)


def _skip_reason(report) -> str:
    lr = report.longrepr
    if isinstance(lr, tuple) and len(lr) == 3:
        return str(lr[2])
    return str(lr)


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped and not hasattr(report, "wasxfail"):
        reason = _skip_reason(report)
        if not _skip_allowed(reason):
            report.outcome = "failed"
            report.longrepr = f"skipped under CI=true for a reason not on the allow-list (tests/conftest.py CI_SKIP_ALLOWED): {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped:
        reason = _skip_reason(report)
        if not _skip_allowed(reason):
            report.outcome = "failed"
            report.longrepr = f"module skipped under CI=true for a reason not on the allow-list (tests/conftest.py CI_SKIP_ALLOWED): {reason}"
