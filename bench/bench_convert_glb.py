"""Conversion to .glb: files per second over the corpus, kinema vs ``assimp export F OUT.glb -fglb2``.

The files: every model under ``../shared/corpus`` that both kinema and assimp convert (.X in
every encoding, MilkShape; byte-identical copies once). kinema's figure is in-process
``kinema.load`` + ``kinema.scene.to_gltf.save_gltf`` (textures embedded) after one warm-up
pass, single-threaded; assimp's is one ``assimp export`` process per file (its process start is
part of what a user of the CLI pays; ``assimp export`` also runs its default post-processing).
Both write to a temporary folder; the best of ``reps`` passes over all files is kept. When the
Khronos validator is installed (``.ci/node_modules``) the notes give its error count over each
side's outputs.
``ratio`` > 1 means kinema converts more files per second.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from .common import Result

NAME = "convert_glb"

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def corpus_files() -> list[Path]:
    import hashlib

    from kinema.scene.loading import sniff

    out, seen = [], set()
    for p in sorted((SHARED / "corpus").rglob("*")):
        if not p.is_file() or p.suffix.lower() in (".txt", ".md"):
            continue
        data = p.read_bytes()
        h = hashlib.sha1(data).hexdigest()
        if sniff(data[:16]) is None or h in seen:
            continue
        seen.add(h)
        out.append(p)
    return out


def validator_errors(paths: list[Path]) -> int | None:
    """Total Khronos glTF-Validator errors over ``paths`` (None when Node.js or the validator is absent)."""
    import json

    repo = Path(__file__).resolve().parents[1]
    node = shutil.which("node")
    if node is None or not (repo / ".ci" / "node_modules" / "gltf-validator").is_dir():
        return None
    total = 0
    for i in range(0, len(paths), 40):
        r = subprocess.run([node, str(repo / "tools" / "gltf_validate.js"), *map(str, paths[i:i + 40])], capture_output=True, text=True, timeout=600)
        for line in r.stdout.splitlines():
            total += max(0, json.loads(line)["errors"])
    return total


def run(quick: bool = False) -> list[Result]:
    import kinema
    from kinema.errors import InputError
    from kinema.scene.to_gltf import save_gltf

    exe = shutil.which("assimp")
    reps = 1 if quick else 3
    files = corpus_files()
    tmp = Path(tempfile.mkdtemp(prefix="bench-glb-"))
    try:
        ok_kinema, ok_assimp = [], []
        for i, p in enumerate(files):  # which files each side converts (and the warm-up pass)
            try:
                save_gltf(kinema.load(p), tmp / f"k{i}.glb", force=True, texture_roots=[p.parent])
                ok_kinema.append(p)
            except InputError:
                pass
            if exe and subprocess.run([exe, "export", str(p), str(tmp / f"a{i}.glb"), "-fglb2"], capture_output=True, timeout=300).returncode == 0:
                ok_assimp.append(p)
        both = [p for p in ok_kinema if p in set(ok_assimp)]

        def kinema_pass() -> float:
            t0 = time.perf_counter()
            for i, p in enumerate(both):
                save_gltf(kinema.load(p), tmp / f"k{i}.glb", force=True, texture_roots=[p.parent])
            return time.perf_counter() - t0

        def assimp_pass() -> float:
            t0 = time.perf_counter()
            for i, p in enumerate(both):
                subprocess.run([exe, "export", str(p), str(tmp / f"a{i}.glb"), "-fglb2"], capture_output=True, timeout=300)
            return time.perf_counter() - t0

        k = min(kinema_pass() for _ in range(reps))
        a = min(assimp_pass() for _ in range(reps)) if exe else None
        size = sum(p.stat().st_size for p in both) / 1e6
        errs = validator_errors([tmp / f"k{i}.glb" for i in range(len(both))]), validator_errors([tmp / f"a{i}.glb" for i in range(len(both))])
        note = (f"{len(both)} files both convert ({size:.1f} MB; kinema converts {len(ok_kinema)}, assimp {len(ok_assimp)} of {len(files)}), "
                f"best of {reps}: kinema {k:.2f} s" + (f", assimp {a:.2f} s" if a is not None else ", assimp missing")
                + ("" if errs[0] is None else f"; Khronos validator errors in the outputs: kinema {errs[0]}, assimp {errs[1]}"))
        return [Result("convert_glb_corpus", len(both) / k, "files/s", peer="assimp export -fglb2",
                       peer_value=None if a is None else len(both) / a, notes=note)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
