""".X loading: kinema.load vs Assimp's own reported import time, same files, same run.

Three files: the book's ``Chap04/Data/tiny.x`` (1.5 MB text), a binary corpus file
(``fromtruespace_bin32.x``) and an MSZIP-compressed one (``wall_with_pillars.x``). kinema's
figure is the best wall time of ``kinema.load`` (parse + scene building: frames, meshes with
normals/uvs/materials/skin, animation sets) after one warm-up call (the warm-up includes the
numba tokenisers' cached-compilation load). Assimp's figure is the best "import took approx.
X seconds" that ``assimp info`` prints (CPU time of ``ReadFile``) over the same number of runs,
in its default mode (post-processing preset TargetRealtime_MaxQuality) and with ``-r`` (raw
import, no post-processing) -- the closest thing to what kinema.load does. ``ratio`` > 1 means
kinema is faster. ``read`` is ``kinema.io.x.read`` alone (tokenise + object tree).
"""

from __future__ import annotations

import re
import shutil
import subprocess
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


def assimp_import_seconds(path: Path, raw: bool, runs: int) -> float | None:
    exe = shutil.which("assimp")
    if exe is None:
        return None
    best = None
    for _ in range(runs + 1):  # first run warms the page cache
        r = subprocess.run([exe, "info", str(path), *(["-r"] if raw else [])], capture_output=True, text=True, timeout=300)
        m = _TOOK.search(r.stdout + r.stderr)
        if m is None:
            return None
        v = float(m.group(1))
        best = v if best is None else min(best, v)
    return best


def run(quick: bool = False) -> list[Result]:
    import kinema
    from kinema.io import x

    reps = 5 if quick else 15
    out: list[Result] = []
    if shutil.which("assimp") is None:
        out.append(Result.not_run("xload_assimp", "the assimp CLI is not installed (apt-get install assimp-utils): no peer figures"))
    for label, find in FILES:
        try:
            path = find()
        except Unavailable as e:
            out.append(Result.not_run(f"xload_{label}", str(e)))
            continue
        load_best, load_med = timeit(lambda: kinema.load(path), reps=reps, warmup=2)
        read_best, _ = timeit(lambda: x.read(path), reps=reps, warmup=1)
        pp = assimp_import_seconds(path, raw=False, runs=reps)
        raw = assimp_import_seconds(path, raw=True, runs=reps)
        size = path.stat().st_size
        fmt_ms = lambda v: "n/a" if v is None else f"{v * 1e3:.1f} ms"  # noqa: E731
        note = (
            f"{size / 1e6:.2f} MB {x.read(path).format}, best of {reps}, median {load_med * 1e3:.1f} ms; read alone {read_best * 1e3:.1f} ms;"
            f" assimp raw {fmt_ms(raw)}, default {fmt_ms(pp)}"
        )
        out.append(Result(f"xload_{label}", load_best * 1e3, "ms", peer="assimp -r (raw import)", peer_value=None if raw is None else raw * 1e3, higher_is_better=False, notes=note))
        out.append(Result(f"xload_{label}_vs_assimp_default", load_best * 1e3, "ms", peer="assimp (default post-processing)", peer_value=None if pp is None else pp * 1e3, higher_is_better=False))
    return out
