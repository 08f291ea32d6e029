"""Long fuzz run of the .X reader (outside pytest): ``python -m tests.fuzz.run_fuzz --minutes 10``.

Same mutation engine and property as ``test_fuzz_x.py`` (see ``mutate.py``), driven by a plain
seeded PRNG for throughput. Inputs that break the property are saved to ``--out`` (one file per
failure, with the traceback next to it) and the run exits 1; the summary line gives runs,
runs/s and the outcome counts. Results of the documented runs are in ``tests/fuzz/README.md``.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
import traceback
from pathlib import Path

from tests.conftest import SHARED
from tests.fuzz.mutate import OPS, check, mutate, seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("fuzz-failures"))
    ap.add_argument("--max-mutations", type=int, default=6)
    args = ap.parse_args(argv)
    corpus = seeds(SHARED)
    if not corpus:
        print(f"no seed files under {SHARED}", file=sys.stderr)
        return 2
    rng = random.Random(args.seed)
    outcomes = {"rejected": 0, "read": 0, "roundtrip": 0}
    failures = 0
    slowest = (0.0, None)
    start = time.monotonic()
    end = start + args.minutes * 60
    runs = 0
    while time.monotonic() < end:
        muts = [(rng.choice(OPS), rng.random(), rng.randbytes(rng.randint(0, 8))) for _ in range(rng.randint(1, args.max_mutations))]
        data = mutate(rng.choice(corpus), muts)
        t0 = time.perf_counter()
        try:
            outcomes[check(data)] += 1
        except Exception:
            failures += 1
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"fail{failures}.x").write_bytes(data)
            (args.out / f"fail{failures}.txt").write_text(f"mutations: {muts!r}\n\n{traceback.format_exc()}")
        dt = time.perf_counter() - t0
        if dt > slowest[0]:
            slowest = (dt, muts)
        runs += 1
    el = time.monotonic() - start
    print(
        f"runs {runs} in {el:.0f} s ({runs / el:.0f}/s), seed {args.seed}: rejected {outcomes['rejected']}, "
        f"read {outcomes['read']}, round-tripped {outcomes['roundtrip']}, failures {failures}; slowest input {slowest[0] * 1e3:.1f} ms"
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
