"""kinema.render: everything that touches OpenGL (the only package importing moderngl/pyglet).

* :class:`Renderer` draws a :class:`~kinema.scene.Snapshot` offscreen (EGL, Mesa llvmpipe on any
  machine) or for a window; GPU skinning lives in its shaders (``Renderer.gpu_skin`` reads it back).
* :mod:`.camera`: automatic framing and orbit/pan/zoom controllers.
* :mod:`.video`: MP4 (H.264 through PyAV), animated GIF, PNG, contact sheets.
* :mod:`.window`: the real-time viewer (pyglet), used by ``kinema view`` and ``kinema demo``.
* :mod:`.demo_runner`: runs any :class:`~kinema.demos.Demo` in a window or headless.

Names are imported lazily so ``import kinema.render.camera`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "Renderer", "Overlays", "GLUnavailable", "headless_context", "gl_available",
    "ScenePlayer", "auto_camera", "OrbitCamera", "parse_camera",
    "write_video", "write_image", "contact_sheet", "VideoWriter",
]

_WHERE = {
    "Renderer": "renderer", "Overlays": "renderer",
    "GLUnavailable": "context", "headless_context": "context", "gl_available": "context",
    "ScenePlayer": "player",
    "auto_camera": "camera", "OrbitCamera": "camera", "parse_camera": "camera",
    "write_video": "video", "write_image": "video", "contact_sheet": "video", "VideoWriter": "video",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module 'kinema.render' has no attribute {name!r}")
