"""Animated textures on the GL side: video files as textures, per-frame images, texture matrices.

:class:`AnimatedTextures` (``Renderer.animated``) is shared by every mesh and material a renderer
draws. Players tell it the time once per frame with :meth:`~AnimatedTextures.at` (offline: the
frame's time, exact frames; the window: its clock -- the audio position while a sound plays --
never waiting for the decoder). Then, per material:

* a material whose texture file is a video (``.avi``, ``.mp4``, ...; ``kinema render --texture
  NAME=VIDEO.mp4`` sets one) shows the frame for that time: one :class:`VideoTexture` (one decoder
  thread) per file however many materials use it, released when no material uses it any more;
* ``Drawable.texture_images[i]`` replaces material ``i``'s texture for that frame;
* ``Drawable.texture_matrices[i]`` is material ``i``'s 3x3 D3D texture matrix (kinema.math.texmat).

Uploads go to the texture not drawn from in the previous frame (two per video: double
buffering, so the GL thread never writes a texture the GPU may still be reading). On a GPU,
yuv420p video (H.264, VP9, ... nearly all) is uploaded as its planes (half the bytes of RGBA) and
turned into RGBA by a shader pass (:class:`YuvConverter`); on a software rasteriser, and for other
pixel formats, FFmpeg converts to RGBA on the decoder thread (measured on llvmpipe: 0.2 ms a
640x360 frame against 6 ms for the shader pass).
"""

from __future__ import annotations

import os
import weakref
from pathlib import Path
from typing import Any

import moderngl
import numpy as np

from ..errors import InputError
from ..scene import Drawable, Material
from .textures import TextureCache, find_texture
from .videodecode import VideoDecoder, is_video_file

__all__ = ["VideoTexture", "AnimatedTextures", "YuvConverter", "yuv_matrix", "software_gl", "IDENTITY3"]

IDENTITY3 = np.eye(3, dtype=np.float32).tobytes()


# BT.601 / BT.709 (Y'CbCr -> R'G'B'), for limited (16..235 / 16..240) and full range.
_KR_KB = {1: (0.2126, 0.0722)}  # AVCOL_SPC_BT709; anything else is read as BT.601 (FFmpeg's default)


def yuv_matrix(colorspace: int, full_range: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(M, offset)`` with ``rgb = M @ (yuv - offset)`` for 8-bit normalised ``yuv``."""
    kr, kb = _KR_KB.get(colorspace, (0.299, 0.114))
    kg = 1.0 - kr - kb
    m = np.array([[1.0, 0.0, 2 * (1 - kr)],
                  [1.0, -2 * (1 - kb) * kb / kg, -2 * (1 - kr) * kr / kg],
                  [1.0, 2 * (1 - kb), 0.0]])
    if full_range:
        return m, np.array([0.0, 128.0, 128.0]) / 255.0
    return m * np.array([255 / 219, 255 / 224, 255 / 224]), np.array([16.0, 128.0, 128.0]) / 255.0


def software_gl(ctx: moderngl.Context) -> bool:
    """True on a software rasteriser (llvmpipe, softpipe, swrast): there the CPU's SIMD colour
    conversion (FFmpeg) is ~30x cheaper than a fragment pass, so video frames come as RGBA."""
    name = str(ctx.info.get("GL_RENDERER", "")).lower()
    return any(s in name for s in ("llvmpipe", "softpipe", "swrast", "software"))


class YuvConverter:
    """Turns yuv420p planes into an RGBA texture on the GPU (one pass into the texture's framebuffer);
    saves the CPU colour conversion and uploads half the bytes of RGBA."""

    def __init__(self, ctx: moderngl.Context) -> None:
        from .glsl import build_program

        self.ctx = ctx
        self.prog = build_program(ctx, "yuv.vert.glsl", "yuv.frag.glsl")
        for i, name in enumerate(("u_y", "u_u", "u_v")):
            self.prog[name].value = 5 + i
        # both windings, so the pass draws whatever culling the renderer has on
        quad = np.array([0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1], np.float32)
        self.vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "2f", "in_corner")])
        self._planes: dict[tuple[int, int], list[moderngl.Texture]] = {}
        self._fbos: dict[int, moderngl.Framebuffer] = {}

    def convert(self, planes: np.ndarray, target: moderngl.Texture, colorspace: int, full_range: bool) -> None:
        ctx = self.ctx
        w, h = target.size
        key = (w, h)
        pts = self._planes.get(key)
        if pts is None:
            pts = self._planes[key] = [ctx.texture(s, 1, alignment=1) for s in ((w, h), (w // 2, h // 2), (w // 2, h // 2))]
            for t in pts:
                t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        flat = np.ascontiguousarray(planes).reshape(-1)  # PyAV packs Y, U, V one after another
        n, q = w * h, (w // 2) * (h // 2)
        pts[0].write(flat[:n])
        pts[1].write(flat[n:n + q])
        pts[2].write(flat[n + q:n + 2 * q])
        fbo = self._fbos.get(target.glo)
        if fbo is None:
            fbo = self._fbos[target.glo] = ctx.framebuffer(color_attachments=[target])
        m, off = yuv_matrix(colorspace, full_range)
        self.prog["u_yuv_to_rgb"].write(np.ascontiguousarray(m.T, dtype=np.float32).tobytes())  # GLSL is column-major
        self.prog["u_offset"].value = tuple(float(x) for x in off)
        prev, viewport, wire = ctx.fbo, ctx.viewport, ctx.wireframe  # may run in the middle of a frame: restore
        try:
            ctx.wireframe = False
            fbo.use()
            ctx.viewport = (0, 0, w, h)
            for i, t in enumerate(pts):
                t.use(5 + i)
            self.vao.render(moderngl.TRIANGLES)
        finally:
            try:
                prev.use()
            except AttributeError:  # the framebuffer bound before was released: nothing to go back to
                pass
            ctx.viewport = viewport
            ctx.wireframe = wire

    def forget(self, target: moderngl.Texture) -> None:
        fbo = self._fbos.pop(target.glo, None)
        if fbo is not None:
            fbo.release()

    def release(self) -> None:
        for ts in self._planes.values():
            for t in ts:
                t.release()
        for f in self._fbos.values():
            f.release()
        self._planes, self._fbos = {}, {}
        self.vao.release()
        self.vbo.release()
        self.prog.release()


class VideoTexture:
    """A video file as a GL texture with the book's ``cAnimatedTexture`` controls.

    Video time is the manager's time (the clock's: a frame rendered at t shows the video at t,
    whenever it was loaded); :meth:`stop` holds the frame, :meth:`play` resumes there, :meth:`goto`
    jumps, :meth:`restart` is ``goto(0)`` (the book's ``Load`` starts playing at once: ``restart()``
    after loading does that). Looping files wrap (the book's default ``EndOfAnimation``).
    """

    def __init__(self, ctx: moderngl.Context, path: str | os.PathLike[str], *, loop: bool = True, now: float = 0.0,
                 threads: int = 0, converter: YuvConverter | None = None, gpu_yuv: bool | None = None) -> None:
        if gpu_yuv is None:
            gpu_yuv = not software_gl(ctx)
        self._own_converter = converter is None and gpu_yuv
        self.converter = converter if converter is not None or not gpu_yuv else YuvConverter(ctx)
        self.decoder = VideoDecoder(path, loop=loop, threads=threads, yuv=gpu_yuv)
        self.path = self.decoder.path
        w, h = self.decoder.info.width, self.decoder.info.height
        self._tex = [ctx.texture((w, h), 4) for _ in range(2)]
        for t in self._tex:
            t.repeat_x = t.repeat_y = True
            t.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._front = 0
        self.index = -1          # frame in the front texture
        self.uploads = 0
        self.now = float(now)
        self._origin = 0.0  # manager time at video time 0: the clock's time is the video's (restart() to begin now)
        self._held: float | None = None
        self._stamp = -1

    # -- controls (cAnimatedTexture) --------------------------------------------------------
    @property
    def playing(self) -> bool:
        return self._held is None

    def video_time(self, t: float | None = None) -> float:
        t = self.now if t is None else t
        return self._held if self._held is not None else t - self._origin

    def stop(self) -> None:
        if self._held is None:
            self._held = self.video_time()

    def play(self) -> None:
        if self._held is not None:
            self._origin = self.now - self._held
            self._held = None

    def goto(self, seconds: float) -> None:
        if self._held is not None:
            self._held = float(seconds)
        else:
            self._origin = self.now - float(seconds)

    def restart(self) -> None:
        self.goto(0.0)

    # -- per frame --------------------------------------------------------------------------
    def update(self, t: float, *, wait: bool) -> moderngl.Texture:
        """The texture showing the frame for manager time ``t``."""
        self.now = float(t)
        first = self.index < 0
        fr = self.decoder.get(self.decoder.frame_for(self.video_time()), wait=wait or first)
        if fr is not None and fr.index != self.index:
            back = 1 - self._front
            if fr.format == "yuv420p":
                assert self.converter is not None
                self.converter.convert(fr.image, self._tex[back], fr.colorspace, fr.full_range)
            else:
                self._tex[back].write(fr.image)
            self._front = back
            self.index = fr.index
            self.uploads += 1
        return self._tex[self._front]

    @property
    def texture(self) -> moderngl.Texture:
        return self._tex[self._front]

    def release(self) -> None:
        self.decoder.close()
        for t in self._tex:
            if self.converter is not None:
                self.converter.forget(t)
            t.release()
        self._tex = []
        if self._own_converter and self.converter is not None:
            self.converter.release()


class AnimatedTextures:
    """The per-renderer manager (see the module docstring)."""

    def __init__(self, ctx: moderngl.Context, cache: TextureCache) -> None:
        self.ctx = ctx
        self.cache = cache
        self.time = 0.0
        self.sync = True
        self.frame = 0
        self.idle_frames = 120  # a video not drawn for this many frames is released (made again if drawn)
        self.videos: dict[Path, VideoTexture] = {}
        self._users: dict[Path, "weakref.WeakSet[Material]"] = {}
        self._video_of: "weakref.WeakKeyDictionary[Material, Path | None]" = weakref.WeakKeyDictionary()
        self._images: dict[tuple[int, int], tuple[Any, moderngl.Texture]] = {}
        self._reported: set[str] = set()
        self._converter: YuvConverter | None = None

    @property
    def warnings(self) -> list[str]:
        return self.cache.warnings

    def at(self, t: float, *, sync: bool | None = None) -> None:
        """The time of the frames drawn from now on; ``sync`` waits for exact video frames (offline)."""
        self.time = float(t)
        if sync is not None:
            self.sync = bool(sync)

    def new_frame(self) -> None:
        """Called by the renderer as each frame begins: videos update once per frame; unused ones go."""
        self.frame += 1
        self._sweep()

    # -- videos ---------------------------------------------------------------------------
    def video_path(self, mat: Material) -> Path | None:
        """The video file ``mat`` shows, or None (cached per material)."""
        if mat in self._video_of:
            return self._video_of[mat]
        path: Path | None = None
        if mat.texture_path is not None and is_video_file(mat.texture_path):
            path = Path(mat.texture_path)
        elif mat.texture and is_video_file(mat.texture):
            path = find_texture(mat.texture, self.cache.search_dirs)
        self._video_of[mat] = path.resolve() if path is not None else None
        return self._video_of[mat]

    def video(self, path: str | os.PathLike[str], *, loop: bool = True) -> VideoTexture:
        """The (shared) video texture of ``path``, made on first use."""
        key = Path(path).resolve()
        vt = self.videos.get(key)
        if vt is None:
            if self._converter is None and not software_gl(self.ctx):
                self._converter = YuvConverter(self.ctx)
            vt = self.videos[key] = VideoTexture(self.ctx, key, loop=loop, now=self.time, converter=self._converter,
                                                 gpu_yuv=self._converter is not None)
            self._users.setdefault(key, weakref.WeakSet())
        return vt

    def _video_texture(self, mat: Material) -> moderngl.Texture | None:
        path = self.video_path(mat)
        if path is None:
            return None
        try:
            vt = self.video(path)
        except InputError as e:
            if str(e) not in self._reported:
                self._reported.add(str(e))
                self.cache.warnings.append(f"video texture: {e}")
            self._video_of[mat] = None
            return None
        self._users[path].add(mat)
        if vt._stamp != self.frame:  # once per frame, however many materials share it
            vt._stamp = self.frame
            vt.update(self.time, wait=self.sync)
            err = vt.decoder.error
            if not err and vt.decoder.late:
                err = f"{path}: a video frame was not decoded within 10 s; a nearby frame was shown"
            if err and err not in self._reported:
                self._reported.add(err)
                self.cache.warnings.append(err)
        return vt.texture

    def _sweep(self) -> None:
        """Release videos no live material uses any more, or not drawn for ``idle_frames`` frames."""
        for path, vt in list(self.videos.items()):
            if vt._stamp < 0:
                continue  # made but not drawn yet
            if not len(self._users.get(path, ())) or self.frame - vt._stamp > self.idle_frames:
                self.videos.pop(path).release()
                self._users.pop(path, None)

    # -- per-drawable images ----------------------------------------------------------------
    def _image_texture(self, d: Drawable, mi: int, image: np.ndarray) -> moderngl.Texture:
        key = (id(d.mesh), mi)
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] not in (3, 4) or img.dtype != np.uint8:
            raise InputError(f"Drawable.texture_images[{mi}] must be (H, W, 3|4) uint8, got {img.shape} {img.dtype}")
        old = self._images.get(key)
        h, w, c = img.shape
        if old is not None and old[0] is image:  # the same array object again: already uploaded
            return old[1]
        if c == 3:  # RGBA uploads ~15x faster than RGB on llvmpipe, more than paying for the copy
            img = np.concatenate([img, np.full((h, w, 1), 255, np.uint8)], axis=2)
        if old is not None and old[1].size == (w, h):
            old[1].write(np.ascontiguousarray(img))
            self._images[key] = (image, old[1])
            return old[1]
        if old is not None:
            old[1].release()
        tex = self.ctx.texture((w, h), 4, np.ascontiguousarray(img).tobytes())
        tex.repeat_x = tex.repeat_y = True
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._images[key] = (image, tex)
        return tex

    # -- what the renderer asks -------------------------------------------------------------
    def texture(self, d: Drawable, mi: int, mat: Material) -> moderngl.Texture | None:
        """The animated texture of material ``mi`` of ``d`` this frame, or None (use the static one)."""
        if d.texture_images and mi in d.texture_images:
            return self._image_texture(d, mi, d.texture_images[mi])
        return self._video_texture(mat)

    @staticmethod
    def matrix_bytes(d: Drawable, mi: int) -> bytes:
        """Material ``mi``'s 3x3 texture matrix as the shader reads it (row-major, as stored)."""
        if not d.texture_matrices or mi not in d.texture_matrices:
            return IDENTITY3
        m = np.asarray(d.texture_matrices[mi], dtype=np.float32)
        if m.shape != (3, 3):
            raise InputError(f"Drawable.texture_matrices[{mi}] must be 3x3, got {m.shape}")
        return np.ascontiguousarray(m).tobytes()

    def release(self) -> None:
        for vt in self.videos.values():
            vt.release()
        self.videos.clear()
        self._users.clear()
        for _, tex in self._images.values():
            tex.release()
        self._images.clear()
        if self._converter is not None:
            self._converter.release()
            self._converter = None
