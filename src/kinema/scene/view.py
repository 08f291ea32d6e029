"""What a renderer needs for one picture, GL-free: a camera and a list of drawables.

Demos and tools build a :class:`Snapshot` per frame; ``kinema.render`` draws it (window or
offscreen) and the headless runner can save its numbers. All matrices are kinema row-vector LH.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4
from .mesh import Mesh

__all__ = ["Camera", "Drawable", "ParticleBatch", "Snapshot", "Sprite"]

F64 = NDArray[np.float64]


@dataclass
class Camera:
    """A D3DX-style camera: look-at (LH) and perspective FOV (book defaults: π/4, near 1, far 10000)."""

    eye: F64 = field(default_factory=lambda: np.array([0.0, 0.0, -10.0]))
    target: F64 = field(default_factory=lambda: np.zeros(3))
    up: F64 = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov_y: float = math.pi / 4
    near: float = 1.0
    far: float = 10000.0

    def __post_init__(self) -> None:
        self.eye = np.asarray(self.eye, dtype=np.float64)
        self.target = np.asarray(self.target, dtype=np.float64)
        self.up = np.asarray(self.up, dtype=np.float64)

    def view(self) -> F64:
        return mat4.look_at_lh(self.eye, self.target, self.up)

    def projection(self, aspect: float) -> F64:
        """D3D projection (clip z in [0, 1]); see :mod:`kinema.conventions` for GL."""
        return mat4.perspective_fov_lh(self.fov_y, aspect, self.near, self.far)

    @classmethod
    def framing(
        cls,
        lo: ArrayLike,
        hi: ArrayLike,
        direction: ArrayLike = (0.55, 0.35, -1.0),
        *,
        fov_y: float = math.pi / 4,
        aspect: float = 4 / 3,
        margin: float = 1.1,
    ) -> "Camera":
        """A camera looking along ``-direction`` at the box ``lo..hi`` so the whole box is in view."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        center = (lo + hi) / 2
        radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
        half = min(fov_y, 2 * math.atan(math.tan(fov_y / 2) * aspect)) / 2
        dist = radius * margin / math.sin(half)
        d = np.asarray(direction, float)
        d = d / np.linalg.norm(d)
        return cls(eye=center + d * dist, target=center, fov_y=fov_y, near=max(dist - radius * 2, dist * 1e-3), far=dist + radius * 4)


@dataclass(eq=False)
class Drawable:
    """One mesh to draw: its ``world`` matrix and, for animated meshes, posed vertex data.

    Either ``positions`` (CPU-skinned or simulated -- cloth, soft bodies -- in the mesh's model
    space, file vertex order) or ``bones`` (the ``(B, 4, 4)`` palette ``offset @ combined`` for GPU
    skinning) may be set. ``morph_weights`` ``(T,)`` weighs the mesh's morph targets (applied
    before skinning; ignored when ``positions`` is given, which are then final).
    ``texture_matrices`` maps a material index to a 3x3 D3D texture matrix (row-vector,
    ``[u v 1] @ M``); ``texture_images`` maps a material index to an ``(H, W, 3|4)`` uint8 image
    that replaces its texture for this frame (video textures).
    """

    mesh: Mesh
    world: F64 = field(default_factory=mat4.identity)
    positions: F64 | None = None
    normals: F64 | None = None
    bones: F64 | None = None
    wireframe: bool = False
    morph_weights: NDArray[np.float32] | None = None
    texture_matrices: dict[int, F64] | None = None
    texture_images: dict[int, NDArray[np.uint8]] | None = None


@dataclass(eq=False)
class ParticleBatch:
    """Particles to draw as camera-facing squares, SoA: ``positions (N, 3)`` world space,
    ``sizes (N,)`` world-space edge length, ``colors (N, 4)`` float RGBA in 0..1, optional
    ``rotations (N,)`` radians about the view axis.

    ``image`` is the RGBA texture (``None``: a plain square); ``blend`` is ``"alpha"`` (sorted back
    to front) or ``"additive"``; ``color_key`` makes black texels transparent (the book's alpha
    test); ``method`` picks the drawing path: ``"instanced"`` (quads built in the vertex shader),
    ``"points"`` (point sprites) or ``"cpu"`` (quads built on the CPU from the view matrix).
    ``axis`` ``None`` turns each square to face the camera (the book's spherical billboards); a
    world direction such as ``(0, 1, 0)`` keeps the squares' up along it and turns them only about
    it (cylindrical billboards: trees stay upright when seen from above; drawn as quads).
    """

    positions: F64
    sizes: F64
    colors: F64
    rotations: F64 | None = None
    image: NDArray[np.uint8] | None = None
    blend: str = "alpha"
    color_key: bool = False
    method: str = "instanced"
    soft_depth: float = 0.0
    axis: tuple[float, float, float] | None = None


@dataclass(eq=False)
class Sprite:
    """A 2-D image drawn over the picture (the book's ``ID3DXSprite``), e.g. a help card.

    ``image`` is ``(H, W, 4)`` uint8 RGBA, top row first; ``x, y`` the pixel position of its
    top-left corner measured from the picture's top-left; ``scale`` multiplies its size.
    Transparent pixels (alpha 0) show the scene: use :meth:`from_color_key` for the book's
    colour-keyed bitmaps.
    """

    image: NDArray[np.uint8]
    x: int = 0
    y: int = 0
    scale: float = 1.0

    @classmethod
    def from_color_key(cls, rgb: ArrayLike, key: tuple[int, int, int] = (0, 0, 0), **kw: float) -> "Sprite":
        """An RGB(A) image whose pixels equal ``key`` become transparent (D3DX colour keying)."""
        img = np.asarray(rgb, dtype=np.uint8)
        if img.ndim != 3 or img.shape[2] not in (3, 4):
            raise ValueError(f"sprite image must be (H, W, 3|4) uint8, got {img.shape}")
        rgba = np.concatenate([img[..., :3], np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)
        rgba[np.all(img[..., :3] == np.asarray(key, np.uint8), axis=2), 3] = 0
        return cls(rgba, **kw)  # type: ignore[arg-type]


@dataclass(eq=False)
class Snapshot:
    """Everything for one picture.

    ``lines`` are ``(L, 2, 3)`` world-space segments of the *skeleton overlay* (shown when the
    viewer turns it on); ``guides`` are world-space segments that are always drawn, depth-tested
    (paths, routes, trajectories); ``particles`` are drawn after the meshes; ``sprites`` are 2-D
    images drawn last.
    """

    drawables: list[Drawable] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    background: tuple[float, float, float] = (0.0, 0.0, 0.25)
    light_direction: F64 = field(default_factory=lambda: np.array([0.3, -1.0, 0.5]))
    ambient: tuple[float, float, float] = (0.3, 0.3, 0.3)
    lines: F64 | None = None
    line_color: tuple[float, float, float] = (1.0, 1.0, 0.0)
    guides: F64 | None = None
    guide_color: tuple[float, float, float] = (1.0, 0.6, 0.1)
    sprites: list[Sprite] = field(default_factory=list)
    particles: list[ParticleBatch] = field(default_factory=list)
    text: str = ""
