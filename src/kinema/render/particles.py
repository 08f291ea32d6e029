"""Drawing :class:`~kinema.scene.ParticleBatch` es: the book's three ways, on OpenGL 3.3.

``"cpu"``        Method A: each particle's 4 corners built on the CPU from the view matrix
                 (``pos ± size/2 · right ± size/2 · up``, right/up = rows 0/1 of ``inverse(view)``),
                 drawn batched with Method C's index buffer (one draw, not one per particle).
``"points"``     Method B: point sprites, ``gl_PointSize = size · P₁₁ · H / (2 w)`` (the
                 perspective size the book's ``POINTSCALE_A = 1`` lacks). Sprites larger than the
                 driver's point-size limit fall back to instancing, as the book advises.
``"instanced"``  Method C: one record per particle, the quad built in the vertex shader
                 (``Particle.vsh``), one instanced draw.

All three share one fragment shader: colour × texture, the book's alpha test (alpha < 8/255 is
discarded), the black colour key (applied to the image on upload, like D3DX's ``ColorKey``) and an
optional soft-depth fade against the scene's depth. ``"alpha"`` batches are sorted back to front
and blended over; ``"additive"`` ones add ``src · alpha`` (the demo's ``ONE, ONE`` for opaque
texels) without writing depth, so they need no sorting.
"""

from __future__ import annotations

import moderngl
import numba
import numpy as np
from numpy.typing import NDArray

from ..conventions import gl_matrix_bytes
from ..particles.book import ALPHA_REF, color_key
from ..scene import ParticleBatch
from .glsl import build_program

__all__ = ["ParticleRenderer", "METHODS", "billboard_axes", "instance_records", "cpu_quads", "point_scale"]

METHODS = ("instanced", "points", "cpu")
BLENDS = ("alpha", "additive")
F32 = NDArray[np.float32]


def instance_records(batch: ParticleBatch, order: NDArray[np.intp] | None = None) -> F32:
    """``(N, 9)`` float32 rows ``center xyz, size, rgba, rotation`` (36 bytes per particle)."""
    p = np.asarray(batch.positions, np.float32)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"particle positions must be (N, 3), got {p.shape}")
    n = len(p)
    for name, value, shape in (("sizes", batch.sizes, (n,)), ("colors", batch.colors, (n, 4)), ("rotations", batch.rotations, (n,))):
        if value is not None:
            try:
                np.broadcast_to(np.asarray(value), shape)
            except ValueError:
                raise ValueError(f"particle {name} must broadcast to {shape}, got {np.shape(value)}") from None
    out = np.empty((n, 9), np.float32)
    sel = slice(None) if order is None else order
    out[:, 0:3] = p[sel]
    out[:, 3] = np.broadcast_to(np.asarray(batch.sizes, np.float32), (n,))[sel]
    out[:, 4:8] = np.broadcast_to(np.asarray(batch.colors, np.float32), (n, 4))[sel]
    out[:, 8] = 0.0 if batch.rotations is None else np.broadcast_to(np.asarray(batch.rotations, np.float32), (n,))[sel]
    return out


@numba.njit(cache=True, nogil=True)
def _quads_kernel(rec, right, up, out):  # pragma: no cover - compiled
    # out: (N*4, 9) position xyz, rgba, uv -- corners TL, TR, BL, BR like the book's strip.
    cx = (-0.5, 0.5, -0.5, 0.5)
    cy = (0.5, 0.5, -0.5, -0.5)
    for i in range(rec.shape[0]):
        s = rec[i, 3]
        c = np.cos(rec[i, 8])
        sn = np.sin(rec[i, 8])
        for k in range(4):
            ox = cx[k] * s
            oy = cy[k] * s
            rx = c * ox - sn * oy
            ry = sn * ox + c * oy
            r = 4 * i + k
            for a in range(3):
                out[r, a] = rec[i, a] + rx * right[a] + ry * up[a]
            for a in range(4):
                out[r, 3 + a] = rec[i, 4 + a]
            out[r, 7] = cx[k] + 0.5
            out[r, 8] = 0.5 - cy[k]


def billboard_axes(view: NDArray[np.float64], axis=None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The world directions of a particle's x and y: the camera's right and up (rows 0 and 1 of
    ``inverse(view)``, = columns 0 and 1 of an orthonormal view), or, for an ``axis``, that axis as
    up and the camera's right made perpendicular to it (a cylindrical billboard)."""
    inv = np.linalg.inv(np.asarray(view, np.float64))
    right = inv[0, :3] / np.linalg.norm(inv[0, :3])
    up = inv[1, :3] / np.linalg.norm(inv[1, :3])
    if axis is None:
        return right, up
    a = np.asarray(axis, np.float64)
    if a.shape != (3,) or not np.linalg.norm(a) > 0:
        raise ValueError(f"billboard axis must be a non-zero 3-vector, got {axis!r}")
    a = a / np.linalg.norm(a)
    r = right - (right @ a) * a
    if np.linalg.norm(r) < 1e-6:  # right along the axis (camera rolled 90°): use the camera's up
        r = up - (up @ a) * a
    return r / np.linalg.norm(r), a


def cpu_quads(records: F32, view: NDArray[np.float64], axis=None) -> F32:
    """Method A's corners for every record: ``(4N, 9)`` rows ``position, rgba, uv`` (see
    :func:`billboard_axes` for the directions of the corners)."""
    right, up = billboard_axes(view, axis)
    out = np.empty((len(records) * 4, 9), np.float32)
    _quads_kernel(np.ascontiguousarray(records, np.float32), right.astype(np.float32), up.astype(np.float32), out)
    return out


def point_scale(projection: NDArray[np.float64], viewport_height: int) -> float:
    """Pixels per world unit at view depth 1: ``P₁₁ · H / 2`` (divide by the depth ``w``)."""
    return float(projection[1, 1]) * viewport_height / 2.0


class ParticleRenderer:
    """Draws particle batches into the currently bound framebuffer (depth-tested against it)."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.programs = {m: build_program(ctx, "particle.vert.glsl", "particle.frag.glsl", defines=(m.upper(),)) for m in METHODS}
        for p in self.programs.values():
            _set(p, "u_texture", 0)
            _set(p, "u_depth", 1)
        self._corner = ctx.buffer(np.array([[-0.5, 0.5], [0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]], np.float32).tobytes())
        self._vbo: moderngl.Buffer | None = None
        self._ibo: moderngl.Buffer | None = None
        self._ibo_quads = 0
        self._vaos: dict[str, moderngl.VertexArray] = {}
        self._textures: dict[tuple[int, bool], tuple[object, moderngl.Texture]] = {}
        self._white = ctx.texture((1, 1), 4, b"\xff\xff\xff\xff")
        self._depth_fbo: moderngl.Framebuffer | None = None
        self._depth_tex: moderngl.Texture | None = None
        self._depth_parts: list = []
        lo, hi = ctx.info.get("GL_POINT_SIZE_RANGE", (1.0, 1.0))
        self.max_point_size = float(hi)
        self.draw_calls = 0
        self.fallbacks = 0

    # -- resources ----------------------------------------------------------------------------
    def _buffer(self, nbytes: int) -> moderngl.Buffer:
        if self._vbo is None or self._vbo.size < nbytes:
            if self._vbo is not None:
                self._vbo.release()
                for v in self._vaos.values():
                    v.release()
                self._vaos = {}
            self._vbo = self.ctx.buffer(reserve=max(nbytes, 1 << 16), dynamic=True)
        return self._vbo

    def _vao(self, method: str, quads: int = 0) -> moderngl.VertexArray:
        if method == "cpu" and quads > self._ibo_quads:
            if self._ibo is not None:
                self._ibo.release()
            self._ibo_quads = max(quads, 1024, 2 * self._ibo_quads)
            base = (np.arange(self._ibo_quads, dtype=np.uint32) * 4)[:, None]
            # The book's order [0,1,2,3,2,1]; culling is off for particles, so winding does not matter.
            self._ibo = self.ctx.buffer((base + np.array([0, 1, 2, 3, 2, 1], np.uint32)).ravel().tobytes())
            v = self._vaos.pop("cpu", None)
            if v is not None:
                v.release()
        vao = self._vaos.get(method)
        if vao is None:
            prog, vbo = self.programs[method], self._vbo
            if method == "cpu":
                vao = self.ctx.vertex_array(prog, [(vbo, "3f 4f 2f", "in_position", "in_color", "in_uv")], self._ibo, index_element_size=4)
            elif method == "points":
                vao = self.ctx.vertex_array(prog, [(vbo, "3f 1f 4f 1f", "in_center", "in_size", "in_color", "in_rotation")])
            else:
                vao = self.ctx.vertex_array(prog, [
                    (self._corner, "2f", "in_corner"),
                    (vbo, "3f 1f 4f 1f/i", "in_center", "in_size", "in_color", "in_rotation"),
                ])
            self._vaos[method] = vao
        return vao

    def texture(self, batch: ParticleBatch) -> moderngl.Texture:
        """The batch's image as a texture (colour-keyed when asked), cached per image object."""
        if batch.image is None:
            return self._white
        key = (id(batch.image), bool(batch.color_key))
        hit = self._textures.get(key)
        if hit is None or hit[0] is not batch.image:
            img = np.asarray(batch.image, np.uint8)
            rgba = color_key(img) if batch.color_key else _rgba(img)
            tex = self.ctx.texture((rgba.shape[1], rgba.shape[0]), 4, np.ascontiguousarray(rgba).tobytes())
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            if hit is not None:
                hit[1].release()
            if len(self._textures) > 64:
                old = next(iter(self._textures))
                self._textures.pop(old)[1].release()
            hit = self._textures[key] = (batch.image, tex)
        return hit[1]

    def capture_depth(self, source: moderngl.Framebuffer, size: tuple[int, int]) -> None:
        """Copy ``source``'s depth into a texture for soft particles (before they are drawn)."""
        if self._depth_tex is None or self._depth_tex.size != tuple(size):
            for a in self._depth_parts:
                a.release()
            self._depth_tex = self.ctx.depth_texture(size)
            color = self.ctx.renderbuffer(size, 4)
            self._depth_fbo = self.ctx.framebuffer([color], self._depth_tex)
            self._depth_parts = [self._depth_fbo, color, self._depth_tex]
        assert self._depth_fbo is not None
        self.ctx.copy_framebuffer(self._depth_fbo, source)
        source.use()

    # -- drawing ------------------------------------------------------------------------------
    def draw(
        self, batches: list[ParticleBatch], view: NDArray[np.float64], projection: NDArray[np.float64],
        gl_view_proj: NDArray[np.float64], viewport: tuple[int, int], near_far: tuple[float, float],
        framebuffer: moderngl.Framebuffer | None = None,
    ) -> int:
        """Draw ``batches`` (in order) with the D3D ``view``/``projection`` (and the GL clip matrix
        ``gl_view_proj = view @ gl_projection(projection)``) into the bound framebuffer; returns the
        number of draw calls. ``framebuffer`` (the bound one) is needed for soft depth."""
        ctx = self.ctx
        self.draw_calls = 0
        if not batches:
            return 0
        for b in batches:
            if b.method not in METHODS:
                raise ValueError(f"particle method must be one of {METHODS}, got {b.method!r}")
            if b.blend not in BLENDS:
                raise ValueError(f"particle blend must be one of {BLENDS}, got {b.blend!r}")
        view = np.asarray(view, np.float64)
        scale = point_scale(projection, viewport[1])
        vp = gl_matrix_bytes(gl_view_proj)
        soft = any(b.soft_depth > 0 for b in batches) and framebuffer is not None
        if soft:
            self.capture_depth(framebuffer, viewport)
            assert self._depth_tex is not None
            self._depth_tex.use(1)
        for p in self.programs.values():
            p["u_view_proj"].write(vp)
            _set(p, "u_point_scale", scale)
            _set(p, "u_alpha_ref", ALPHA_REF / 255.0)
            _set(p, "u_near_far", (float(near_far[0]), float(near_far[1])))
        ctx.enable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        ctx.disable(moderngl.CULL_FACE)
        for b in batches:
            n = int(np.shape(b.positions)[0])
            if n == 0:
                continue
            order = None
            if b.blend == "alpha":
                # Back to front: largest view depth first.
                z = np.asarray(b.positions, np.float64).reshape(-1, 3) @ view[:3, 2] + view[3, 2]
                order = np.argsort(-z, kind="stable")
            rec = instance_records(b, order)
            method = b.method
            right, up = billboard_axes(view, b.axis)
            if method == "points" and b.axis is not None:
                method = "instanced"  # point sprites always face the screen
            if method == "points":
                w = rec[:, :3] @ view[:3, 2].astype(np.float32) + np.float32(view[3, 2])  # view depth = clip w
                if float((rec[:, 3] * scale / np.maximum(w, 1e-6)).max()) * 1.4143 > self.max_point_size:
                    method = "instanced"  # the book's MaxPointSize rule: sprites too big for the driver
                    self.fallbacks += 1
            prog = self.programs[method]
            _set(prog, "u_right", tuple(float(x) for x in right))
            _set(prog, "u_up", tuple(float(x) for x in up))
            self.texture(b).use(0)
            _set(prog, "u_textured", b.image is not None)
            _set(prog, "u_soft_depth", float(b.soft_depth) if soft else 0.0)
            if b.blend == "additive":
                ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE
                ctx.depth_mask = False
            else:
                ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
                ctx.depth_mask = True
            if method == "cpu":
                data = cpu_quads(rec, view, b.axis)
                self._buffer(data.nbytes).write(data)
                self._vao("cpu", n).render(moderngl.TRIANGLES, vertices=6 * n)
            elif method == "points":
                self._buffer(rec.nbytes).write(rec)
                self._vao("points").render(moderngl.POINTS, vertices=n)
            else:
                self._buffer(rec.nbytes).write(rec)
                self._vao("instanced").render(moderngl.TRIANGLE_STRIP, vertices=4, instances=n)
            self.draw_calls += 1
        ctx.depth_mask = True
        ctx.disable(moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        return self.draw_calls

    def release(self) -> None:
        for v in self._vaos.values():
            v.release()
        self._vaos = {}
        for b in (self._vbo, self._ibo, self._corner, self._white):
            if b is not None:
                b.release()
        for _, t in self._textures.values():
            t.release()
        for a in self._depth_parts:
            a.release()


def _rgba(img: NDArray[np.uint8]) -> NDArray[np.uint8]:
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"particle image must be (H, W, 3|4) uint8, got {img.shape}")
    if img.shape[2] == 4:
        return img
    return np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)


def _set(prog: moderngl.Program, name: str, value) -> None:
    try:
        prog[name].value = value
    except KeyError:  # optimised out of this variant
        pass
