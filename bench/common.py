"""Shared helpers for benchmarks: timing, results, machine description."""

from __future__ import annotations

import math
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]


class Unavailable(Exception):
    """A benchmark (or one of its cases) cannot run here; the message says why and what it needs."""


def shared_root() -> Path:
    """The shared data folder: ``KINEMA_SHARED``, else ``../shared`` next to the repository (as the tests)."""
    return Path(os.environ.get("KINEMA_SHARED") or REPO.parent / "shared")


def book_file(chapter: int, name: str) -> Path:
    """``ChapNN/Data/<name>`` of the book's CD, found the way the demos find it: ``KINEMA_BOOK_DATA``
    first, then ``<shared>/book/cd``. Raises :class:`Unavailable` naming both places when absent."""
    tried = []
    for root in (os.environ.get("KINEMA_BOOK_DATA"), str(shared_root() / "book" / "cd")):
        if not root:
            continue
        p = Path(root) / f"Chap{chapter:02d}" / "Data" / name
        if p.is_file():
            return p
        tried.append(str(p))
    raise Unavailable(f"needs the book's CD file Chap{chapter:02d}/Data/{name} (set KINEMA_BOOK_DATA to the CD folder; looked at {', '.join(tried)})")


def corpus_file(*parts: str) -> Path:
    """A file of the test corpus under ``<shared>/corpus``; :class:`Unavailable` when absent."""
    p = shared_root().joinpath("corpus", *parts)
    if not p.is_file():
        raise Unavailable(f"needs the corpus file {'/'.join(parts)} (looked at {p}; set KINEMA_SHARED to the shared folder)")
    return p


@dataclass
class Result:
    """One measured figure. ``ratio`` = kinema / peer (for 'higher is better' figures) or peer / kinema."""

    name: str
    value: float
    unit: str
    peer: str | None = None
    peer_value: float | None = None
    higher_is_better: bool = True
    notes: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        if self.peer_value in (None, 0) or self.value == 0:
            return None
        return self.value / self.peer_value if self.higher_is_better else self.peer_value / self.value

    @classmethod
    def not_run(cls, name: str, reason: str) -> "Result":
        """A case that could not run: prints ``name: not run (reason)`` on its own line."""
        return cls(name, math.nan, "", notes=reason, extra={"not_run": True})

    def line(self) -> str:
        if self.extra.get("not_run"):
            return f"{self.name}: not run ({self.notes})"
        text = f"{self.name}: {self.value:.4g} {self.unit}"
        if self.peer is not None:
            r = self.ratio
            text += f" (ratio {r:.3g} vs {self.peer})" if r is not None else f" (vs {self.peer}: n/a)"
        if self.notes:
            text += f"  [{self.notes}]"
        return text


def timeit(fn: Callable[[], object], reps: int = 7, warmup: int = 1, min_time: float = 0.0) -> tuple[float, float]:
    """Best and median wall time (seconds) of ``fn`` over ``reps`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        n = 0
        while True:
            fn()
            n += 1
            el = time.perf_counter() - t0
            if el >= min_time:
                break
        times.append(el / n)
    return min(times), statistics.median(times)


def machine() -> str:
    """One line describing this machine (CPU model, cores, memory, Python, NumPy)."""
    import numpy as np

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            kb = int(f.readline().split()[1])
            mem = f", {kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    gl = ""
    return f"{cpu}, {os.cpu_count()} cores{mem}, Python {platform.python_version()}, NumPy {np.__version__}{gl}"


def single_thread_env() -> None:
    """Pin BLAS to one thread for single-core figures (set before NumPy is imported).

    numba keeps all cores: the kernels that use several (``Crowd``) say so and are also measured
    with one thread (``Crowd(threads=1)``); the others are serial."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except Exception:
        return "unknown"


def serve_reps(step: Callable[[], object], after_rep: Callable[[], object] | None = None) -> None:
    """A peer process's side of the ``rep N`` / ``quit`` protocol (bench_render, bench_particles_draw):
    prints ``ready``, then for each ``rep N`` line on stdin runs ``step`` N times (then
    ``after_rep``, inside the timing) and prints ``fps F cpu_ms C`` (C: CPU milliseconds per
    frame of the whole process, all its threads); returns at any other line or EOF."""
    print("ready", flush=True)
    for line in sys.stdin:
        cmd = line.split()
        if not cmd or cmd[0] != "rep":
            break
        frames = int(cmd[1])
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(frames):
            step()
        if after_rep is not None:
            after_rep()
        cpu_ms = (time.process_time() - c0) * 1e3 / frames
        print(f"fps {frames / (time.perf_counter() - t0)} cpu_ms {cpu_ms}", flush=True)


def coverage(img) -> float:  # type: ignore[no-untyped-def]
    """Fraction of an ``(H, W, 3)`` picture's pixels that differ from its top-left (background) pixel."""
    import numpy as np

    a = np.asarray(img).astype(int)
    return float((np.abs(a - a[0, 0]).sum(axis=2) > 24).mean())
