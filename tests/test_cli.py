"""CLI error style: one line on stderr, exit 2 for bad input, never a traceback."""

import subprocess
import sys

import pytest

from kinema.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "kinema", *args], capture_output=True, text=True, timeout=300)


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("kinema ")
    r = run("--help")
    assert r.returncode == 0 and "demo" in r.stdout


@pytest.mark.parametrize("args", [["nosuchcommand"], ["demo", "nosuchdemo"], ["demo", "--size", "big"], ["demo", "--fps", "-1"]])
def test_bad_input_is_one_line_exit_2(args):
    r = run(*args)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr and "error" in r.stderr


def test_demo_list_in_process(capsys):
    assert main(["demo", "--list"]) == 0
