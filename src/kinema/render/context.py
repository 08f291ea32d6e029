"""OpenGL contexts for kinema: a headless EGL one, or the one a window made current.

Headless rendering always asks for ``backend='egl'`` (Mesa's llvmpipe provides it on any Linux
machine; the default GLX backend needs an X display). A standalone EGL context has no default
framebuffer, so everything here draws into framebuffer objects the renderer creates.
"""

from __future__ import annotations

import functools
import os

import moderngl

from ..errors import KinemaError

__all__ = ["GLUnavailable", "headless_context", "gl_available", "describe", "software_rasterizer", "SOFTWARE_RENDERERS"]

#: GL_RENDERER names of CPU rasterisers (Mesa's llvmpipe/softpipe/swrast, lavapipe, SwiftShader).
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "lavapipe", "swiftshader")

REQUIRE = 330


class GLUnavailable(KinemaError, RuntimeError):
    """No OpenGL 3.3 core context could be made (no EGL/Mesa, or a broken driver)."""


@functools.lru_cache(maxsize=1)
def _cached_headless() -> moderngl.Context:
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=REQUIRE)
    except Exception as e:  # glcontext raises plain Exceptions with the EGL reason
        raise GLUnavailable(
            f"no headless OpenGL {REQUIRE // 100}.{REQUIRE % 100 // 10} context through EGL ({e}); "
            "install Mesa (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None
    # Without a bound framebuffer some drivers reject draws and transform feedback.
    fbo = ctx.simple_framebuffer((4, 4))
    fbo.use()
    ctx.extra = {"dummy_fbo": fbo}
    return ctx


def headless_context() -> moderngl.Context:
    """The process's shared headless (EGL) context, created on first use."""
    if os.environ.get("KINEMA_NO_GL"):
        raise GLUnavailable("OpenGL disabled by KINEMA_NO_GL")
    return _cached_headless()


def gl_available() -> tuple[bool, str]:
    """``(True, renderer name)`` or ``(False, why not)``: for tests that skip without GL."""
    try:
        ctx = headless_context()
    except GLUnavailable as e:
        return False, str(e)
    return True, describe(ctx)


def describe(ctx: moderngl.Context) -> str:
    """``'llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6'``."""
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')}, OpenGL {info.get('GL_VERSION', '?')}"


def software_rasterizer(ctx: moderngl.Context) -> bool:
    """Whether ``ctx`` draws on the CPU (:data:`SOFTWARE_RENDERERS`): the renderer's defaults
    (anisotropic filtering off, triangles culled on the CPU) follow it."""
    name = str(ctx.info.get("GL_RENDERER", "")).lower()
    return any(s in name for s in SOFTWARE_RENDERERS)
