"""The renderer: draws a :class:`~kinema.scene.Snapshot` with moderngl (OpenGL 3.3 core).

What the book's ``DrawMesh`` does, on GL: each mesh is drawn material subset by material subset
(material colours, texture), subsets whose diffuse alpha is not 1 are alpha blended and drawn after
every opaque one (back to front), with depth testing throughout. Lighting is D3D's fixed-function
model with one directional light plus ambient (see ``shaders/mesh.frag.glsl``).

Coordinates follow :mod:`kinema.conventions`: row-vector matrices are uploaded as they are,
``D3D_TO_GL_CLIP`` is appended to the D3D projection, front faces are clockwise (``front_face =
'cw'``, back faces culled like D3D's default ``D3DCULL_CCW``) and images are read top row first.

Drawables come posed in one of three ways: static (mesh vertices times ``world``), CPU-skinned
(``positions``/``normals`` given) or GPU-skinned (``bones`` palette given; the vertex shader skins).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import moderngl
import numpy as np
from numpy.typing import NDArray

from ..conventions import FRONT_FACE, gl_matrix_bytes, gl_projection
from ..cpus import usable_cpus
from ..math import mat4
from ..scene import Camera, Drawable, Material, Mesh, Snapshot, Sprite
from .context import headless_context, software_rasterizer
from .meshgpu import MeshGPU, palette_texels, world_normal_matrix
from .readback import rgba_rows_to_rgb_top_first
from .glsl import build_program
from .cull import BackgroundCull, visible_triangles_many
from .textures import TextureCache, default_anisotropy
from .animtex import AnimatedTextures

__all__ = ["Renderer", "Overlays", "LIGHT_COLOR", "SHADING"]

U8 = NDArray[np.uint8]

#: Colour of the directional light (D3DLIGHT9.Diffuse and .Specular).
LIGHT_COLOR = (1.0, 1.0, 1.0)

#: Where lighting is computed: per vertex and interpolated (D3D's fixed-function Gouraud shading,
#: the book's look, and the fast path on llvmpipe) or per pixel (smoother highlights).
SHADING = ("vertex", "pixel")


@dataclass
class Overlays:
    """Debug drawing on top of the meshes."""

    skeleton: bool = False     # Snapshot.lines (bones), drawn through the meshes
    bounds: bool = False       # axis-aligned box of each drawable, world space
    wireframe: bool = False    # triangle edges of every mesh (Drawable.wireframe draws one mesh's)
    normals: bool = False      # vertex normals as short lines
    text: bool = True          # Snapshot.text (and the window's help line) at the top left
    skeleton_color: tuple[float, float, float] | None = None
    wire_color: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 1.0)

    def toggle(self, name: str) -> bool:
        setattr(self, name, not getattr(self, name))
        return bool(getattr(self, name))


#: draws of one mesh from which its culling goes to a second thread (render/cull.py's BackgroundCull)
BACKGROUND_CULL_DRAWS = 4
_NOT_YET = np.zeros((0, 3), np.int32)  # _Item.culled until Renderer._cull has chosen the triangles


@dataclass(eq=False)
class _Item:
    """One drawable ready to draw: ``mode`` is "static", "cpu" (``data`` = posed render vertices)
    or the palette's home "ubo"/"texture" (``data`` = palette rows)."""

    d: Drawable
    g: MeshGPU
    prog: moderngl.Program
    vao: moderngl.VertexArray
    mode: str
    data: object
    morph: object | None = None  # render/morph.py's MorphFrame: bound with the item
    culled: "NDArray[np.int32] | None" = None  # mode "cpu" with Renderer.cull: this draw's triangles (render/cull.py) ...
    subsets: "list[tuple[int, int, int]] | None" = None  # ... and the subsets over them (None: the mesh's own)
    full_vao: "moderngl.VertexArray | None" = None  # the vertex array over every triangle (wireframe), when vao is culled
    pending: "tuple[BackgroundCull, int] | None" = None  # culled on the worker thread: (job, draw), until drawn


@dataclass
class FrameStats:
    draw_calls: int = 0
    triangles: int = 0
    gpu_skinned: int = 0
    cpu_skinned: int = 0
    culled: int = 0  # triangles of CPU-posed meshes dropped before drawing (Renderer.cull)
    warnings: list[str] = field(default_factory=list)


class Renderer:
    """Offscreen renderer of ``size = (width, height)`` pixels on ``ctx`` (default: headless EGL).

    ``samples`` > 0 renders multisampled and resolves before reading. ``texture_dirs`` are searched
    for texture files materials name without a ``texture_path``. ``lighting=False`` gives the book's
    default render state (lighting off): colour = diffuse × texture. ``shading`` is "vertex"
    (D3D fixed-function Gouraud, default) or "pixel". ``specular`` turns on specular highlights
    (D3D's ``SPECULARENABLE``: off by default, and the book never turns it on). Textures are trilinear
    mipmapped; ``anisotropy`` > 1 adds anisotropic filtering (sharper ground planes, slower on llvmpipe);
    ``None`` picks :func:`~kinema.render.textures.default_anisotropy` (8 on a GPU, off on llvmpipe).
    ``cull``: CPU-posed meshes (CPU skinning, cloth) lose their back faces and the triangles that
    cover no pixel centre before they are drawn (:mod:`~kinema.render.cull`: the same picture, for
    less of a software rasteriser's per-triangle work); ``None``: on a software rasteriser only.
    Four or more culled draws of one mesh (a crowd) are culled on a second thread while the first
    ones are drawn (:class:`~kinema.render.cull.BackgroundCull`).
    """

    def __init__(
        self,
        size: tuple[int, int] = (640, 480),
        *,
        ctx: moderngl.Context | None = None,
        samples: int = 0,
        texture_dirs: Iterable[str | Path] = (),
        lighting: bool = True,
        background_image: U8 | None = None,
        anisotropy: float | None = 1.0,
        shading: str = "vertex",
        specular: bool = False,
        cull: bool | None = None,
    ) -> None:
        self.ctx = ctx if ctx is not None else headless_context()
        self.samples = int(samples)
        self.lighting = lighting
        if shading not in SHADING:
            raise ValueError(f"shading must be one of {SHADING}, got {shading!r}")
        self.shading = shading
        self.specular = specular
        if anisotropy is None:  # issue #10: auto, safe on software rasterisers
            anisotropy = default_anisotropy(self.ctx)
        self.cull = software_rasterizer(self.ctx) if cull is None else bool(cull)
        self._cores = usable_cpus()
        self.morph_method = "auto"  # GPU morph targets: "auto", "streams" or "texture" (render/morph.py)
        self.textures = TextureCache(self.ctx, texture_dirs, anisotropy)
        self.animated = AnimatedTextures(self.ctx, self.textures)  # video textures, texture matrices (animtex)
        self.stats = FrameStats()
        self._meshes: "weakref.WeakKeyDictionary[Mesh, MeshGPU]" = weakref.WeakKeyDictionary()
        ctx = self.ctx
        # Bone palettes go in a uniform block when they fit (fast on llvmpipe), else in a texture.
        block = int(ctx.info.get("GL_MAX_UNIFORM_BLOCK_SIZE", 16384) or 16384)
        self.max_ubo_bones = min(block // (7 * 16), 585)
        self._programs: dict[tuple[str, str | None, int, str], moderngl.Program] = {}
        self.prog_line = build_program(ctx, "line.vert.glsl", "line.frag.glsl")
        self.prog_quad = build_program(ctx, "quad.vert.glsl", "quad.frag.glsl")
        _set(self.prog_quad, "u_texture", 0)
        self._quad_vbo = ctx.buffer(np.array([0, 0, 1, 0, 0, 1, 1, 1], np.float32).tobytes())
        self._quad_vao = ctx.vertex_array(self.prog_quad, [(self._quad_vbo, "2f", "in_corner")])
        self._line_vbo: moderngl.Buffer | None = None
        self._line_vao: moderngl.VertexArray | None = None
        self._text_cache: dict[str, tuple[tuple, moderngl.Texture, tuple[int, int]]] = {}
        self._sprite_cache: dict[int, tuple[np.ndarray, moderngl.Texture]] = {}
        self._bg_tex: moderngl.Texture | None = None
        self.set_background_image(background_image)
        self.size = (0, 0)
        self._fbo: moderngl.Framebuffer | None = None
        self._resolve: moderngl.Framebuffer | None = None
        self._attachments: list = []
        self._read_buf: np.ndarray | None = None  # RGBA readback (read)
        self._world_bytes: dict[bytes, tuple[bytes, bytes]] = {}  # world matrix -> (u_world, u_world_normal) bytes
        self._camera_cache: tuple | None = None  # (camera key, matrices): _camera_matrices
        self._material_set: dict[int, tuple[tuple, Material]] = {}  # program -> the material whose uniforms it holds this frame (_draw_subset)
        self.resize(size)

    # -- targets ----------------------------------------------------------------------------
    def resize(self, size: tuple[int, int]) -> None:
        """Make (or remake) the offscreen framebuffers for ``size``."""
        size = (int(size[0]), int(size[1]))
        if size == self.size:
            return
        for _, tex in self._sprite_cache.values():
            tex.release()
        self._sprite_cache = {}
        for a in self._attachments:
            a.release()
        ctx = self.ctx
        self.size = size
        color = ctx.renderbuffer(size, 4, samples=self.samples)
        depth = ctx.depth_renderbuffer(size, samples=self.samples)
        self._fbo = ctx.framebuffer([color], depth)
        self._attachments = [self._fbo, color, depth]
        # A colour-only framebuffer to read and blit from (a blit with depth would need the window's
        # exact depth format): the resolved multisample picture, or a view of the same colour buffer.
        if self.samples:
            rcolor = ctx.renderbuffer(size, 4)
            self._resolve = ctx.framebuffer([rcolor])
            self._attachments += [self._resolve, rcolor]
        else:
            self._resolve = ctx.framebuffer([color])
            self._attachments.append(self._resolve)

    @property
    def aspect(self) -> float:
        return self.size[0] / self.size[1]

    def set_background_image(self, image: U8 | None) -> None:
        """An image stretched over the whole background (instead of the snapshot's colour)."""
        if self._bg_tex is not None:
            self._bg_tex.release()
        self._bg_tex = None if image is None else self.textures.upload(np.asarray(image, np.uint8), mipmaps=False)

    def program(self, purpose: str = "mesh", palette: str | None = None, influences: int = 0, morph: str | None = None) -> moderngl.Program:
        """A compiled variant (made on first use, then cached): ``purpose`` "mesh" (drawing, with
        the renderer's current ``shading``) or "feedback" (transform feedback), ``palette`` None (no
        skinning), "ubo" or "texture", the skinned mesh's influence count, and ``morph`` None or a
        morph variant of :mod:`.morph` ("texture", "streams<n>")."""
        shading = self._shading_key() if purpose == "mesh" else ""
        key = (purpose, palette, influences if palette else 0, shading, morph)
        prog = self._programs.get(key)
        if prog is None:
            defines: list[str] = []
            if self.shading == "pixel" and purpose == "mesh":
                defines.append("PER_PIXEL")
            if self.specular and purpose == "mesh":
                defines.append("SPECULAR")  # else no specular varying (cheaper per triangle)
            if self.textures.anisotropy > 1.0 and purpose == "mesh":
                defines.append("FOOTPRINT_GUARD")  # bounded anisotropic lookups (mesh.frag.glsl)
            if palette is not None:
                defines += ["SKINNING", f"INFLUENCES {max(1, min(influences, 8))}"]
                if palette == "ubo":
                    defines += ["PALETTE_UBO", f"PALETTE_VEC4 {self.max_ubo_bones * 7}"]
            if morph:
                from .morph import morph_defines

                defines += morph_defines(morph)
            if purpose == "mesh":
                prog = build_program(self.ctx, "mesh.vert.glsl", "mesh.frag.glsl", defines=tuple(defines))
                _set(prog, "u_texture", 0)
                _set(prog, "u_light_color", LIGHT_COLOR)
            else:
                prog = build_program(self.ctx, "feedback.vert.glsl", defines=tuple(defines), varyings=("out_position", "out_normal"))
            _set(prog, "u_palette", 1)
            if "Palette" in prog:
                prog["Palette"].binding = 0
            self._programs[key] = prog
        return prog

    def _shading_key(self) -> str:
        return self.shading + ("+specular" if self.specular else "") + ("+guard" if self.textures.anisotropy > 1.0 else "")

    def _mesh_programs(self) -> list[moderngl.Program]:
        key = self._shading_key()
        return [p for k, p in self._programs.items() if k[0] == "mesh" and k[3] == key]

    # -- meshes -----------------------------------------------------------------------------
    def mesh_gpu(self, mesh: Mesh) -> MeshGPU:
        g = self._meshes.get(mesh)
        if g is None:
            g = MeshGPU.build(self.ctx, mesh)
            self._meshes[mesh] = g
            weakref.finalize(mesh, g.release)
        return g

    def gpu_skin(self, mesh: Mesh, bones: np.ndarray) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Skin ``mesh`` on the GPU with palette ``bones`` (B or B + 1, 4, 4) and read the result back.

        Returns model-space ``(positions, normals)`` per render vertex (``mesh.render_arrays()``
        order; ``MeshGPU.source`` maps them to file vertices). Uses transform feedback, so it runs
        the very shader code the drawing path uses.
        """
        g = self.mesh_gpu(mesh)
        if g.skin_vbo is None:
            raise ValueError(f"mesh {mesh.name!r} has no skin")
        texels = palette_texels(bones, g.n_bones)
        kind = g.palette_kind(texels, self.max_ubo_bones)
        g.upload_palette(self.ctx, texels, kind)
        g.active = None
        g.bind_palette(kind)
        out = self.ctx.buffer(reserve=g.n_render * 24)
        assert self._fbo is not None
        self._fbo.use()
        prog = self.program("feedback", kind, g.influences)
        vao = g.vao(self.ctx, prog, f"feedback-{kind}", dynamic=False, skinned=True)
        vao.transform(out, mode=moderngl.POINTS, vertices=g.n_render)
        data = np.frombuffer(out.read(), dtype=np.float32).reshape(-1, 6)
        out.release()
        return data[:, :3].copy(), data[:, 3:].copy()

    def posed_vertices(self, d: Drawable) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """World-space positions and normals of a drawable, per render vertex (for overlays)."""
        g = self.mesh_gpu(d.mesh)
        if d.positions is not None:
            p, n = g.posed_arrays(d.positions, d.normals)
        elif d.morph_weights is not None and d.mesh.n_morph_targets:  # morph (then skin) on the GPU, read back
            from .morph import gpu_morph

            p, n = gpu_morph(self, d.mesh, d.morph_weights, d.bones if g.skin_vbo is not None else None)
        elif d.bones is not None and g.skin_vbo is not None:
            p, n = self.gpu_skin(d.mesh, d.bones)
        else:
            p, n = g.bind_positions, g.bind_normals
        w = np.asarray(d.world, dtype=np.float64)
        pw = mat4.transform_points(p.astype(np.float64), w)
        nw = n.astype(np.float64) @ world_normal_matrix(w)
        ln = np.linalg.norm(nw, axis=1, keepdims=True)
        nw = np.divide(nw, ln, out=np.zeros_like(nw), where=ln > 0)
        return pw.astype(np.float32), nw.astype(np.float32)

    # -- drawing ----------------------------------------------------------------------------
    def render(
        self,
        snapshot: Snapshot,
        overlays: Overlays | None = None,
        *,
        extra_text: str = "",
        wrap_text: bool = True,
    ) -> None:
        """Draw ``snapshot`` into the offscreen framebuffer (read it with :meth:`read`)."""
        ov = overlays if overlays is not None else Overlays()
        ctx = self.ctx
        assert self._fbo is not None
        stats = self.stats = FrameStats()
        self._material_set.clear()  # (uniforms are set again each frame: materials may have changed)
        self.animated.new_frame()  # video textures update once per frame (kinema.render.animtex)
        self._fbo.use()
        ctx.viewport = (0, 0, *self.size)
        bg = tuple(float(c) for c in snapshot.background[:3])
        self._fbo.clear(*bg, 1.0, depth=1.0)
        if self._bg_tex is not None:
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
            self._draw_quad(self._bg_tex, (-1.0, 1.0, 1.0, -1.0))

        cam = snapshot.camera
        view, view_proj, vp_bytes = self._camera_matrices(cam)
        eye = tuple(float(v) for v in cam.eye)
        light = np.asarray(snapshot.light_direction, dtype=np.float64)
        light = tuple(float(v) for v in light / max(np.linalg.norm(light), 1e-12))
        prepared = [self._prepare(d, stats, view_proj) for d in snapshot.drawables]  # compiles variants first
        self._cull([it for it in prepared if it is not None and it.culled is _NOT_YET], view_proj, stats)
        for p in self._mesh_programs():
            p["u_view_proj"].write(vp_bytes)
            _set(p, "u_eye", eye)
            _set(p, "u_light_dir", light)
            _set(p, "u_ambient", tuple(float(c) for c in snapshot.ambient[:3]))
            _set(p, "u_lighting", bool(self.lighting))
            _set(p, "u_specular_enable", bool(self.specular))
            _set(p, "u_flat", False)
            _set(p, "u_depth_bias", 0.0)

        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.disable(moderngl.BLEND)
        ctx.front_face = FRONT_FACE
        ctx.cull_face = "back"
        ctx.depth_func = "<"

        transparent: list[tuple[float, tuple, int, int, int, Material]] = []
        for item in prepared:
            if item is None:
                continue
            d, g = item.d, item.g
            mats = d.mesh.material_list()
            if item.pending is not None:
                self._collect(item, stats)
            for mi, first, count in (item.subsets if item.subsets is not None else g.subsets):
                if count == 0:  # (every triangle of this subset culled)
                    continue
                mat = mats[mi] if mi < len(mats) else mats[-1]
                if blended(mat):
                    depth = float((mat4.transform_points(g.bind_positions.mean(0, keepdims=True).astype(np.float64), d.world) @ view[:3, 2] + view[3, 2])[0])
                    transparent.append((depth, item, mi, first, count, mat))
                    continue
                self._draw_subset(item, mat, first, count, stats, mi)
        if transparent:
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            for depth, item, mi, first, count, mat in sorted(transparent, key=lambda t: -t[0]):
                self._draw_subset(item, mat, first, count, stats, mi)
            ctx.disable(moderngl.BLEND)

        # Particles (kinema.render.particles, ch. 12): after the meshes, depth-tested against them.
        if snapshot.particles:
            if getattr(self, "_particles", None) is None:
                from .particles import ParticleRenderer
                self._particles = ParticleRenderer(ctx)
            stats.draw_calls += self._particles.draw(snapshot.particles, view, cam.projection(self.aspect), view_proj, self.size, (cam.near, cam.far), self._fbo)
            ctx.enable(moderngl.DEPTH_TEST)

        # Overlays
        wire_items = [it for it in prepared if it is not None and (ov.wireframe or it.d.wireframe)]
        if wire_items:
            ctx.wireframe = True
            for it in wire_items:
                prog = it.prog
                self._activate(it)
                _set(prog, "u_flat", True)
                _set(prog, "u_flat_color", tuple(float(c) for c in ov.wire_color))
                _set(prog, "u_depth_bias", 2e-4)
                self._set_world(prog, it.d.world)
                (it.full_vao if it.full_vao is not None else it.vao).render(moderngl.TRIANGLES)
                stats.draw_calls += 1
                _set(prog, "u_flat", False)
                _set(prog, "u_depth_bias", 0.0)
            ctx.wireframe = False

        segments: list[np.ndarray] = []
        colors: list[np.ndarray] = []
        if ov.bounds or ov.normals:
            diag = max(_scene_diagonal(self, prepared), 1e-6)
            for item in prepared:
                if item is None:
                    continue
                pw, nw = self.posed_vertices(item.d)
                if not len(pw):
                    continue
                if ov.bounds:
                    segments.append(_box_segments(pw.min(0), pw.max(0)))
                    colors.append(np.tile([0.1, 1.0, 0.3, 1.0], (12, 1)))
                if ov.normals:
                    step = max(1, len(pw) // 4000)
                    a = pw[::step]
                    b = a + nw[::step] * (0.04 * diag)
                    segments.append(np.stack([a, b], axis=1))
                    colors.append(np.tile([1.0, 0.3, 1.0, 1.0], (len(a), 1)))
        if snapshot.guides is not None and len(snapshot.guides):
            g = np.asarray(snapshot.guides, dtype=np.float32).reshape(-1, 2, 3)
            segments.append(g)
            colors.append(np.tile([*snapshot.guide_color[:3], 1.0], (len(g), 1)))
        if segments:
            ctx.enable(moderngl.DEPTH_TEST)
            self._draw_lines(np.concatenate(segments), np.concatenate(colors), vp_bytes)
        if ov.skeleton and snapshot.lines is not None and len(snapshot.lines):
            ctx.disable(moderngl.DEPTH_TEST)
            lc = ov.skeleton_color or snapshot.line_color
            lines = np.asarray(snapshot.lines, dtype=np.float32).reshape(-1, 2, 3)
            self._draw_lines(lines, np.tile([*lc[:3], 1.0], (len(lines), 1)), vp_bytes)
        for sprite in snapshot.sprites:
            self._draw_sprite(sprite)
        if ov.text and snapshot.text:
            self._draw_text(snapshot.text, True, "top")
        if extra_text:
            self._draw_text(extra_text, wrap_text, "bottom")
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        if self.samples:
            ctx.copy_framebuffer(self._resolve, self._fbo)
        stats.warnings = list(self.textures.warnings)

    def _camera_matrices(self, cam: Camera) -> tuple[np.ndarray, np.ndarray, bytes]:
        """``(view, view @ GL projection, its bytes)``, remembered while the camera and size stay
        (a look-at costs NumPy ~0.1-0.3 ms; most frames reuse the last one's)."""
        key = None
        if type(cam) is Camera:  # a subclass may compute its matrices differently: no cache
            key = (np.asarray(cam.eye, np.float64).tobytes(), np.asarray(cam.target, np.float64).tobytes(),
                   np.asarray(cam.up, np.float64).tobytes(), float(cam.fov_y), float(cam.near), float(cam.far), self.size)
            if self._camera_cache is not None and self._camera_cache[0] == key:
                return self._camera_cache[1]
        view = cam.view()
        view_proj = view @ gl_projection(cam.projection(self.aspect))
        mats = (view, view_proj, gl_matrix_bytes(view_proj))
        if key is not None:
            self._camera_cache = (key, mats)
        return mats

    def _prepare(self, d: Drawable, stats: FrameStats, view_proj: np.ndarray | None = None) -> "_Item | None":
        """What drawing ``d`` needs: its program, vertex array and this frame's posed data (not
        uploaded yet: several drawables may share one mesh's buffers, see :meth:`_activate`);
        with :attr:`cull` and ``view_proj``, a CPU-posed mesh's triangles that can make a pixel."""
        mesh = d.mesh
        if mesh.n_vertices == 0 or mesh.n_triangles == 0:
            return None
        g = self.mesh_gpu(mesh)
        if d.positions is not None:
            rp, rn = g.posed_arrays(d.positions, d.normals)
            if g.dynamic_vbo is None or g.dynamic_vbo.size != rp.nbytes:
                g.upload_posed(self.ctx, rp, rn)  # creates the buffers the vertex array needs
                g.active = None
            prog = self.program()
            vao = g.vao(self.ctx, prog, f"mesh-{self._shading_key()}", dynamic=True, skinned=False)
            stats.cpu_skinned += 1
            if self.cull and view_proj is not None and g.draw_triangles is not None:  # triangles chosen in _cull
                cvao = g.vao(self.ctx, prog, f"mesh-{self._shading_key()}", dynamic=True, skinned=False, culled=True)
                return _Item(d, g, prog, cvao, "cpu", (rp, rn), culled=_NOT_YET, full_vao=vao)
            return _Item(d, g, prog, vao, "cpu", (rp, rn))
        if d.morph_weights is not None and mesh.n_morph_targets:  # GPU morph, then skinning (render/morph.py)
            from .morph import prepare_morph

            return prepare_morph(self, d, g, stats)
        if d.bones is not None and g.skin_vbo is not None:
            texels = palette_texels(d.bones, g.n_bones)
            kind = g.palette_kind(texels, self.max_ubo_bones)
            prog = self.program("mesh", kind, g.influences)
            vao = g.vao(self.ctx, prog, f"mesh-{self._shading_key()}-{kind}", dynamic=False, skinned=True)
            stats.gpu_skinned += 1
            return _Item(d, g, prog, vao, kind, texels)
        prog = self.program()
        vao = g.vao(self.ctx, prog, f"mesh-{self._shading_key()}", dynamic=False, skinned=False)
        return _Item(d, g, prog, vao, "static", None)

    def _cull(self, items: list["_Item"], view_proj: np.ndarray, stats: FrameStats) -> None:
        """The triangles of CPU-posed ``items`` that can make a pixel (:mod:`.cull`); the draws of
        one mesh (a crowd) in one call, over every core."""
        groups: dict[int, list[_Item]] = {}
        for it in items:
            groups.setdefault(id(it.g), []).append(it)
        size, centres = self.size, self.samples == 0
        for group in groups.values():
            g = group[0].g
            assert g.draw_triangles is not None
            pos = np.stack([it.data[0] for it in group])  # type: ignore[index]
            mats = np.stack([np.asarray(it.d.world, np.float64) for it in group]) @ view_proj
            if g.culled_host is None or len(g.culled_host) < len(group):  # (kept for the next frames: no new pages each frame)
                g.culled_host = np.empty((len(group), len(g.draw_triangles), 3), np.int32)
            if len(group) >= BACKGROUND_CULL_DRAWS and self._cores > 1:
                # a crowd: culled on a second thread in draw order, while the draws already culled are drawn
                job = BackgroundCull(pos, mats, g.draw_triangles, g.subsets, size, pixel_centres=centres, out=g.culled_host)
                for k, it in enumerate(group):
                    it.pending = (job, k)
                continue
            tris, subs = visible_triangles_many(pos, mats, g.draw_triangles, g.subsets, size, pixel_centres=centres, out=g.culled_host)
            for k, it in enumerate(group):
                it.subsets = subs[k]
                last = subs[k][-1] if subs[k] else (0, 0, 0)
                it.culled = tris[k, : (last[1] + last[2]) // 3]
            stats.culled += sum(len(g.draw_triangles) - len(it.culled) for it in group)  # type: ignore[arg-type]

    def _collect(self, item: "_Item", stats: FrameStats) -> None:
        """``item``'s culled triangles from the worker thread, waiting for them if need be."""
        assert item.pending is not None and item.g.draw_triangles is not None
        job, k = item.pending
        item.pending = None
        item.culled, item.subsets = job.wait(k)
        stats.culled += len(item.g.draw_triangles) - len(item.culled)

    def _activate(self, item: "_Item") -> None:
        """Put ``item``'s posed data in its mesh's buffers (unless they hold it already) and bind it."""
        g = item.g
        if item.morph is not None:  # morph weights of this drawable (render/morph.py)
            item.morph.bind(item.prog)  # type: ignore[attr-defined]
        if item.mode == "static":
            return
        if g.active is None or g.active() is not item:
            if item.mode == "cpu":
                g.upload_posed(self.ctx, *item.data)
                if item.culled is not None:
                    g.upload_culled(self.ctx, item.culled)
            else:
                g.upload_palette(self.ctx, item.data, item.mode)
            g.active = weakref.ref(item)  # weak: the cached buffers must not keep the frame's mesh alive
        if item.mode != "cpu":
            g.bind_palette(item.mode)

    def _set_world(self, prog: moderngl.Program, world: np.ndarray) -> None:
        w = np.asarray(world, dtype=np.float64)
        key = w.tobytes()
        cached = self._world_bytes.get(key)  # a crowd's worlds repeat frame after frame
        if cached is None:
            if len(self._world_bytes) > 4096:
                self._world_bytes.clear()
            cached = self._world_bytes[key] = (gl_matrix_bytes(w), gl_matrix_bytes(world_normal_matrix(w)))
        prog["u_world"].write(cached[0])
        _write(prog, "u_world_normal", cached[1])

    def _draw_subset(self, item: "_Item", mat: Material, first: int, count: int, stats: FrameStats, mi: int = -1) -> None:
        # World matrix and posed data are set per subset: transparent subsets come after other meshes.
        d, g, prog, vao = item.d, item.g, item.prog, item.vao
        self._activate(item)
        self._set_world(prog, d.world)
        # -- animated textures (kinema.render.animtex): texture matrix, video / per-frame image --
        tex_matrix = self.animated.matrix_bytes(d, mi)
        tex = self.animated.texture(d, mi, mat) if g.uv_vbo is not None else None
        if tex is None:
            tex = self.textures.get(mat) if g.uv_vbo is not None or mat.image is not None else None
        textured = tex is not None and g.uv_vbo is not None
        if textured:
            tex.use(0)  # type: ignore[union-attr]
        # The material's uniforms, unless this program has them already this frame (a crowd
        # draws one material a hundred times: ~20 us of uniform writes a draw saved).
        key = (id(mat), textured, tex_matrix, g.color_vbo is not None)
        held = self._material_set.get(prog.glo)
        if held is None or held[0] != key:
            self._material_set[prog.glo] = (key, mat)  # (the material held: its id stays its own this frame)
            _set(prog, "u_vertex_color", g.color_vbo is not None)
            _write(prog, "u_tex_matrix", tex_matrix)
            _set(prog, "u_textured", textured)
            diffuse = tuple(float(c) for c in mat.diffuse)
            if not blended(mat):
                diffuse = diffuse[:3] + (1.0,)
            _set(prog, "u_diffuse", diffuse)
            _set(prog, "u_specular", tuple(float(c) for c in mat.specular))
            _set(prog, "u_power", float(mat.power))
            _set(prog, "u_emissive", tuple(float(c) for c in mat.emissive))
        vao.render(moderngl.TRIANGLES, vertices=count, first=first)
        stats.draw_calls += 1
        stats.triangles += count // 3

    def _draw_lines(self, segments: np.ndarray, colors: np.ndarray, vp_bytes: bytes) -> None:
        seg = np.asarray(segments, dtype=np.float32).reshape(-1, 2, 3)
        col = np.repeat(np.asarray(colors, dtype=np.float32).reshape(-1, 4), 2, axis=0)
        data = np.ascontiguousarray(np.concatenate([seg.reshape(-1, 3), col], axis=1)).tobytes()
        if self._line_vbo is None or self._line_vbo.size < len(data):
            if self._line_vbo is not None:
                self._line_vbo.release()
                assert self._line_vao is not None
                self._line_vao.release()
            self._line_vbo = self.ctx.buffer(reserve=max(len(data), 1 << 16), dynamic=True)
            self._line_vao = self.ctx.vertex_array(self.prog_line, [(self._line_vbo, "3f 4f", "in_position", "in_color")])
        self._line_vbo.write(data)
        self.prog_line["u_view_proj"].write(vp_bytes)
        assert self._line_vao is not None
        self._line_vao.render(moderngl.LINES, vertices=len(seg) * 2)
        self.stats.draw_calls += 1

    def _draw_quad(self, tex: moderngl.Texture, rect: tuple[float, float, float, float]) -> None:
        tex.use(0)
        self.prog_quad["u_rect"].value = rect
        self._quad_vao.render(moderngl.TRIANGLE_STRIP)

    def _draw_sprite(self, sprite: Sprite) -> None:
        """A 2-D image at pixel ``(x, y)`` from the top left, alpha-blended (cached per image)."""
        key = id(sprite.image)
        cached = self._sprite_cache.get(key)
        if cached is None or cached[0] is not sprite.image:
            tex = self.textures.upload(np.asarray(sprite.image), mipmaps=False)
            tex.repeat_x = tex.repeat_y = False
            cached = self._sprite_cache[key] = (sprite.image, tex)
            if len(self._sprite_cache) > 16:  # forget the oldest
                old = next(iter(self._sprite_cache))
                self._sprite_cache.pop(old)[1].release()
        tex = cached[1]
        h, w = sprite.image.shape[:2]
        W, H = self.size
        x0, y0 = float(sprite.x), float(sprite.y)
        x1, y1 = x0 + w * sprite.scale, y0 + h * sprite.scale
        rect = (-1 + 2 * x0 / W, 1 - 2 * y0 / H, -1 + 2 * x1 / W, 1 - 2 * y1 / H)
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._draw_quad(tex, rect)
        self.ctx.disable(moderngl.BLEND)

    def _draw_text(self, text: str, wrap: bool = True, anchor: str = "top") -> None:
        """Text in a translucent box at the top left (the snapshot's) or bottom left (the window's)."""
        from .text import text_image

        scale = 2 if self.size[1] >= 900 else 1
        key = (text, scale, wrap, self.size[0])
        cached = self._text_cache.get(anchor)
        if cached is None or cached[0] != key:
            if cached is not None:
                cached[1].release()
            img = text_image(text, max_width=self.size[0] - 8, scale=scale, wrap=wrap)
            tex = self.textures.upload(img, mipmaps=False)
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            cached = self._text_cache[anchor] = (key, tex, (img.shape[1], img.shape[0]))
        _, tex, (w, h) = cached
        W, H = self.size
        x0 = 4
        y0 = 4 if anchor == "top" else max(0, H - 4 - h)
        rect = (-1 + 2 * x0 / W, 1 - 2 * y0 / H, -1 + 2 * (x0 + w) / W, 1 - 2 * (y0 + h) / H)
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._draw_quad(tex, rect)
        self.ctx.disable(moderngl.BLEND)

    # -- output -----------------------------------------------------------------------------
    def read(self, alpha: bool = False) -> U8:
        """The last rendered picture, ``(H, W, 3|4)`` uint8, top row first."""
        assert self._resolve is not None
        # RGBA is what llvmpipe copies fastest (RGB costs it a per-pixel conversion, ~0.5 ms at
        # 640x480); one compiled pass flips the rows and drops alpha (render/readback.py).
        w, h = self.size
        if self._read_buf is None or self._read_buf.size != w * h * 4:
            self._read_buf = np.empty(w * h * 4, np.uint8)
        self._resolve.read_into(self._read_buf, components=4)
        if alpha:
            return self._read_buf.reshape(h, w, 4)[::-1].copy()
        return rgba_rows_to_rgb_top_first(self._read_buf, w, h)

    def render_image(self, snapshot: Snapshot, overlays: Overlays | None = None, *, alpha: bool = False) -> U8:
        """:meth:`render` then :meth:`read`."""
        self.render(snapshot, overlays)
        return self.read(alpha)

    def blit_to(self, target: moderngl.Framebuffer) -> None:
        """Copy the last picture to another framebuffer of the same size (a window's screen)."""
        assert self._resolve is not None
        self.ctx.copy_framebuffer(target, self._resolve)

    def release(self) -> None:
        if getattr(self, "_particles", None) is not None:  # kinema.render.particles (ch. 12)
            self._particles.release()
            self._particles = None
        for g in list(self._meshes.values()):
            g.release()
        self._meshes = weakref.WeakKeyDictionary()
        for _, tex in self._sprite_cache.values():
            tex.release()
        self._sprite_cache = {}
        for a in self._attachments:
            a.release()
        self._attachments = []
        self.animated.release()  # video decoders and their textures
        self.size = (0, 0)


def blended(mat: Material) -> bool:
    """Alpha blended: diffuse alpha strictly between 0 and 1 (the book's rule is alpha != 1).

    Alpha 0 is drawn opaque: many exporters (DirectX SDK media among them) write 0 for "not
    set", and those models would vanish with alpha blending; the D3D samples never blend them.
    """
    a = float(mat.diffuse[3])
    return 0.0 < a < 1.0


def _set(prog: moderngl.Program, name: str, value) -> None:
    try:
        prog[name].value = value
    except KeyError:  # optimised out of this variant
        pass


def _write(prog: moderngl.Program, name: str, data: bytes) -> None:
    try:
        prog[name].write(data)
    except KeyError:
        pass


def _box_segments(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], np.float32)
    edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
    return np.stack([np.stack([c[a], c[b]]) for a, b in edges])


def _scene_diagonal(r: Renderer, prepared) -> float:
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for item in prepared:
        if item is None:
            continue
        d, g = item.d, item.g
        p = mat4.transform_points(g.bind_positions.astype(np.float64), d.world)
        lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    return float(np.linalg.norm(hi - lo)) if np.all(np.isfinite(lo)) else 1.0
