"""What one Dask worker does for one file of ``kinema batch``: convert it, or render it.

Every task returns a plain dict (``file``, ``output``, ``status`` ok|warnings|error|skipped,
``warnings``, ``error``, ``seconds``) and never raises, so one bad file cannot stop a batch.
Rendering workers keep one offscreen renderer (its own EGL context) per process and size,
reused by every file that worker renders.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from ..errors import InputError

_RENDERERS: dict[tuple, Any] = {}


def _result(src: str, out: str, t0: float, *, warnings: list[str] | None = None, error: str | None = None, status: str | None = None) -> dict:
    w = list(warnings or [])
    return {"file": src, "output": out, "status": status or ("error" if error else ("warnings" if w else "ok")),
            "warnings": w, "error": error, "seconds": time.perf_counter() - t0, "pid": os.getpid()}


def _failure(e: BaseException) -> str:
    if isinstance(e, InputError):
        return str(e)
    if isinstance(e, (OSError,)):
        return f"{getattr(e, 'filename', '') or ''}: {e.strerror or e}".lstrip(": ")
    return f"internal error: {type(e).__name__}: {e}"


def convert_task(src: str, out: str, root: str, texture_dirs: list[str], force: bool) -> dict:
    """Convert ``src`` to ``out`` (.x/.glb/.gltf); textures only from ``root`` and ``texture_dirs``."""
    from .convert import convert_file

    t0 = time.perf_counter()
    try:
        if Path(out).exists() and not force:
            return _result(src, out, t0, error="output exists (use --force to overwrite)", status="skipped")
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        _, warnings = convert_file(Path(src), Path(out), force=force, texture_dirs=[Path(d) for d in texture_dirs], root=Path(root))
        return _result(src, out, t0, warnings=warnings)
    except Exception as e:  # noqa: BLE001 - one bad file must not stop the batch
        return _result(src, out, t0, error=_failure(e))


def render_task(src: str, out: str, size: tuple[int, int], sheet: bool, count: int, force: bool, samples: int = 0) -> dict:
    """Render ``src`` to the PNG ``out``: a contact sheet of ``count`` moments over one loop, or the rest pose."""
    import numpy as np

    t0 = time.perf_counter()
    try:
        if Path(out).exists() and not force:
            return _result(src, out, t0, error="output exists (use --force to overwrite)", status="skipped")
        from .. import load
        from ..outputs import atomic_output
        from ..render.camera import parse_camera
        from ..render.offscreen import sheet_times
        from ..render.player import ScenePlayer
        from ..render.renderer import Renderer
        from ..render.video import contact_sheet, write_image

        scene = load(Path(src))
        player = ScenePlayer(scene, skinning="cpu")
        length = player.length_seconds(None)
        times = sheet_times(length if length > 0 else 1.0, count) if sheet and player.animated else np.array([0.0])
        lo, hi = player.posed_bounds(times, None, None)
        camera = parse_camera("auto", lo, hi, size[0] / size[1])
        key = (tuple(size), samples)
        renderer = _RENDERERS.get(key)
        if renderer is None:  # one EGL context per worker process and size, kept for the next files
            renderer = _RENDERERS[key] = Renderer(size, samples=samples)
        renderer.textures.warnings.clear()
        renderer.textures.search_dirs = [Path(src).parent]
        pics = [renderer.render_image(player.snapshot(float(t), camera, set_name=None, weights=None, lines=False, background=(0.0, 0.0, 0.25)))
                for t in times]
        img = contact_sheet(pics, [f"t = {t:.2f} s" for t in times]) if len(pics) > 1 else pics[0]
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        with atomic_output(out, force=force) as tmp:
            write_image(tmp, img)
        warnings = [str(w) for w in scene.extras.get("warnings", [])] + list(renderer.textures.warnings)
        return _result(src, out, t0, warnings=warnings)
    except Exception as e:  # noqa: BLE001
        return _result(src, out, t0, error=_failure(e))
