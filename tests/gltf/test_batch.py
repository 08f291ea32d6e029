"""``kinema batch`` on Dask: a LocalCluster of 2 worker processes over the whole corpus gives the
same files as converting one by one, reports every bad file with its position and keeps going,
never overwrites without --force; a dask-scheduler and a worker started here on 127.0.0.1 run a
batch through --scheduler; rendering workers draw contact sheets."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from kinema.cli import main
from kinema.cli.batch import plan
from kinema.cli.convert import convert_file
from tests.conftest import REPO, shared_path

pytestmark = pytest.mark.shared


def _rows(text: str) -> dict[str, tuple[str, str]]:
    """The result table by file: (status, output or error). Columns from the header line."""
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("status"))
    f0, r0 = lines[head].index("file"), lines[head].index("result")
    rows = {}
    for line in lines[head + 1:]:
        status = line[:9].strip()
        if status in ("ok", "warnings", "error", "skipped"):
            rows[line[f0:r0].strip()] = (status, line[r0:].strip())
    return rows


def test_local_cluster_matches_sequential_conversion(tmp_path, capsys):
    corpus = shared_path("corpus")
    pattern = str(corpus / "**" / "*")
    jobs = [j for j in plan([pattern], tmp_path / "seq", ".glb")]
    import psutil

    me = psutil.Process()
    before = {p.pid for p in me.children(recursive=True)}
    # the glob also matches pictures and notes: only models are taken (broken ones too, to be reported)
    rc = main(["batch", "convert", pattern, "--to", "glb", "-o", str(tmp_path / "par"), "--workers", "2"])
    out = capsys.readouterr()
    deadline = time.time() + 30

    def left() -> set[int]:  # workers and nannies; multiprocessing's resource tracker lives as long as this process, by design
        return {p.pid for p in me.children(recursive=True)
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE and "resource_tracker" not in " ".join(p.cmdline())} - before

    while left():
        assert time.time() < deadline, "the local cluster left processes behind"
        time.sleep(0.2)
    rows = _rows(out.out)
    assert rc == 2 and len(rows) == len(jobs) > 80
    assert "batch convert:" in out.err and "100%" in out.err  # the progress bar
    n_ok = 0
    for src, seq_out, root in jobs:
        status, detail = rows[str(src)]
        par_out = tmp_path / "par" / seq_out.relative_to(tmp_path / "seq")
        try:
            convert_file(src, seq_out, root=root)
            sequential = True
        except Exception as e:  # noqa: BLE001
            sequential = str(e)
        if sequential is True:
            assert status in ("ok", "warnings"), (src, detail)
            assert par_out.read_bytes() == seq_out.read_bytes(), src
            n_ok += 1
        else:
            assert status == "error" and not par_out.exists()
            assert detail == sequential  # the same message, with its position
    assert n_ok >= 60
    # bad files carry their position: an offset for binary data, line:column for text
    assert rows[str(corpus / "x" / "assimp" / "invalid" / "empty.x")][1].endswith("found an empty file)")
    assert ":218:4:" in rows[str(corpus / "x" / "assimp" / "models" / "malformed_skinweights_oob.x")][1]
    # again without --force: nothing is overwritten
    some = tmp_path / "par" / "x" / "assimp" / "models" / "test.glb"
    before = (some.stat().st_mtime_ns, some.read_bytes())
    rc = main(["batch", "convert", str(corpus / "x" / "assimp" / "models" / "*.x"), "-o", str(tmp_path / "par" / "x" / "assimp" / "models"), "--workers", "1"])
    rows2 = _rows(capsys.readouterr().out)
    assert rc == 2 and {s for s, _ in rows2.values()} <= {"skipped", "error"} and "skipped" in {s for s, _ in rows2.values()}
    assert (some.stat().st_mtime_ns, some.read_bytes()) == before


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_batch_through_a_scheduler_on_loopback(tmp_path, capsys):
    models = shared_path("corpus", "x", "assimp", "models")
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    common = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], **common)
    worker = None
    try:
        address = f"tcp://127.0.0.1:{port}"
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1", "--nthreads", "1",
                                   "--host", "127.0.0.1", "--no-dashboard", "--name", "kinema-test-worker"], **common)
        from distributed import Client

        deadline = time.time() + 60
        while True:  # wait until the worker has joined
            try:
                with Client(address, timeout="5s") as c:
                    if c.scheduler_info()["workers"]:
                        break
            except OSError:
                pass
            assert time.time() < deadline, "the scheduler or its worker did not start"
            time.sleep(0.5)
        rc = main(["batch", "convert", str(models / "test_cube_*.x"), str(models / "anim_test.x"), "-o", str(tmp_path / "out"),
                   "--scheduler", address, "--to", "gltf"])
        rows = _rows(capsys.readouterr().out)
        assert rc == 0 and len(rows) == 4 and all(s in ("ok", "warnings") for s, _ in rows.values())
        assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
            ["anim_test.gltf", "anim_test.bin", "test_cube_binary.gltf", "test_cube_binary.bin", "test_cube_compressed.gltf",
             "test_cube_compressed.bin", "test_cube_text.gltf", "test_cube_text.bin"])
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
        for p in (worker, sched):
            if p is not None:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.mark.gl
def test_batch_render_sheets(tmp_path, capsys):
    from PIL import Image

    models = shared_path("corpus", "x", "assimp", "models")
    rc = main(["batch", "render", str(models / "anim_test.x"), str(models / "test_cube_text.x"), str(models / "test.x"),
               "-o", str(tmp_path), "--sheet", "--sheet-count", "4", "--size", "64x48", "--workers", "2"])
    out = capsys.readouterr().out
    assert rc == 0, out
    sheet = np.asarray(Image.open(tmp_path / "anim_test.png").convert("RGB"))
    still = np.asarray(Image.open(tmp_path / "test_cube_text.png").convert("RGB"))
    assert sheet.shape[0] > 48 and sheet.shape[1] > 64  # 4 moments tiled, with labels
    assert still.shape == (48, 64, 3)  # no animation: the rest pose
    bg = np.array([0, 0, 64])
    assert (np.abs(still.astype(int) - bg).sum(axis=2) > 30).mean() > 0.02  # the model is drawn
