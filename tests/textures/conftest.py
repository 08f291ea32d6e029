"""GL fixtures: the renderer tests' shared headless context, and a renderer per test."""

from __future__ import annotations

import pytest
from render.conftest import gl_context  # noqa: F401 (tests/ is on sys.path: the renderer tests' session context)


@pytest.fixture
def renderer(gl_context):  # noqa: F811
    from kinema.render.renderer import Renderer

    r = Renderer((96, 96), ctx=gl_context, samples=0, lighting=False)
    yield r
    r.release()
