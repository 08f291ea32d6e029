"""numba's on-disk kernel cache kept in step with kinema's source.

numba keys a cached kernel on its own source file only. A kernel that calls (and so inlines)
a compiled function of another module keeps its old machine code after that other module
changes: a working tree that pulls or edits ``physics/_vec.py`` would go on running rag-doll
kernels built from the old one, silently.

At import, :func:`guard` compares the stamps (modification time, size) of the package's source
files with those recorded beside the caches, and deletes the cached kernels of every module
that imports a changed one, directly or through others (imports inside functions count). An
unchanged tree costs one ``stat`` per source file. Only numba's default, in-tree caches
(``__pycache__`` beside each source file) are looked after; with ``NUMBA_CACHE_DIR`` set, that
directory is its owner's to manage, and a tree this process cannot write (a system-wide install,
whose kernels numba caches elsewhere) is left alone. The first check of a tree clears every
cached kernel in it once, since caches made before it may already be stale.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from .outputs import atomic_output

__all__ = ["guard", "module_imports"]

#: the stamps of the last checked tree, in the package's top ``__pycache__``
STAMPS = "kinema-jit-sources.json"

_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(?:\(([^)]*)\)|([^\n#;]+))", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w.]+(?:[ \t]+as[ \t]+\w+)?(?:[ \t]*,[ \t]*[\w.]+(?:[ \t]+as[ \t]+\w+)?)*)", re.M)


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def module_imports(name: str, is_package: bool, text: str, known: set[str]) -> set[str]:
    """The modules of ``known`` that module ``name`` imports anywhere in ``text`` (absolute and
    relative imports, ``from pkg import submodule`` included)."""
    package = name if is_package else name.rpartition(".")[0]
    out: set[str] = set()
    for dots, mod, wrapped, plain in _FROM.findall(text):
        names = wrapped or plain
        if dots:
            base = package.split(".")
            if len(dots) > 1:
                base = base[: len(base) - (len(dots) - 1)]
            target = ".".join(base + ([mod] if mod else []))
        else:
            target = mod
        if target in known:
            out.add(target)
        for item in names.split(","):
            sub = f"{target}.{item.split(' as ')[0].strip()}"
            if sub in known:
                out.add(sub)
    for mod in (m.split(" as ")[0].strip() for group in _IMPORT.findall(text) for m in group.split(",")):
        while mod and mod not in known:
            mod = mod.rpartition(".")[0]
        if mod:
            out.add(mod)
    out.discard(name)
    return out


def _stamps(root: Path) -> dict[str, list[int]]:
    """``{relative path: [mtime_ns, size]}`` of the package's ``.py`` files (``__pycache__``, with
    its thousands of cache files, never listed)."""
    out: dict[str, list[int]] = {}
    todo = [("", str(root))]
    while todo:
        rel, folder = todo.pop()
        with os.scandir(folder) as it:
            for e in it:
                if e.name.endswith(".py"):
                    st = e.stat()
                    out[rel + e.name] = [st.st_mtime_ns, st.st_size]
                elif e.name != "__pycache__" and e.is_dir():
                    todo.append((rel + e.name + "/", e.path))
    return out


def _cache_files(path: Path) -> list[Path]:
    cache = path.parent / "__pycache__"
    if not cache.is_dir():
        return []
    stem = path.stem + "."
    return [p for p in cache.iterdir() if p.name.startswith(stem) and p.suffix in (".nbi", ".nbc")]


def guard(root: Path | None = None) -> list[str]:
    """Delete the cached kernels made stale by source changes under ``root`` (this package by
    default); returns the modules whose caches were deleted. Never raises: a cache it cannot
    check or clear is left to numba."""
    try:
        return _guard(Path(__file__).resolve().parent if root is None else Path(root))
    except (OSError, ValueError):
        return []


def _guard(root: Path) -> list[str]:
    if os.environ.get("NUMBA_CACHE_DIR") or not os.access(root, os.W_OK):
        return []  # (numba caches a read-only tree's kernels elsewhere, keyed on unchanging files)
    stamps = _stamps(root)
    record = root / "__pycache__" / STAMPS
    try:
        old = json.loads(record.read_text())
    except (OSError, ValueError):
        old = None  # first check: any cache there may predate it
    if old == stamps:
        return []
    if old is None:
        changed = set(stamps)
    else:  # added, removed or touched
        changed = (set(stamps) ^ set(old)) | {k for k, v in stamps.items() if old.get(k) != v}
    names = {rel: _module_name(root, root / rel) for rel in stamps}
    known = set(names.values())
    importers: dict[str, set[str]] = {}
    for rel, name in names.items():
        text = (root / rel).read_text(encoding="utf-8", errors="replace")
        for dep in module_imports(name, rel.endswith("__init__.py"), text, known):
            importers.setdefault(dep, set()).add(name)
    stale = {_module_name(root, root / rel) for rel in changed}  # (deleted files too: their importers)
    todo = list(stale)
    while todo:
        for m in importers.get(todo.pop(), ()):
            if m not in stale:
                stale.add(m)
                todo.append(m)
    cleared = []
    for rel, name in sorted(names.items()):
        if name in stale:
            hit = _cache_files(root / rel)
            for c in hit:
                c.unlink(missing_ok=True)
            if hit:
                cleared.append(name)
    with atomic_output(record, force=True) as tmp:
        tmp.write_text(json.dumps(stamps))
    return sorted(cleared)
