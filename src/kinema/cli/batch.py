"""``kinema batch convert|render PATTERN... -o OUTDIR``: many files at once, on Dask.

``convert`` writes each input as ``--to`` (glb, gltf or x); ``render`` draws each as a PNG (the
rest pose, or with ``--sheet`` a contact sheet over one loop of its first set). Patterns are
globs (quote them: ``'models/**/*.x'``; ``**`` descends; of what a glob matches, files with a model's extension or header are taken) or files. Outputs keep each input's
path below the folder searched (the pattern's part before its first wildcard) under OUTDIR,
with the new suffix: names come from the inputs' file names, never from names inside them.
Textures are read only from inside that folder and ``--texture-dir`` folders.

Work runs on a Dask LocalCluster of worker processes on this machine (``--workers``, default
2), or on an existing distributed cluster with ``--scheduler tcp://HOST:PORT``. A progress bar
counts files; at the end a table gives each file's result (ok, warnings, error with its
position); one bad file never stops the batch. Existing outputs are left alone (``skipped``)
unless ``--force``. Exit status: 0 when every file is ok or has warnings, 2 otherwise.
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

from ..errors import InputError
from .demo import parse_size

SUFFIX = {"glb": ".glb", "gltf": ".gltf", "x": ".x"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("batch", help="convert or render many files on a Dask cluster", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("action", choices=("convert", "render"), help="what to do with each file")
    p.add_argument("patterns", nargs="+", metavar="PATTERN", help="input files or quoted globs ('models/**/*.x')")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR", help="folder for the outputs")
    p.add_argument("--to", choices=tuple(SUFFIX), default="glb", help="convert: output format (default glb)")
    p.add_argument("--sheet", action="store_true", help="render: a contact sheet over one loop instead of the rest pose")
    p.add_argument("--sheet-count", type=int, default=8, help="render: moments on a sheet (default 8)")
    p.add_argument("--size", default="320x240", help="render: image size WxH (default 320x240)")
    p.add_argument("--texture-dir", type=Path, action="append", default=[], metavar="DIR", help="another folder textures may be read from (repeatable)")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use this Dask scheduler (tcp://host:port) instead of a local cluster")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run)


def search_root(pattern: str) -> Path:
    """The folder a pattern searches: its path up to the first component with a wildcard."""
    parts = Path(pattern).parts
    keep = []
    for part in parts:
        if glob.has_magic(part):
            break
        keep.append(part)
    root = Path(*keep) if keep else Path(".")
    return root.parent if root.is_file() or (len(keep) == len(parts) and not root.is_dir()) else root


MODEL_SUFFIXES = {".x", ".ms3d", ".md2", ".glb", ".gltf"}


def is_model(path: Path) -> bool:
    """A file a glob should hand to the batch: a model's extension, or a header a loader claims
    (pictures and notes beside the models are left out; broken models are kept, to be reported)."""
    if path.suffix.lower() in MODEL_SUFFIXES:
        return True
    from ..scene.loading import sniff

    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except OSError:
        return False
    fmt = sniff(head)
    return fmt is not None and fmt.name != "gltf-json"


def plan(patterns: list[str], outdir: Path, suffix: str) -> list[tuple[Path, Path, Path]]:
    """``(input, output, root)`` for every model the patterns match (sorted, each once); files
    named without wildcards are always taken."""
    jobs: dict[Path, tuple[Path, Path, Path]] = {}
    for pat in patterns:
        root = search_root(pat)
        matches = [Path(m) for m in glob.glob(pat, recursive=True)] if glob.has_magic(pat) else [Path(pat)]
        if not glob.has_magic(pat) and not Path(pat).exists():
            raise InputError("no such file", path=pat)
        for m in sorted(matches):
            if not m.is_file() or (glob.has_magic(pat) and not is_model(m)):
                continue
            rel = m.relative_to(root) if m.is_relative_to(root) else Path(m.name)
            out = outdir / rel.with_suffix(suffix)
            jobs.setdefault(m.resolve(), (m, out, root))
    outs: dict[Path, Path] = {}
    for src, out, _ in jobs.values():
        if out in outs:
            raise InputError(f"two inputs would write the same output ({outs[out]} and {src})", path=out)
        outs[out] = src
    return list(jobs.values())


def cluster_client(scheduler: str | None, workers: int):
    """A Dask client: on ``scheduler``, or on a new LocalCluster of ``workers`` processes (closed with it)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="15s"), None
        except OSError as e:
            raise InputError(f"cannot reach the Dask scheduler {scheduler!r} ({e})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1", silence_logs=40)
    return Client(cluster), cluster


def run(args: argparse.Namespace) -> int:
    from ..progress import Progress
    from ._batch_tasks import convert_task, render_task

    if args.workers < 1:
        raise InputError(f"bad --workers {args.workers}", expected="1 or more")
    size = parse_size(args.size)
    suffix = ".png" if args.action == "render" else SUFFIX[args.to]
    jobs = plan(args.patterns, args.output, suffix)
    if not jobs:
        raise InputError("no input files match", expected=" or ".join(args.patterns))
    tex = [str(d) for d in args.texture_dir]
    client, cluster = cluster_client(args.scheduler, args.workers)
    results = []
    try:
        from distributed import as_completed

        futures = []
        for src, out, root in jobs:
            if args.action == "convert":
                futures.append(client.submit(convert_task, str(src), str(out), str(root), tex, args.force, pure=False))
            else:
                futures.append(client.submit(render_task, str(src), str(out), size, args.sheet, args.sheet_count, args.force, pure=False))
        with Progress(len(futures), f"batch {args.action}", unit="files") as bar:
            for k, fut in enumerate(as_completed(futures), 1):
                try:
                    results.append(fut.result())
                except Exception as e:  # a worker died: the file still gets its row
                    i = futures.index(fut)
                    results.append({"file": str(jobs[i][0]), "output": str(jobs[i][1]), "status": "error", "warnings": [],
                                    "error": f"worker failed: {type(e).__name__}: {e}", "seconds": 0.0})
                bar.update(k)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    order = {str(src): i for i, (src, _, _) in enumerate(jobs)}
    results.sort(key=lambda r: order.get(r["file"], 0))
    print_table(results, sys.stdout)
    bad = sum(r["status"] in ("error", "skipped") for r in results)
    return 2 if bad else 0


def print_table(results: list[dict], stream) -> None:  # type: ignore[no-untyped-def]
    """One row per file: status, seconds, input, output or the error; warnings indented below."""
    width = max((len(r["file"]) for r in results), default=4)
    stream.write(f"{'status':9s} {'secs':>6s}  {'file':{width}s}  result\n")
    for r in results:
        detail = r["error"] if r["error"] else r["output"]
        stream.write(f"{r['status']:9s} {r['seconds']:6.2f}  {r['file']:{width}s}  {detail}\n")
        for w in r["warnings"][:20]:
            stream.write(f"{'':9s} {'':6s}    warning: {w}\n")
        if len(r["warnings"]) > 20:
            stream.write(f"{'':9s} {'':6s}    ... {len(r['warnings']) - 20} more warnings\n")
    counts: dict[str, int] = {}
    for r in results:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    stream.write(f"{len(results)} files: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + "\n")
    stream.flush()


