"""Long fuzz run of a reader (outside pytest): ``python -m tests.fuzz.run_fuzz --minutes 10``.

``--format x`` (default): the .X reader, same mutation engine and property as ``test_fuzz_x.py``
(see ``mutate.py``); ``--format ms3d|md2|glb|gltf|lwv|ipa|wav|rhubarb|video``: the other readers, as
``test_fuzz_formats.py`` (see ``formats.py``). Driven by a plain
seeded PRNG for throughput. Inputs that break the property are saved to ``--out`` (one file per
failure, with the traceback next to it) and the run exits 1; the summary line gives runs,
runs/s and the outcome counts. Results of the documented runs are in ``tests/fuzz/README.md``.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
import traceback
from pathlib import Path

from tests.conftest import SHARED
from tests.fuzz import formats
from tests.fuzz.mutate import OPS, check, mutate, seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("fuzz-failures"))
    ap.add_argument("--max-mutations", type=int, default=6)
    ap.add_argument("--format", choices=("x",) + formats.FORMATS, default="x")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix=f"kinema-fuzz-{args.format}-"))
    if args.format == "x":
        corpus, ops, one = seeds(SHARED), OPS, (lambda d: check(d))
        apply = mutate
        outcomes = {"rejected": 0, "read": 0, "roundtrip": 0}
    else:
        fmt = args.format
        corpus = formats.seeds(SHARED, fmt, work / "seeds")
        ops = formats.GLTF_OPS if fmt in ("glb", "gltf", "rhubarb") else formats.OPS
        one = lambda d: formats.check(fmt, d, work)  # noqa: E731
        apply = lambda data, muts: formats.mutate_format(fmt, data, muts)  # noqa: E731
        outcomes = {"rejected": 0, "read": 0}
    if not corpus:
        print(f"no seed files under {SHARED}", file=sys.stderr)
        return 2
    rng = random.Random(args.seed)
    failures = 0
    slowest = (0.0, None)
    start = time.monotonic()
    end = start + args.minutes * 60
    runs = 0
    while time.monotonic() < end:
        muts = [(rng.choice(ops), rng.random(), rng.randbytes(rng.randint(0, 8))) for _ in range(rng.randint(1, args.max_mutations))]
        data = apply(rng.choice(corpus), muts)
        t0 = time.perf_counter()
        try:
            outcomes[one(data)] += 1
        except Exception:
            failures += 1
            args.out.mkdir(parents=True, exist_ok=True)
            suffix = ".x" if args.format == "x" else formats.SUFFIX[args.format]
            (args.out / f"fail{failures}{suffix}").write_bytes(data)
            (args.out / f"fail{failures}.txt").write_text(f"mutations: {muts!r}\n\n{traceback.format_exc()}")
        dt = time.perf_counter() - t0
        if dt > slowest[0]:
            slowest = (dt, muts)
        runs += 1
    el = time.monotonic() - start
    counts = ", ".join(f"{k} {v}" for k, v in outcomes.items()).replace("roundtrip", "round-tripped")
    print(
        f"{args.format}: runs {runs} in {el:.0f} s ({runs / el:.0f}/s), seed {args.seed}: {counts}, "
        f"failures {failures}; slowest input {slowest[0] * 1e3:.1f} ms"
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
