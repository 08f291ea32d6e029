"""Outputs are never left half-written (issue #10): a render killed mid-way (SIGINT, SIGKILL)
leaves no file under the asked name and an old one intact; Ctrl-C exits 130 with one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from kinema.cli import main

pytestmark = pytest.mark.gl

REPO = Path(__file__).resolve().parents[2]
OLD = b"an old file the user keeps"


def _start_render(out: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "kinema", "render", "builtin:character", "-o", str(out), "--duration", "120",
           "--size", "160x120", *extra]
    # Ctrl-C reaches the child as a terminal would send it, even where this run was started in the
    # background (a non-interactive shell's `cmd &` makes SIGINT ignored, and children inherit that).
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=out.parent,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_frames(proc: subprocess.Popen, folder: Path, timeout: float = 120.0) -> Path:
    """The temporary file once it holds encoded frames (the render is then mid-way)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        parts = [p for p in folder.iterdir() if ".part" in p.name]
        if parts and parts[0].stat().st_size > 1000:
            return parts[0]
        if proc.poll() is not None:
            raise AssertionError(f"the render ended early: rc {proc.returncode}, {proc.stderr.read().decode()}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("the render wrote no frames in time")


def _render_mid_way(tmp_path: Path, old: bool) -> tuple[Path, subprocess.Popen, Path]:
    """``(out, process, temporary)``: a render of out.mp4 (over an old file with --force when
    ``old``), caught once its temporary file holds frames."""
    out = tmp_path / "out.mp4"
    if old:
        out.write_bytes(OLD)
    proc = _start_render(out, *(["--force"] if old else []))
    return out, proc, _wait_for_frames(proc, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("old", [False, True], ids=["new", "over-an-old-file"])
def test_ctrl_c_removes_the_temporary_and_exits_130_with_one_line(tmp_path, old):
    out, proc, part = _render_mid_way(tmp_path, old)
    assert part.name.startswith(".out.") and part.suffix == ".mp4"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    lines = [ln for ln in err.decode().splitlines() if ln.strip()]
    assert proc.returncode == 130, err
    assert lines[-1] == "kinema render: interrupted" and "Traceback" not in err.decode()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["out.mp4"] if old else [])
    if old:
        assert out.read_bytes() == OLD


@pytest.mark.slow
@pytest.mark.parametrize("old", [False, True], ids=["new", "over-an-old-file"])
def test_sigkill_leaves_nothing_under_the_asked_name(tmp_path, old):
    out, proc, part = _render_mid_way(tmp_path, old)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    if old:
        assert out.read_bytes() == OLD
    else:
        assert not out.exists()
    assert part.exists()  # only the hidden temporary is left; the next run is not refused:
    assert main(["render", "builtin:character", "-o", str(tmp_path / "out.mp4"), "--duration", "0.2", "--size", "64x48",
                 *(["--force"] if old else [])]) == 0
    import av

    with av.open(str(out)) as f:
        assert sum(1 for _ in f.decode(video=0)) == 6


def test_force_replaces_an_old_file_only_when_the_new_one_is_complete(tmp_path, monkeypatch):
    """While a --force render runs, the old file is still there, whole; it is replaced at the end."""
    import kinema.render.offscreen as offscreen

    out = tmp_path / "pic.png"
    out.write_bytes(OLD)
    seen: list[bytes] = []
    real = offscreen.write_image

    def spy(path, image):
        seen.append(out.read_bytes())  # what the user sees while the new file is written
        return real(path, image)

    monkeypatch.setattr(offscreen, "write_image", spy)
    assert main(["render", "builtin:crate", "-o", str(out), "--size", "64x48", "--force"]) == 0
    assert seen == [OLD]
    from PIL import Image

    assert Image.open(out).size == (64, 48)
    assert [p.name for p in tmp_path.iterdir()] == ["pic.png"]


def test_an_interrupted_sheet_convert_or_pose_leaves_no_file(tmp_path, monkeypatch, capsys):
    """Every other output: a failure while writing leaves neither the asked name nor a temporary."""
    import kinema.render.offscreen as offscreen
    import kinema.scene.to_x as to_x

    def half_then_interrupt(path, *a, **k):  # a file name or an open file
        if hasattr(path, "write"):
            path.write(b"half")
        else:
            Path(path).write_bytes(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(offscreen, "write_image", half_then_interrupt)
    assert main(["render", "builtin:character", "-o", str(tmp_path / "s.png"), "--sheet", "--sheet-count", "2",
                 "--size", "64x48"]) == 130
    monkeypatch.undo()
    src = _a_model(tmp_path)

    def save_half_then_interrupt(scene, path, *a, **k):
        half_then_interrupt(path)

    monkeypatch.setattr(to_x, "save_x", save_half_then_interrupt)
    assert main(["convert", str(src), str(tmp_path / "c.x")]) == 130
    monkeypatch.setattr(np, "save", half_then_interrupt)
    assert main(["pose", str(src), "--time", "0", "--vertices", str(tmp_path / "v.npy")]) == 130
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.x"]
    err = capsys.readouterr().err
    assert err.count("interrupted") == 3


def _a_model(tmp_path: Path) -> Path:
    """A small animated .X file written by kinema from the built-in character."""
    from kinema.assets import character
    from kinema.scene.to_x import save_x

    p = tmp_path / "m.x"
    save_x(character(), p)
    return p
