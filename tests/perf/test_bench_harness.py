"""The benchmark harness finds the book data like the demos do, and says why a benchmark cannot run."""

import os
import subprocess
import sys
from pathlib import Path

from bench.common import Unavailable, book_file, corpus_file

REPO = Path(__file__).resolve().parents[2]


def _env(**kw: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("KINEMA_BOOK_DATA", "KINEMA_SHARED")}
    env["PYTHONPATH"] = str(REPO / "src") + os.pathsep + str(REPO)
    env.update(kw)
    return env


def test_book_file_prefers_kinema_book_data(tmp_path, monkeypatch):
    cd = tmp_path / "cd"
    (cd / "Chap04" / "Data").mkdir(parents=True)
    (cd / "Chap04" / "Data" / "tiny.x").write_text("xof 0303txt 0032\n")
    monkeypatch.setenv("KINEMA_BOOK_DATA", str(cd))
    monkeypatch.setenv("KINEMA_SHARED", str(tmp_path / "nowhere"))
    assert book_file(4, "tiny.x") == cd / "Chap04" / "Data" / "tiny.x"


def test_book_file_falls_back_to_shared(tmp_path, monkeypatch):
    data = tmp_path / "shared" / "book" / "cd" / "Chap06" / "Data"
    data.mkdir(parents=True)
    (data / "tiny.x").write_text("x")
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    monkeypatch.setenv("KINEMA_SHARED", str(tmp_path / "shared"))
    assert book_file(6, "tiny.x") == data / "tiny.x"
    try:
        book_file(4, "tiny.x")
    except Unavailable as e:
        assert "Chap04/Data/tiny.x" in str(e) and "KINEMA_BOOK_DATA" in str(e)
    else:
        raise AssertionError("a missing book file must raise Unavailable")
    try:
        corpus_file("x", "nothing.x")
    except Unavailable as e:
        assert "nothing.x" in str(e)
    else:
        raise AssertionError("a missing corpus file must raise Unavailable")


def test_every_benchmark_without_data_says_why_on_its_own_line(tmp_path):
    env = _env(KINEMA_SHARED=str(tmp_path / "nowhere"))
    r = subprocess.run([sys.executable, "-m", "bench", "--only", "xload", "characters", "render"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    for name in ("characters", "render", "xload_tiny_txt", "xload_fromtruespace_bin", "xload_wall_with_pillars_bzip"):
        hit = [ln for ln in lines if ln.startswith(f"{name}: not run (")]
        assert len(hit) == 1, r.stdout
        assert "needs" in hit[0]
    assert "FAILED" not in r.stdout
