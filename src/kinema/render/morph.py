"""Morph targets on the GPU: the vertex shader adds the weighted deltas before skinning.

Two ways (``shaders/morph.glsl``), chosen per drawable and frame by :attr:`Renderer.morph_method`:

* ``"streams"`` -- the book's chapter 8 and 10 shaders: the active targets' deltas are extra
  vertex streams (one buffer per target, made on first use), weights a ``vec4`` uniform; up to
  :data:`STREAM_LIMIT` active targets (the two of a key-framed segment, the book's four blend
  channels);
* ``"texture"`` -- any number of targets: all deltas in RGB32F textures indexed by
  ``gl_VertexID``, the active ``(target, weight)`` pairs in a small texture;
* ``"auto"`` (default) -- streams for up to four active targets, the texture beyond.

Deltas are uploaded once per mesh, in render-vertex order (``Mesh.render_arrays().source`` maps
them from file vertices, so vertex splitting never misaligns base and targets). Per frame only
the active weights change. :func:`gpu_morph` reads the morphed (and skinned) vertices back by
transform feedback, running the same shader code, for tests against the CPU path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import Drawable, Mesh
from .meshgpu import MeshGPU, palette_texels

if TYPE_CHECKING:
    from .renderer import FrameStats, Renderer, _Item

__all__ = ["METHODS", "STREAM_LIMIT", "MorphGPU", "MorphFrame", "active_targets", "prepare_morph", "gpu_morph", "morph_defines"]

METHODS = ("auto", "streams", "texture")
#: most active targets the stream shader takes (16 vertex attributes: base 4 + skin 4 + 2 x 4)
STREAM_LIMIT = 4
#: texels per row of the delta textures
TEXTURE_WIDTH = 4096
F32 = NDArray[np.float32]
_UNIT_P, _UNIT_N, _UNIT_ACTIVE = 2, 3, 4


def active_targets(weights: ArrayLike) -> tuple[NDArray[np.int64], F32]:
    """Indices and weights of the non-zero morph weights."""
    w = np.asarray(weights, dtype=np.float32).reshape(-1)
    idx = np.flatnonzero(w)
    return idx, w[idx]


def morph_defines(variant: str | None) -> tuple[str, ...]:
    """Shader defines of a variant ``"texture"`` or ``"streams<n>"``."""
    if not variant:
        return ()
    if variant == "texture":
        return ("MORPH_TEXTURE",)
    return (f"MORPH_STREAMS {int(variant[len('streams'):])}",)


@dataclass(eq=False)
class MorphGPU:
    """One mesh's morph deltas on the GPU (per render vertex), made on first use."""

    n_targets: int
    n_render: int
    deltas: F32
    ndeltas: F32
    tex_p: moderngl.Texture | None = None
    tex_n: moderngl.Texture | None = None
    tex_active: moderngl.Texture | None = None
    width: int = TEXTURE_WIDTH
    streams: dict[int, tuple[moderngl.Buffer, moderngl.Buffer]] = field(default_factory=dict)

    @classmethod
    def build(cls, mesh: Mesh, g: MeshGPU) -> "MorphGPU":
        assert mesh.morph_deltas is not None
        src = g.source
        d = np.ascontiguousarray(mesh.morph_deltas[:, src], dtype=np.float32)
        nd = mesh.morph_normal_deltas
        n = np.ascontiguousarray(nd[:, src], dtype=np.float32) if nd is not None else np.zeros_like(d)
        return cls(mesh.n_morph_targets, g.n_render, d, n)

    def textures(self, ctx: moderngl.Context) -> None:
        if self.tex_p is not None:
            return
        limit = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 8192) or 8192)
        self.width = min(TEXTURE_WIDTH, limit)
        total = self.n_targets * self.n_render
        rows = max(1, -(-total // self.width))
        if rows > limit:
            raise ValueError(f"{self.n_targets} morph targets x {self.n_render} vertices need {rows} texture rows; the GPU allows {limit}")
        for attr, data in (("tex_p", self.deltas), ("tex_n", self.ndeltas)):
            flat = np.zeros((rows * self.width, 3), np.float32)
            flat[:total] = data.reshape(-1, 3)
            tex = ctx.texture((self.width, rows), 3, flat.tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            setattr(self, attr, tex)
        self.tex_active = ctx.texture((max(self.n_targets, 1), 1), 2, dtype="f4")
        self.tex_active.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def stream(self, ctx: moderngl.Context, target: int) -> tuple[moderngl.Buffer, moderngl.Buffer]:
        if target not in self.streams:
            self.streams[target] = (ctx.buffer(self.deltas[target].tobytes()), ctx.buffer(self.ndeltas[target].tobytes()))
        return self.streams[target]

    def release(self) -> None:
        for t in (self.tex_p, self.tex_n, self.tex_active):
            if t is not None:
                t.release()
        for a, b in self.streams.values():
            a.release()
            b.release()
        self.streams.clear()


@dataclass(eq=False)
class MorphFrame:
    """What one drawable's morph needs this frame: the variant, its streams or active list."""

    gpu: MorphGPU
    variant: str
    targets: NDArray[np.int64]
    weights: F32

    @property
    def vao_key(self) -> str:
        if self.variant == "texture":
            return "morph-texture"
        return "morph-" + "-".join(str(int(t)) for t in self.targets)

    def content(self, ctx: moderngl.Context) -> list:
        if self.variant == "texture":
            return []
        out = []
        for k, t in enumerate(self.targets):
            bp, bn = self.gpu.stream(ctx, int(t))
            out += [(bp, "3f", f"in_morph_dp{k}"), (bn, "3f", f"in_morph_dn{k}")]
        return out

    def bind(self, prog: moderngl.Program) -> None:
        from .renderer import _set

        if self.variant == "texture":
            g = self.gpu
            assert g.tex_p is not None and g.tex_n is not None and g.tex_active is not None
            pairs = np.zeros((max(g.n_targets, 1), 2), np.float32)
            pairs[: len(self.targets), 0] = self.targets
            pairs[: len(self.targets), 1] = self.weights
            g.tex_active.write(pairs.tobytes())
            g.tex_p.use(_UNIT_P)
            g.tex_n.use(_UNIT_N)
            g.tex_active.use(_UNIT_ACTIVE)
            _set(prog, "u_morph_deltas", _UNIT_P)
            _set(prog, "u_morph_ndeltas", _UNIT_N)
            _set(prog, "u_morph_active", _UNIT_ACTIVE)
            _set(prog, "u_morph_count", len(self.targets))
            _set(prog, "u_morph_vertices", g.n_render)
            _set(prog, "u_morph_width", g.width)
        else:
            w = np.zeros(4, np.float32)
            w[: len(self.weights)] = self.weights
            _set(prog, "u_morph_weights", tuple(float(x) for x in w))


def _morph_gpu(mesh: Mesh, g: MeshGPU) -> MorphGPU:
    if g.morph is None:
        g.morph = MorphGPU.build(mesh, g)
    assert isinstance(g.morph, MorphGPU)
    return g.morph


def morph_frame(renderer: "Renderer", mesh: Mesh, g: MeshGPU, weights: ArrayLike, method: str | None = None) -> MorphFrame | None:
    """The frame's morph for ``weights`` (``None`` when every weight is 0: nothing to add)."""
    method = method or getattr(renderer, "morph_method", "auto")
    if method not in METHODS:
        raise ValueError(f"morph method must be one of {METHODS}, got {method!r}")
    w = np.asarray(weights, dtype=np.float32).reshape(-1)
    if len(w) != mesh.n_morph_targets:
        raise ValueError(f"mesh {mesh.name!r}: {len(w)} morph weights for {mesh.n_morph_targets} targets")
    idx, aw = active_targets(w)
    if len(idx) == 0:
        return None
    mg = _morph_gpu(mesh, g)
    if method != "texture" and len(idx) <= STREAM_LIMIT:
        return MorphFrame(mg, f"streams{len(idx)}", idx, aw)
    mg.textures(renderer.ctx)
    return MorphFrame(mg, "texture", idx, aw)


def prepare_morph(renderer: "Renderer", d: Drawable, g: MeshGPU, stats: "FrameStats") -> "_Item":
    """The renderer's draw item for a GPU-morphed (then GPU-skinned, with ``bones``) drawable."""
    from .renderer import _Item

    assert d.morph_weights is not None
    mf = morph_frame(renderer, d.mesh, g, d.morph_weights)
    variant = mf.variant if mf is not None else None
    key = f"mesh-{renderer._shading_key()}" + (f"-{mf.vao_key}" if mf is not None else "")
    extra = mf.content(renderer.ctx) if mf is not None else []
    if d.bones is not None and g.skin_vbo is not None:
        texels = palette_texels(d.bones, g.n_bones)
        kind = g.palette_kind(texels, renderer.max_ubo_bones)
        prog = renderer.program("mesh", kind, g.influences, morph=variant)
        vao = g.vao(renderer.ctx, prog, f"{key}-{kind}", dynamic=False, skinned=True, extra=extra)
        stats.gpu_skinned += 1
        return _Item(d, g, prog, vao, kind, texels, morph=mf)
    prog = renderer.program("mesh", morph=variant)
    vao = g.vao(renderer.ctx, prog, key, dynamic=False, skinned=False, extra=extra)
    return _Item(d, g, prog, vao, "static", None, morph=mf)


def gpu_morph(renderer: "Renderer", mesh: Mesh, weights: ArrayLike, bones: ArrayLike | None = None,
              method: str = "texture") -> tuple[F32, F32]:
    """Morph (then skin, with a ``bones`` palette) ``mesh`` on the GPU and read the result back.

    Returns model-space ``(positions, normals)`` per render vertex (``mesh.render_arrays()``
    order), by transform feedback through ``feedback.vert.glsl``.
    """
    g = renderer.mesh_gpu(mesh)
    mf = morph_frame(renderer, mesh, g, weights, method)
    variant = mf.variant if mf is not None else "texture"
    if mf is None:  # all weights zero: the texture path with no active target
        mg = _morph_gpu(mesh, g)
        mg.textures(renderer.ctx)
        mf = MorphFrame(mg, "texture", np.zeros(0, np.int64), np.zeros(0, np.float32))
    kind = None
    if bones is not None:
        if g.skin_vbo is None:
            raise ValueError(f"mesh {mesh.name!r} has no skin")
        texels = palette_texels(np.asarray(bones, dtype=np.float64), g.n_bones)
        kind = g.palette_kind(texels, renderer.max_ubo_bones)
        g.upload_palette(renderer.ctx, texels, kind)
        g.active = None
        g.bind_palette(kind)
    prog = renderer.program("feedback", kind, g.influences, morph=variant)
    vao = g.vao(renderer.ctx, prog, f"feedback-{variant}-{mf.vao_key}-{kind}", dynamic=False, skinned=bones is not None,
                extra=mf.content(renderer.ctx))
    mf.bind(prog)
    out = renderer.ctx.buffer(reserve=g.n_render * 24)
    assert renderer._fbo is not None
    renderer._fbo.use()
    vao.transform(out, mode=moderngl.POINTS, vertices=g.n_render)
    data = np.frombuffer(out.read(), dtype=np.float32).reshape(-1, 6)
    out.release()
    return data[:, :3].copy(), data[:, 3:].copy()
