"""GLSL sources under ``kinema/render/shaders/*.glsl`` (GLSL 330 core): loading, ``#include``, defines."""

from __future__ import annotations

import functools
import re
from importlib import resources

import moderngl

__all__ = ["source", "build_program"]

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.MULTILINE)


@functools.lru_cache(maxsize=None)
def _read(name: str) -> str:
    return resources.files(__package__).joinpath("shaders", name).read_text(encoding="utf-8")


def source(name: str, defines: tuple[str, ...] = ()) -> str:
    """Shader text with ``#include "file"`` expanded and ``#define``s inserted after ``#version``."""
    text = _INCLUDE.sub(lambda m: _read(m.group(1)), _read(name))
    if defines:
        head, _, rest = text.partition("\n")
        if not head.startswith("#version"):
            head, rest = "#version 330 core", text
        text = head + "\n" + "".join(f"#define {d}\n" for d in defines) + rest
    return text


def build_program(
    ctx: moderngl.Context, vertex: str, fragment: str | None = None, *, defines: tuple[str, ...] = (),
    varyings: tuple[str, ...] = (),
) -> moderngl.Program:
    """Compile ``vertex`` (+ ``fragment``) from the packaged files."""
    kwargs: dict = {"vertex_shader": source(vertex, defines)}
    if fragment is not None:
        kwargs["fragment_shader"] = source(fragment, defines)
    if varyings:
        kwargs["varyings"] = list(varyings)
    return ctx.program(**kwargs)
