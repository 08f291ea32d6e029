"""Texture transformation matrices (the book's ch. 14): 3x3 D3D matrices, ``[u v 1] @ M``.

D3D's fixed function transforms 2-D texture coordinates with ``D3DTS_TEXTUREn`` and
``D3DTTFF_COUNT2``: the coordinate is padded to ``[u v 1]`` and multiplied (row vector) by the
upper-left 3x3 of a 4x4 whose third row holds the translation -- which is why the book's
:func:`matrix4x4_to_3x3` moves ``_41 _42 _43`` to row 2. So ``u' = u·_11 + v·_21 + _31`` and
``v' = u·_12 + v·_22 + _32``. ``v`` grows downward (v = 0 is the image's top row), as in D3D.

The renderer's mesh shader takes exactly this 3x3 (uploaded row-major, see kinema.conventions),
from ``Drawable.texture_matrices``. :class:`TextureAnimation` animates one over time (scroll,
rotate about a pivot, scale; constant rates and/or keyframe tracks), :func:`flipbook` picks a
sprite-sheet cell by time, and :func:`parse_animation` reads the command line's
``scroll:0,-2+rotate:90`` form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "identity", "translation", "rotation", "scaling", "about", "apply", "matrix4x4_to_3x3",
    "TextureAnimation", "Track", "parse_animation", "flipbook",
]

F64 = NDArray[np.float64]


def identity() -> F64:
    return np.eye(3)


def translation(tu: float, tv: float) -> F64:
    """Move the sampled image by ``(tu, tv)`` texture units (``D3DXMatrixTranslation(tu, tv, 0)`` → 3x3)."""
    m = np.eye(3)
    m[2, :2] = (tu, tv)
    return m


def rotation(theta: float) -> F64:
    """``D3DXMatrixRotationZ(θ)`` as 3x3: ``u' = u·cosθ − v·sinθ``, ``v' = u·sinθ + v·cosθ`` about uv (0, 0)."""
    c, s = math.cos(theta), math.sin(theta)
    m = np.eye(3)
    m[:2, :2] = ((c, s), (-s, c))
    return m


def scaling(su: float, sv: float | None = None) -> F64:
    m = np.eye(3)
    m[0, 0], m[1, 1] = su, su if sv is None else sv
    return m


def about(m: ArrayLike, pivot: ArrayLike = (0.5, 0.5)) -> F64:
    """``m`` applied about ``pivot`` (row-vector order ``T(−pivot) · m · T(pivot)``; default the centre)."""
    pu, pv = np.asarray(pivot, dtype=np.float64)
    return translation(-pu, -pv) @ np.asarray(m, dtype=np.float64) @ translation(pu, pv)


def apply(m: ArrayLike, uv: ArrayLike) -> F64:
    """``(N, 2)`` coordinates transformed as D3D does: ``[u v 1] @ m``."""
    uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
    return np.concatenate([uv, np.ones((len(uv), 1))], axis=1) @ np.asarray(m, dtype=np.float64)[:, :2]


def matrix4x4_to_3x3(m4: ArrayLike) -> F64:
    """The book's ``Matrix4x4To3x3``: rows ``_1x``, ``_2x``, ``_4x`` (translation into the 3rd row).

    Only the first two columns act on ``(u, v)`` (COUNT2). The book copies ``_43`` (0 for its 2-D
    matrices) into the corner; kinema puts the homogeneous 1 there so that 3x3 matrices compose
    (``a @ b`` keeps both translations) -- same texture coordinates.
    """
    m4 = np.asarray(m4, dtype=np.float64)
    if m4.shape != (4, 4):
        raise ValueError(f"matrix4x4_to_3x3 needs a 4x4 matrix, got {m4.shape}")
    out = np.stack([m4[0, :3], m4[1, :3], m4[3, :3]])
    out[:2, 2] = 0.0
    out[2, 2] = 1.0
    return out


@dataclass
class Track:
    """Keyframes: ``times (K,)`` seconds, ascending, and ``values (K, D)``; linear in between,
    held outside (or repeated with the last time as the period when ``loop``)."""

    times: F64
    values: F64
    loop: bool = False

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.values = np.asarray(self.values, dtype=np.float64).reshape(len(self.times), -1)
        if not len(self.times) or np.any(np.diff(self.times) < 0):
            raise InputError("texture track times must be ascending and not empty")

    def __call__(self, t: float) -> F64:
        if self.loop and self.times[-1] > 0:
            t = t % self.times[-1]
        return np.array([np.interp(t, self.times, self.values[:, k]) for k in range(self.values.shape[1])])


@dataclass
class TextureAnimation:
    """One material's texture transform over time: ``T(−pivot) · S · R · T(pivot) · T(offset)``.

    ``offset(t) = offset + scroll·t (+ offset_track(t))``, kept modulo 1 (repeat wrap makes that
    the same picture; it keeps float precision for long runs); ``angle(t) = angle + spin·t
    (+ angle_track(t))`` radians; ``scale(t) = scale (· scale_track(t))``.
    """

    offset: F64 = field(default_factory=lambda: np.zeros(2))
    scroll: F64 = field(default_factory=lambda: np.zeros(2))
    angle: float = 0.0
    spin: float = 0.0
    scale: F64 = field(default_factory=lambda: np.ones(2))
    pivot: F64 = field(default_factory=lambda: np.full(2, 0.5))
    offset_track: Track | None = None
    angle_track: Track | None = None
    scale_track: Track | None = None

    def __post_init__(self) -> None:
        self.offset = np.broadcast_to(np.asarray(self.offset, np.float64), (2,)).copy()
        self.scroll = np.broadcast_to(np.asarray(self.scroll, np.float64), (2,)).copy()
        self.scale = np.broadcast_to(np.asarray(self.scale, np.float64), (2,)).copy()
        self.pivot = np.broadcast_to(np.asarray(self.pivot, np.float64), (2,)).copy()

    def offset_at(self, t: float) -> F64:
        o = self.offset + self.scroll * t
        if self.offset_track is not None:
            o = o + self.offset_track(t)[:2]
        return o - np.floor(o)

    def angle_at(self, t: float) -> float:
        a = self.angle + self.spin * t
        if self.angle_track is not None:
            a += float(self.angle_track(t)[0])
        return math.remainder(a, 2 * math.pi)

    def scale_at(self, t: float) -> F64:
        s = self.scale
        if self.scale_track is not None:
            v = self.scale_track(t)
            s = s * (v if len(v) == 2 else v[0])
        return s

    def matrix(self, t: float) -> F64:
        """The 3x3 D3D texture matrix at ``t`` seconds."""
        m = about(scaling(*self.scale_at(t)) @ rotation(self.angle_at(t)), self.pivot)
        return m @ translation(*self.offset_at(t))


def flipbook(t: float, fps: float, cols: int, rows: int, frames: int | None = None, *, loop: bool = True) -> F64:
    """The cell of a sprite sheet (``cols × rows`` cells, read left to right, top to bottom) shown
    at ``t`` seconds, as a texture matrix mapping the mesh's [0, 1] uv onto that cell."""
    n = frames or cols * rows
    k = int(math.floor(max(0.0, t) * fps + 1e-9))
    k = k % n if loop else min(k, n - 1)
    r, c = divmod(k, cols)
    return scaling(1.0 / cols, 1.0 / rows) @ translation(c / cols, r / rows)


def parse_animation(spec: str) -> TextureAnimation:
    """``scroll:DU,DV`` (texture units per second), ``rotate:DEG`` (degrees per second about the
    centre), ``scale:S`` or ``scale:SU,SV``, ``offset:U,V``, ``angle:DEG``, joined with ``+``."""
    anim = TextureAnimation()
    for part in filter(None, (p.strip() for p in spec.split("+"))):
        key, _, args = part.partition(":")
        try:
            vals = [float(x) for x in args.split(",")] if args else []
        except ValueError:
            vals = None  # type: ignore[assignment]
        want = {"scroll": (2,), "offset": (2,), "rotate": (1,), "angle": (1,), "scale": (1, 2)}.get(key.strip().lower())
        if want is None or vals is None or len(vals) not in want:
            raise InputError(f"bad texture animation {part!r}",
                             expected="scroll:DU,DV | rotate:DEG_PER_S | scale:S[,S] | offset:U,V | angle:DEG, joined with +")
        k = key.strip().lower()
        if k == "scroll":
            anim.scroll = np.array(vals)
        elif k == "offset":
            anim.offset = np.array(vals)
        elif k == "rotate":
            anim.spin = math.radians(vals[0])
        elif k == "angle":
            anim.angle = math.radians(vals[0])
        else:
            anim.scale = np.array(vals * (2 // len(vals)))
    return anim
