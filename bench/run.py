"""Run kinema's benchmarks: ``python -m bench [--only NAME ...] [--quick] [--json OUT]``.

Every ``bench/bench_*.py`` module defines ``NAME`` and ``run(quick: bool) -> list[Result]``;
each result prints as ``name: value unit (ratio R vs PEER)``. Copy the output into
``bench/RESULTS.md`` together with the machine line printed first.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import pkgutil
import sys
import time
from pathlib import Path

from .common import Unavailable, git_revision, machine


def discover() -> dict[str, object]:
    here = Path(__file__).parent
    mods = {}
    for m in sorted(pkgutil.iter_modules([str(here)]), key=lambda m: m.name):
        if m.name.startswith("bench_"):
            mod = importlib.import_module(f"bench.{m.name}")
            mods[getattr(mod, "NAME", m.name[6:])] = mod
    return mods


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    ap.add_argument("--only", nargs="*", help="benchmark names to run (default: all)")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and smaller inputs (smoke run)")
    ap.add_argument("--list", action="store_true", help="list the benchmarks")
    ap.add_argument("--json", type=Path, help="also write the results as JSON")
    args = ap.parse_args(argv)
    mods = discover()
    if args.list:
        for name, mod in mods.items():
            print(f"{name}: {(mod.__doc__ or '').strip().splitlines()[0]}")
        return 0
    unknown = set(args.only or []) - set(mods)
    if unknown:
        print(f"python -m bench: error: unknown benchmark(s) {sorted(unknown)} (have {sorted(mods)})", file=sys.stderr)
        return 2
    print(f"# machine: {machine()}")
    print(f"# kinema {git_revision()}, {time.strftime('%Y-%m-%d %H:%M')}")
    out = []
    for name, mod in mods.items():
        if args.only and name not in args.only:
            continue
        gc.collect()  # each benchmark starts without the earlier ones' garbage (no full collection inherited into its timings)
        t0 = time.perf_counter()
        try:
            results = mod.run(quick=args.quick)
        except Unavailable as e:
            print(f"{name}: not run ({e})", flush=True)
            continue
        except Exception as e:  # a peer missing or broken must not hide the others
            print(f"{name}: FAILED ({type(e).__name__}: {e})", flush=True)
            continue
        if not results:
            print(f"{name}: not run (it produced no result)", flush=True)
        for r in results:
            print(r.line(), flush=True)
            out.append({"benchmark": name, "name": r.name, "value": None if r.extra.get("not_run") else r.value, "unit": r.unit, "peer": r.peer,
                        "peer_value": r.peer_value, "ratio": r.ratio, "notes": r.notes, **r.extra})
        print(f"# {name} took {time.perf_counter() - t0:.1f} s", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "results": out}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
