"""The CI skip allow-list and the markers of tests/conftest.py (issue #10), run on a probe module."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROBE = '''
import pytest
from tests.conftest import shared_path

def test_not_allowed():
    pytest.skip("needs the assimp CLI")

def test_allowed():
    pytest.skip("no device GPU on this machine")

def test_passes():
    pass

def test_reads_shared():
    shared_path("book")
'''


def _run(tmp_name: str, ci: bool, *extra: str) -> subprocess.CompletedProcess:
    folder = REPO / "tests" / tmp_name
    folder.mkdir()
    try:
        (folder / "test_probe.py").write_text(PROBE)
        env = {k: v for k, v in os.environ.items() if k != "CI"}
        if ci:
            env["CI"] = "true"
        env["PYTHONPATH"] = str(REPO / "src")
        return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(folder), *extra],
                              cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    finally:
        shutil.rmtree(folder)


def test_under_ci_a_skip_off_the_allow_list_fails_and_one_on_it_stays_a_skip():
    r = _run(f"_probe_ci_{os.getpid()}", True)
    assert "_ test_not_allowed _" in r.stdout and "not on the allow-list" in r.stdout, r.stdout
    assert "SKIPPED [1]" in r.stdout and "no device GPU on this machine" in r.stdout  # still a skip
    assert "1 failed, 2 passed, 1 skipped" in r.stdout  # (../shared is present here)
    assert r.returncode == 1


def test_outside_ci_skips_stay_skips():
    r = _run(f"_probe_local_{os.getpid()}", False)
    assert "failed" not in r.stdout and "2 skipped" in r.stdout and r.returncode == 0, r.stdout


def test_the_shared_marker_selects_tests_that_read_shared():
    r = _run(f"_probe_marks_{os.getpid()}", False, "-m", "shared", "--collect-only")
    assert "test_reads_shared" in r.stdout and "test_passes" not in r.stdout, r.stdout
