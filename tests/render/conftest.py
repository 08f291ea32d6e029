"""Fixtures for the renderer tests: a shared headless GL context, skipping cleanly without one."""

from __future__ import annotations

import pytest

# (The `gl` marker of every test here is applied by tests/conftest.py: a pytestmark in a
# conftest.py has no effect.)


@pytest.fixture(scope="session")
def gl_context():
    from kinema.render.context import gl_available, headless_context

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no OpenGL 3.3 context through EGL: {why}")
    return headless_context()


@pytest.fixture(scope="session")
def make_renderer(gl_context):
    """``make_renderer(size, samples=0, lighting=True, shading="vertex")``: Renderers reused per size."""
    from kinema.render.renderer import Renderer

    cache: dict = {}

    def make(size=(160, 120), samples=0, lighting=True, shading="vertex"):
        key = (tuple(size), samples)
        if key not in cache:
            cache[key] = Renderer(size, ctx=gl_context, samples=samples)
        r = cache[key]
        r.lighting = lighting
        r.shading = shading
        r.specular = False
        r.set_background_image(None)
        r.textures.search_dirs = []
        return r

    yield make
    for r in cache.values():
        r.release()
