"""kinema._jitcache: numba's cached kernels are dropped when a module they import changes.

The hazard is real numba behaviour: a cached kernel that calls a compiled function of another
module keeps its old machine code after that module changes (numba checks the kernel's own file
only). The end-to-end test shows it first (the unguarded run returns the stale value), then that
the guard clears exactly the importers' caches.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from kinema import _jitcache
from kinema._jitcache import guard, module_imports

SRC = Path(_jitcache.__file__).resolve().parents[1]

RUN = """
import json, sys
from pathlib import Path
cleared = None
if sys.argv[1] == "guard":
    from kinema._jitcache import guard
    cleared = guard(Path(sys.argv[2]) / "pkg")
import pkg.a, pkg.c
print(json.dumps([pkg.a.f(), pkg.c.h(), cleared]))
"""


def _write(path: Path, text: str) -> None:
    path.write_text(text)


def _package(tmp: Path) -> Path:
    pkg = tmp / "pkg"
    pkg.mkdir()
    _write(pkg / "__init__.py", "")
    _write(pkg / "b.py", "from numba import njit\n\n@njit(cache=True)\ndef g():\n    return 1\n")
    _write(pkg / "a.py", "from numba import njit\nfrom .b import g\n\n@njit(cache=True)\ndef f():\n    return g() + 10\n")
    _write(pkg / "c.py", "from numba import njit\n\n@njit(cache=True)\ndef h():\n    return 5\n")
    return pkg


def _run(tmp: Path, mode: str) -> list:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(tmp), str(SRC)])
    out = subprocess.run([sys.executable, "-c", RUN, mode, str(tmp)], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _caches(pkg: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in (pkg / "__pycache__").iterdir() if p.suffix in (".nbi", ".nbc")}


def test_changed_callee_clears_its_importers_caches(tmp_path):
    pkg = _package(tmp_path)
    assert _run(tmp_path, "guard") == [11, 5, []]  # first run: compiles, caches, records the stamps
    assert _run(tmp_path, "guard") == [11, 5, []]  # from the cache
    before = _caches(pkg)
    assert any(n.startswith("a.f-") for n in before) and any(n.startswith("c.h-") for n in before)
    st = (pkg / "b.py").stat()
    _write(pkg / "b.py", "from numba import njit\n\n@njit(cache=True)\ndef g():\n    return 2\n")  # same size
    os.utime(pkg / "b.py", ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))
    assert _run(tmp_path, "plain")[0] == 11, "numba now follows callees itself: kinema._jitcache can go"
    assert _run(tmp_path, "guard") == [12, 5, ["pkg.a", "pkg.b"]]
    after = _caches(pkg)
    assert {n: t for n, t in after.items() if n.startswith("c.")} == {n: t for n, t in before.items() if n.startswith("c.")}
    assert _run(tmp_path, "guard") == [12, 5, []]  # unchanged tree: nothing cleared


def test_unchanged_tree_and_user_cache_dir_are_left_alone(tmp_path, monkeypatch):
    pkg = _package(tmp_path)
    (pkg / "__pycache__").mkdir()
    marker = pkg / "__pycache__" / "a.f-5.py311.nbi"
    marker.write_bytes(b"x")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert guard(pkg) == [] and marker.exists() and not (pkg / "__pycache__" / _jitcache.STAMPS).exists()
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert guard(pkg) == ["pkg.a"] and not marker.exists()  # no stamps yet: any cache may be stale
    marker.write_bytes(b"x")
    assert guard(pkg) == [] and marker.exists()
    (pkg / "c.py").unlink()  # a deleted module: its importers (none here) would be cleared
    assert guard(pkg) == [] and marker.exists()


def test_import_resolution():
    known = {"kinema", "kinema.anim", "kinema.anim._kernels", "kinema.anim.skinning", "kinema.physics", "kinema.physics._vec",
             "kinema.physics.xpbd", "kinema.errors", "kinema.scene", "kinema.scene.mesh"}
    text = (
        "from __future__ import annotations\n"
        "from ..errors import InputError\n"
        "from . import _kernels as K\n"
        "def f():\n    from .skinning import lbs\n"
        "import kinema.scene.mesh as m, kinema.physics.xpbd\n"
        "from kinema.physics import _vec, xpbd\n"
        "from numpy import (\n    array,\n    zeros,\n)\n"
    )
    got = module_imports("kinema.anim.crowd", False, text, known)
    assert got == {"kinema.errors", "kinema.anim", "kinema.anim._kernels", "kinema.anim.skinning", "kinema.scene.mesh",
                   "kinema.physics", "kinema.physics._vec", "kinema.physics.xpbd"}
    # a package's own relative imports resolve inside it
    assert module_imports("kinema.physics", True, "from ._vec import dot\nfrom .. import errors\n", known) == {"kinema.physics._vec", "kinema.errors", "kinema"}


def test_kinema_tree_graph_reaches_the_physics_kernels():
    """The guard's graph of kinema itself: a change to physics._vec reaches the solver modules."""
    root = SRC / "kinema"
    stamps = _jitcache._stamps(root)
    names = {rel: _jitcache._module_name(root, root / rel) for rel in stamps}
    known = set(names.values())
    importers: dict[str, set[str]] = {}
    for rel, name in names.items():
        for dep in module_imports(name, rel.endswith("__init__.py"), (root / rel).read_text(), known):
            importers.setdefault(dep, set()).add(name)
    assert {"kinema.physics.narrowphase", "kinema.physics.xpbd", "kinema.physics.jointtree"} <= importers["kinema.physics._vec"]
    assert "kinema.anim.crowd" in importers["kinema.anim._kernels"]
