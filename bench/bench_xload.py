""".X loading: kinema.load vs Assimp's own reported import time, same files, same run.

Three files: the book's ``Chap04/Data/tiny.x`` (1.5 MB text), a binary corpus file
(``fromtruespace_bin32.x``) and an MSZIP-compressed one (``wall_with_pillars.x``). kinema's
figure is the best wall time of ``kinema.load`` (parse + scene building: frames, meshes with
normals/uvs/materials/skin, animation sets) over five repetitions after two warm-up calls (the
warm-up includes the numba tokenisers' cached-compilation load). Assimp's figure is the best
"import took approx. X seconds" that ``assimp info`` prints (CPU time of ``ReadFile``) over the
same five repetitions, run in turn with kinema's (so both sides see the same machine state),
in its default mode (post-processing preset TargetRealtime_MaxQuality) and with ``-r`` (raw
import, no post-processing) -- the closest thing to what kinema.load does. ``ratio`` > 1 means
kinema is faster. ``read`` is ``kinema.io.x.read`` alone (tokenise + object tree).
"""

from __future__ import annotations

import re
import shutil
import statistics
import subprocess
import time
from pathlib import Path

from .common import Result, Unavailable, book_file, corpus_file, timeit

NAME = "xload"

#: (label, how to find the file): the book's tiny.x via KINEMA_BOOK_DATA or ../shared, the others in the corpus
FILES = [
    ("tiny_txt", lambda: book_file(4, "tiny.x")),
    ("fromtruespace_bin", lambda: corpus_file("x", "assimp", "models", "fromtruespace_bin32.x")),
    ("wall_with_pillars_bzip", lambda: corpus_file("x", "dxsdk", "Media", "PRT Demo", "wall_with_pillars.x")),
]

_TOOK = re.compile(r"import took approx\. ([0-9.eE+-]+) seconds")


def _assimp_once(exe: str, path: Path, raw: bool) -> float | None:
    r = subprocess.run([exe, "info", str(path), *(["-r"] if raw else [])], capture_output=True, text=True, timeout=300)
    m = _TOOK.search(r.stdout + r.stderr)
    return None if m is None else float(m.group(1))


def assimp_import_seconds(path: Path, raw: bool, runs: int) -> float | None:
    """Best of ``runs`` "import took" figures (after one run that warms the page cache)."""
    exe = shutil.which("assimp")
    if exe is None:
        return None
    best = None
    for _ in range(runs + 1):
        v = _assimp_once(exe, path, raw)
        if v is None:
            return None
        best = v if best is None else min(best, v)
    return best


#: the goal's measure: best of five repetitions of each side, taken in turn in the same run
REPS = 5


def run(quick: bool = False) -> list[Result]:
    import kinema
    from kinema.io import x

    reps = REPS  # quick or not: five is the measure (#11); each repetition is one call
    out: list[Result] = []
    exe = shutil.which("assimp")
    if exe is None:
        out.append(Result.not_run("xload_assimp", "the assimp CLI is not installed (apt-get install assimp-utils): no peer figures"))
    for label, find in FILES:
        try:
            path = find()
        except Unavailable as e:
            out.append(Result.not_run(f"xload_{label}", str(e)))
            continue
        for _ in range(2):  # warm-up: page cache, numba's cached compilations, both sides
            kinema.load(path)
        if exe is not None:
            _assimp_once(exe, path, True)
            _assimp_once(exe, path, False)
        wall: list[float] = []
        cpu: list[float] = []
        raw_s: list[float] = []
        pp_s: list[float] = []
        for _ in range(reps):  # the two sides in turn, so both see the same machine state
            t0, c0 = time.perf_counter(), time.process_time()
            kinema.load(path)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            if exe is not None:
                for mode, acc in ((True, raw_s), (False, pp_s)):
                    v = _assimp_once(exe, path, mode)
                    if v is not None:
                        acc.append(v)
        read_best, _ = timeit(lambda: x.read(path), reps=reps, warmup=1)
        raw = min(raw_s) if len(raw_s) == reps else None
        pp = min(pp_s) if len(pp_s) == reps else None
        load_best, load_cpu = min(wall), min(cpu)
        size = path.stat().st_size
        fmt_ms = lambda v: "n/a" if v is None else f"{v * 1e3:.2f} ms"  # noqa: E731
        note = (
            f"{size / 1e6:.2f} MB {x.read(path).format}; best of {reps}: kinema.load {fmt_ms(load_best)} wall"
            f" (median {statistics.median(wall) * 1e3:.1f}), assimp -r {fmt_ms(raw)}, assimp default {fmt_ms(pp)}; read alone {fmt_ms(read_best)}"
        )
        out.append(Result(f"xload_{label}", load_best * 1e3, "ms", peer="assimp -r (raw import)", peer_value=None if raw is None else raw * 1e3, higher_is_better=False, notes=note))
        # informative: assimp's figure is clock() (CPU time); kinema's CPU time is the like-for-like
        # number when other processes share the machine (wall time then includes waiting for a core)
        out.append(Result(
            f"xload_{label}_cpu", load_cpu * 1e3, "ms", peer="assimp -r (raw import, CPU time both)", peer_value=None if raw is None else raw * 1e3,
            higher_is_better=False, notes=f"kinema.load CPU time (process_time), best of {reps}",
        ))
        out.append(Result(f"xload_{label}_vs_assimp_default", load_best * 1e3, "ms", peer="assimp (default post-processing)", peer_value=None if pp is None else pp * 1e3, higher_is_better=False))
    return out
