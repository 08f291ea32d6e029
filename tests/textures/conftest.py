"""A shared headless GL context for the animated-texture tests (skips cleanly without EGL outside CI)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def gl_context():
    from kinema.render.context import gl_available, headless_context

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no OpenGL 3.3 context through EGL: {why}")
    return headless_context()


@pytest.fixture
def renderer(gl_context):
    from kinema.render.renderer import Renderer

    r = Renderer((96, 96), ctx=gl_context, samples=0, lighting=False)
    yield r
    r.release()
