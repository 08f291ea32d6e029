"""The book's particle code as numbers: vertex layouts, quad corners, billboards, index buffers,
batching, the demo's smoke timer, ducking rule and helicopter path (chapter 12, CD ``Particles``).

These are the reference the drawing paths in :mod:`kinema.render.particles` and the demos are
tested against. Matrices are D3D row-vector left-handed (``p' = p @ M``), like all of kinema.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "QUAD_VERTEX", "POINT_VERTEX", "SHADER_VERTEX", "ALPHA_REF", "quad_corners", "quad_uvs",
    "billboard_matrix", "billboard_corners", "shader_corners", "index_buffer", "batches",
    "color_key", "alpha_test", "blend_additive", "blend_book", "SmokeTimer", "ducking",
    "chopper_step", "accel_from_book", "PARTICLE_TYPES", "TEXTURES",
]

F64 = NDArray[np.float64]

#: Method A's vertex: position, D3DCOLOR diffuse (ARGB), uv -- 24 bytes.
QUAD_VERTEX = np.dtype([("pos", "<f4", 3), ("diffuse", "<u4"), ("uv", "<f4", 2)])
#: Method B's point-sprite vertex: position, point size, diffuse -- 20 bytes.
POINT_VERTEX = np.dtype([("pos", "<f4", 3), ("psize", "<f4"), ("diffuse", "<u4")])
#: Method C's shader vertex: centre, corner offset, diffuse, uv -- 32 bytes at offsets 0/12/20/24.
SHADER_VERTEX = np.dtype([("pos", "<f4", 3), ("offset", "<f4", 2), ("diffuse", "<u4"), ("uv", "<f4", 2)])

#: D3DRS_ALPHAREF of the demos, with ALPHAFUNC GREATEREQUAL: texels with alpha < 8/255 are discarded.
ALPHA_REF = 8

#: The CD demo's particle types, in texture order, and their texture files.
PARTICLE_TYPES = ("SMOKE", "TREE1", "TREE2", "TREE3", "PEOPLE1", "PEOPLE2")
TEXTURES = ("Particle_Smoke.bmp", "Particle_Tree1.dds", "Particle_Tree2.dds", "Particle_Tree3.dds",
            "Particle_People1.bmp", "Particle_People2.bmp")


def quad_corners(size: float, height: float | None = None) -> F64:
    """The 4 strip corners of a particle of ``size`` (full width; ``height`` for rectangles):
    top-left, top-right, bottom-left, bottom-right at ``±size/2`` (the CD; the listing's ``±Size`` is a bug)."""
    hw = size / 2
    hh = (size if height is None else height) / 2
    return np.array([[-hw, hh, 0.0], [hw, hh, 0.0], [-hw, -hh, 0.0], [hw, -hh, 0.0]])


def quad_uvs() -> F64:
    return np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])


def billboard_matrix(view: ArrayLike, pos: ArrayLike) -> F64:
    """Method A's world matrix: ``inverse(view)`` with its translation replaced by ``pos``."""
    w = np.linalg.inv(np.asarray(view, np.float64))
    w[3, :3] = pos
    return w


def billboard_corners(view: ArrayLike, pos: ArrayLike, size: float) -> F64:
    """World corners of one particle through :func:`billboard_matrix` (Method A)."""
    c = np.concatenate([quad_corners(size), np.ones((4, 1))], axis=1)
    return (c @ billboard_matrix(view, pos))[:, :3]


def shader_corners(view: ArrayLike, pos: ArrayLike, size: float) -> F64:
    """World corners as ``Particle.vsh`` builds them: ``pos + off.x·c4 + off.y·c5`` with c4, c5 the
    normalised first two columns of the view matrix (camera right and up)."""
    v = np.asarray(view, np.float64)
    right = v[:3, 0] / np.linalg.norm(v[:3, 0])
    up = v[:3, 1] / np.linalg.norm(v[:3, 1])
    off = quad_corners(size)[:, :2]
    return np.asarray(pos, np.float64) + off[:, :1] * right + off[:, 1:2] * up


def index_buffer(n: int, dtype=np.uint16) -> NDArray:
    """Method C's triangle-list indices: ``[4i, 4i+1, 4i+2, 4i+3, 4i+2, 4i+1]`` per particle."""
    if dtype == np.uint16 and 4 * n > 65536:
        raise ValueError(f"{n} particles need {4 * n} vertices: more than 16-bit indices reach")
    base = (np.arange(n, dtype=np.int64) * 4)[:, None]
    return (base + np.array([0, 1, 2, 3, 2, 1])).astype(dtype).ravel()


def batches(kinds: ArrayLike, n_types: int, per_buffer: int = 32) -> list[tuple[int, int]]:
    """The CD's draw calls: for each type in order, ``ceil(count / per_buffer)`` draws of
    ``(type, particles)`` (types without particles draw nothing)."""
    k = np.asarray(kinds, np.int64)
    out: list[tuple[int, int]] = []
    for t in range(n_types):
        c = int((k == t).sum())
        while c > 0:
            out.append((t, min(c, per_buffer)))
            c -= per_buffer
    return out


def color_key(image: ArrayLike, key: tuple[int, int, int] = (0, 0, 0)) -> NDArray[np.uint8]:
    """D3DX's colour key on load: texels exactly ``key`` (opaque black for the book) get alpha 0;
    every other texel keeps its alpha (255 for BMPs). Returns a new ``(H, W, 4)`` uint8 image."""
    img = np.asarray(image, np.uint8)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"image must be (H, W, 3|4) uint8, got {img.shape}")
    out = np.empty(img.shape[:2] + (4,), np.uint8)
    out[..., :3] = img[..., :3]
    out[..., 3] = img[..., 3] if img.shape[2] == 4 else 255
    hit = np.all(img[..., :3] == np.asarray(key, np.uint8), axis=2)
    if img.shape[2] == 4:
        hit &= img[..., 3] == 255
    out[hit, 3] = 0
    return out


def alpha_test(alpha_u8: ArrayLike, ref: int = ALPHA_REF) -> NDArray[np.bool_]:
    """Kept by ``ALPHAFUNC = GREATEREQUAL`` against ``ALPHAREF``."""
    return np.asarray(alpha_u8) >= ref


def blend_additive(dst: ArrayLike, src: ArrayLike) -> F64:
    """``SRCBLEND = ONE, DESTBLEND = ONE`` (the demo's smoke), clamped to 1."""
    return np.minimum(np.asarray(dst, np.float64) + np.asarray(src, np.float64), 1.0)


def blend_book(dst: ArrayLike, src: ArrayLike) -> F64:
    """The text's ``SRCBLEND = SRCCOLOR, DESTBLEND = DESTCOLOR``: ``src² + dst²`` (not additive)."""
    s, d = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    return np.minimum(s * s + d * d, 1.0)


@dataclass
class SmokeTimer:
    """``HandleSmoke``'s static timer: adds the elapsed ms; past ``interval_ms`` it resets to 0 and
    one puff is emitted (so 16 ms frames give a puff every 80 ms, not 66)."""

    interval_ms: float = 66.0
    timer: float = 0.0

    def update(self, elapsed_ms: float) -> bool:
        self.timer += elapsed_ms
        if self.timer > self.interval_ms:
            self.timer = 0.0
            return True
        return False


def ducking(person_xz: ArrayLike, chopper_xz: ArrayLike, radius: float = 40.0) -> NDArray[np.bool_]:
    """``HandleDucking``: a person ducks when the xz squared distance is below ``radius²``."""
    d = np.asarray(person_xz, np.float64) - np.asarray(chopper_xz, np.float64)
    return (d**2).sum(axis=-1) < radius * radius


def chopper_step(pos: ArrayLike, time_ms: float, elapsed_ms: float) -> tuple[F64, float]:
    """One frame of the demo's helicopter: ``rot = time/5000``; ``x += cos(rot)·e/30``,
    ``z −= sin(rot)·e/30``. Returns the new position and ``rot`` (its yaw)."""
    p = np.array(pos, np.float64)
    rot = time_ms / 5000.0
    p[0] += math.cos(rot) * elapsed_ms / 30.0
    p[2] -= math.sin(rot) * elapsed_ms / 30.0
    return p, rot


def chopper_position(time_ms: float | ArrayLike, start: ArrayLike = (0.0, 50.0, 0.0)) -> F64:
    """The closed form of :func:`chopper_step` integrated from 0: a circle of radius 5000/30 with
    centre ``start + (0, 0, −5000/30)``: ``x = R sin(t/5000)``, ``z = R (cos(t/5000) − 1)``."""
    t = np.asarray(time_ms, np.float64)
    r = 5000.0 / 30.0
    s = np.asarray(start, np.float64)
    out = np.broadcast_to(s, t.shape + (3,)).copy()
    out[..., 0] += r * np.sin(t / 5000.0)
    out[..., 2] += r * (np.cos(t / 5000.0) - 1.0)
    return out


def accel_from_book(force_per_ms: ArrayLike) -> F64:
    """The book's force variant adds ``force · elapsed_ms`` to a velocity in units per second (the
    CD's unit): as an acceleration in units/s² that is ``force · 1000``."""
    return np.asarray(force_per_ms, np.float64) * 1000.0
