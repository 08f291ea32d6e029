"""Layering: the core imports no OpenGL; lower layers never import higher ones."""

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "kinema"
GL_MODULES = {"moderngl", "moderngl_window", "pyglet", "glcontext", "OpenGL"}
# package -> packages it must not import (downward-only layering)
TECHNIQUES = {"anim", "physics", "paths", "morph", "face", "particles"}
FORBIDDEN = {
    "math": {"io", "scene", "render", "cli", "demos", "assets"} | TECHNIQUES,
    "io": {"scene", "render", "cli", "demos", "assets"} | TECHNIQUES,
    "scene": {"render", "cli", "demos"} | TECHNIQUES,
    # techniques side by side: none imports another, except face, which drives morph
    "anim": {"render", "cli", "demos"} | (TECHNIQUES - {"anim"}),
    "physics": {"render", "cli", "demos"} | (TECHNIQUES - {"physics", "anim"}),
    "paths": {"render", "cli", "demos"} | (TECHNIQUES - {"paths"}),
    "morph": {"render", "cli", "demos"} | (TECHNIQUES - {"morph"}),
    "face": {"render", "cli", "demos"} | (TECHNIQUES - {"face", "morph"}),
    "particles": {"render", "cli", "demos"} | (TECHNIQUES - {"particles"}),
    "assets": {"render", "cli", "demos"},
    "demos": {"render", "cli"},
    "audio": {"io", "scene", "render", "cli", "demos", "assets"} | TECHNIQUES,  # GL-free, beside the core
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    pkg = path.relative_to(SRC.parent).with_suffix("").parts
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(pkg[: len(pkg) - node.level]) if path.name != "__init__.py" else list(pkg[: len(pkg) - node.level + 1])
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
    return out


def test_core_never_imports_gl():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] in {"render", "cli"}:
            continue
        bad = {m for m in _imports(path) if m.split(".")[0] in GL_MODULES}
        assert not bad, f"{rel} imports {bad}"


def test_layers_import_downward_only():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        layer = rel.parts[0] if len(rel.parts) > 1 else None
        if layer not in FORBIDDEN:
            continue
        for m in _imports(path):
            parts = m.split(".")
            if parts[0] == "kinema" and len(parts) > 1 and parts[1] in FORBIDDEN[layer]:
                raise AssertionError(f"{rel} (layer {layer}) imports {m}")


def test_import_kinema_loads_no_gl():
    code = "import sys, kinema, kinema.scene, kinema.assets; print(sorted(m for m in sys.modules if m.split('.')[0] in %r))" % (GL_MODULES,)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"
