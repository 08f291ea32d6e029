"""The loadable models of the corpus and the book's CD, exported once per test session."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import kinema
from kinema.errors import InputError
from kinema.scene.loading import sniff
from kinema.scene.to_gltf import GltfDocument, save_gltf
from tests.conftest import SHARED

REPO = Path(__file__).resolve().parents[2]
VALIDATOR = REPO / ".ci" / "node_modules" / "gltf-validator"
VALIDATE_JS = REPO / "tools" / "gltf_validate.js"
ROOTS = [SHARED / "corpus", SHARED / "book" / "cd"]


def model_files() -> list[Path]:
    """Every file under the corpus and the CD whose header a kinema loader claims, byte-identical
    copies once (the CD's Chap04 and Chap05 tiny.x are the same file: the first is kept)."""
    out: list[Path] = []
    seen: set[str] = set()
    for root in ROOTS:
        if not root.is_dir():
            continue
        for dp, _, names in sorted(os.walk(root)):
            for n in sorted(names):
                p = Path(dp) / n
                try:
                    data = p.read_bytes()
                except OSError:
                    continue
                if sniff(data[:16]) is None or p.suffix.lower() in (".txt", ".md", ".json"):
                    continue
                digest = hashlib.sha1(data).hexdigest()
                if digest in seen:
                    continue
                seen.add(digest)
                out.append(p)
    return out


@dataclass
class Exported:
    source: Path
    output: Path | None = None
    scene: object = None
    doc: GltfDocument | None = None
    load_error: str | None = None
    report: dict = field(default_factory=dict)


def node() -> str:
    """The Node.js executable and the validator, or a skip (a failure under CI, where .ci/run installs them)."""
    exe = shutil.which("node")
    if exe is None or not VALIDATOR.is_dir():
        msg = "needs Node.js and the Khronos glTF-Validator (npm install --prefix .ci gltf-validator; .ci/run does it)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return exe


def validate(paths: list[Path]) -> dict[str, dict]:
    """Khronos glTF-Validator reports keyed by path (one Node.js process for all)."""
    exe = node()
    reports = {}
    for i in range(0, len(paths), 50):
        chunk = [str(p) for p in paths[i:i + 50]]
        r = subprocess.run([exe, str(VALIDATE_JS), *chunk], capture_output=True, text=True, timeout=300)
        for line in r.stdout.splitlines():
            d = json.loads(line)
            reports[d["file"]] = d
    return reports


def export_all(tmp: Path) -> list[Exported]:
    out = []
    for i, p in enumerate(model_files()):
        e = Exported(p)
        try:
            e.scene = kinema.load(p)
        except InputError as err:
            e.load_error = str(err)
            out.append(e)
            continue
        e.output = tmp / f"{i:03d}_{p.stem}.glb"
        e.doc = save_gltf(e.scene, e.output, texture_roots=[p.parent])
        out.append(e)
    return out
