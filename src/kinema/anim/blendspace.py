"""Blend spaces: clips placed at parameter values (speed, or a 2-D velocity), blended by where a
character is, with phase-synchronised cycles so the feet do not slide.

* :class:`Motion` -- one clip in the space: its set, its position, its sync markers (cycle phases of
  events such as heel strikes, the same events in the same order in every clip);
* :class:`BlendSpace` -- 1-D (piecewise linear) or 2-D (gradient-band interpolation, which needs no
  triangulation and is exact at every sample) weights, a shared *blended phase* that advances by
  ``dt / Σ wᵢ·durationᵢ``, and a warp from that phase to each clip's own phase so that marker ``k``
  of every clip is reached at the same moment (the blended phase ``k/K``);
* :meth:`BlendSpace.pose` samples and blends all characters at once (normalised blending), with
  each clip's root motion removed when the space was built with ``root_motion=True``, and
  :meth:`BlendSpace.root_delta` the blended motion to move the characters by.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .animator import Pose, SceneAnimator
from .blending import Layer, blend_normalized
from .rootmotion import RootMotion, extract, motion_matrix

__all__ = ["Motion", "BlendSpace", "weights_1d", "weights_2d"]

F64 = NDArray[np.float64]


@dataclass
class Motion:
    """A clip of a blend space: ``set_name`` at ``position`` (a number, or (x, y)), with optional
    sync ``markers`` (ascending cycle phases in [0, 1))."""

    set_name: str
    position: float | tuple[float, float]
    markers: Sequence[float] | None = None


def weights_1d(points: ArrayLike, x: ArrayLike) -> F64:
    """Piecewise-linear weights ``(..., C)`` of samples at ``points (C,)`` for parameters ``x``,
    clamped at both ends (each row sums to 1, at most two non-zero)."""
    pts = np.asarray(points, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(pts)
    sp = pts[order]
    xc = np.clip(x, sp[0], sp[-1])
    i = np.clip(np.searchsorted(sp, xc, side="right") - 1, 0, len(sp) - 2) if len(sp) > 1 else np.zeros(x.shape, int)
    w = np.zeros(x.shape + (len(sp),))
    if len(sp) == 1:
        w[..., 0] = 1.0
    else:
        span = sp[i + 1] - sp[i]
        s = np.where(span > 0, (xc - sp[i]) / np.where(span > 0, span, 1.0), 0.0)
        np.put_along_axis(w, i[..., None], (1.0 - s)[..., None], axis=-1)
        np.put_along_axis(w, (i + 1)[..., None], s[..., None], axis=-1)
    out = np.zeros_like(w)
    out[..., order] = w
    return out


def weights_2d(points: ArrayLike, p: ArrayLike) -> F64:
    """Gradient-band interpolation (Johansen 2009) of samples at ``points (C, 2)`` for ``p (..., 2)``:
    ``hᵢ = minⱼ (1 - (p - pᵢ)·(pⱼ - pᵢ)/|pⱼ - pᵢ|²)⁺``, normalised. Exactly one-hot at a sample."""
    pts = np.asarray(points, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    C = len(pts)
    if C == 1:
        return np.ones(p.shape[:-1] + (1,))
    d = pts[None, :, :] - pts[:, None, :]  # (C, C, 2): pj - pi
    len2 = np.sum(d * d, axis=-1)
    np.fill_diagonal(len2, 1.0)
    rel = p[..., None, :] - pts  # (..., C, 2): p - pi
    proj = np.einsum("...ik,ijk->...ij", rel, d) / len2  # (..., C, C)
    h = 1.0 - proj
    eye = np.eye(C, dtype=bool)
    h = np.where(eye, np.inf, h)
    h = np.clip(h.min(axis=-1), 0.0, None)
    tot = h.sum(axis=-1, keepdims=True)
    # Outside the hull every band can vanish: fall back to the nearest sample.
    nearest = np.argmin(np.sum(rel * rel, axis=-1), axis=-1)
    onehot = np.zeros_like(h)
    np.put_along_axis(onehot, nearest[..., None], 1.0, axis=-1)
    return np.where(tot > 1e-12, h / np.maximum(tot, 1e-12), onehot)


@dataclass(eq=False)
class BlendSpace:
    """Clips of ``animator`` placed in a 1-D or 2-D parameter space (see the module docstring).

    ``sync`` warps each clip's phase through its markers (clips without markers run on
    normalised time); ``root_motion`` extracts each clip's travel on ``root`` and plays the clips
    in place (:meth:`root_delta` gives the travel); ``root_yaw`` extracts turning too (off by
    default: a gait's hip sway is style, not steering).
    """

    animator: SceneAnimator
    motions: list[Motion]
    sync: bool = True
    root_motion: bool = False
    root: str = "Hips"
    root_yaw: bool = False
    threshold: float = 1e-4
    _tracks: list[RootMotion] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        if not self.motions:
            raise ValueError("a blend space needs at least one motion")
        self.clips = [self.animator.clip(m.set_name) for m in self.motions]
        for m, c in zip(self.motions, self.clips):
            if c is None:
                raise KeyError(f"no animation set {m.set_name!r}")
        pos = [np.atleast_1d(np.asarray(m.position, dtype=np.float64)) for m in self.motions]
        dims = {len(p) for p in pos}
        if len(dims) != 1 or dims.pop() not in (1, 2):
            raise ValueError("motion positions must all be numbers (1-D) or all (x, y) pairs (2-D)")
        self.points = np.stack(pos)
        self.dims = self.points.shape[1]
        self.durations = np.array([c.duration for c in self.clips])
        counts = {len(m.markers) for m in self.motions if m.markers is not None}
        if len(counts) > 1:
            raise ValueError(f"sync markers differ in count between motions: {sorted(counts)}")
        self.markers = [None if m.markers is None else np.asarray(m.markers, dtype=np.float64) % 1.0 for m in self.motions]
        for m, mk in zip(self.motions, self.markers):
            if mk is not None and (len(mk) == 0 or np.any(np.diff(mk) <= 0)):
                raise ValueError(f"motion {m.set_name!r}: markers must be ascending phases in [0, 1)")
        self.root_joint = self.animator.skeleton.index(self.root) if self.root_motion else -1
        if self.root_motion:
            self._tracks = [extract(self.animator, m.set_name, joint=self.root, yaw=self.root_yaw) for m in self.motions]

    # ------------------------------------------------------------------------------ parameters
    def weights(self, params: ArrayLike) -> F64:
        """``(..., C)`` clip weights at ``params`` (``(...,)`` for 1-D, ``(..., 2)`` for 2-D)."""
        p = np.asarray(params, dtype=np.float64)
        return weights_1d(self.points[:, 0], p) if self.dims == 1 else weights_2d(self.points, p)

    def cycle(self, weights: ArrayLike) -> F64:
        """Blended cycle length (s): ``Σ wᵢ·durationᵢ``."""
        return np.asarray(weights, dtype=np.float64) @ self.durations

    def advance(self, phase: ArrayLike, params: ArrayLike, dt: float | ArrayLike) -> F64:
        """The blended phase after ``dt`` seconds (wraps in [0, 1))."""
        w = self.weights(params)
        return (np.asarray(phase, dtype=np.float64) + np.asarray(dt) / self.cycle(w)) % 1.0

    def clip_phase(self, c: int, phase: ArrayLike) -> F64:
        """Clip ``c``'s own cycle phase at blended ``phase``: marker ``k`` at ``k/K``, linear between."""
        phase = np.asarray(phase, dtype=np.float64) % 1.0
        mk = self.markers[c]
        if not self.sync or mk is None:
            return phase
        K = len(mk)
        x = phase * K
        k = np.minimum(np.floor(x).astype(np.int64), K - 1)
        a = mk[k]
        b = np.where(k + 1 < K, mk[np.minimum(k + 1, K - 1)], mk[0] + 1.0)
        return (a + (x - k) * (b - a)) % 1.0

    # ------------------------------------------------------------------------------- sampling
    def layers(self, phase: ArrayLike, params: ArrayLike) -> tuple[list[Layer], F64]:
        """One :class:`Layer` per clip that any character weighs above ``threshold``, and the weights."""
        w = self.weights(params)
        phase = np.asarray(phase, dtype=np.float64)
        out: list[Layer] = []
        for c, clip in enumerate(self.clips):
            wc = w[..., c]
            if not np.any(wc > self.threshold):
                continue
            psi = self.clip_phase(c, phase)
            ticks = psi * clip.length
            local = self.animator._sample(clip, ticks)
            if self.root_motion:
                a = np.flatnonzero(clip.joints == self.root_joint)
                if len(a):
                    tr = self._tracks[c]
                    inv = np.linalg.inv(tr.within(psi * tr.period))
                    local[..., a[0], :, :] = local[..., a[0], :, :] @ inv
            out.append(Layer(clip.joints, local, np.where(wc > self.threshold, wc, 0.0)))
        return out, w

    def pose(self, phase: ArrayLike, params: ArrayLike, root: ArrayLike | None = None) -> Pose:
        """The blended pose of every character (``phase (N,)``, ``params (N,)``/``(N, 2)``)."""
        layers, w = self.layers(phase, params)
        local, wsum = blend_normalized(self.animator.skeleton.rest, layers)
        lead = np.shape(phase)
        local = np.broadcast_to(local, lead + self.animator.skeleton.rest.shape).copy()
        pose = self.animator.pose(local, root)
        pose.weight_sum = wsum
        return pose

    def root_delta(self, phase0: ArrayLike, phase1: ArrayLike, params: ArrayLike) -> F64:
        """Blended root motion from blended ``phase0`` to ``phase1`` (one step forward, < 1 cycle):
        weighted yaw and translation of each clip's own motion between its warped phases."""
        if not self.root_motion:
            raise ValueError("this blend space was built without root_motion=True")
        w = self.weights(params)
        p0, p1 = np.asarray(phase0, dtype=np.float64), np.asarray(phase1, dtype=np.float64)
        yaw = np.zeros(np.shape(p0))
        dx = np.zeros(np.shape(p0))
        dz = np.zeros(np.shape(p0))
        for c, tr in enumerate(self._tracks):
            wc = w[..., c]
            if not np.any(wc > 0):
                continue
            a = self.clip_phase(c, p0) * tr.period
            b = self.clip_phase(c, p1) * tr.period
            wrapped = b < a  # past the cycle's end
            if not self.root_yaw:  # translation only: offsets subtract, one whole loop added on wrap
                ox = np.interp(b, tr.times, tr.offset[:, 0]) - np.interp(a, tr.times, tr.offset[:, 0]) + wrapped * tr.offset[-1, 0]
                oz = np.interp(b, tr.times, tr.offset[:, 1]) - np.interp(a, tr.times, tr.offset[:, 1]) + wrapped * tr.offset[-1, 1]
                dx += wc * ox
                dz += wc * oz
                continue
            b = np.where(wrapped, b + tr.period, b)
            D = tr.at(b) @ np.linalg.inv(tr.at(a))
            yaw += wc * np.arctan2(-D[..., 0, 2], D[..., 0, 0])
            dx += wc * D[..., 3, 0]
            dz += wc * D[..., 3, 2]
        return motion_matrix(yaw, dx, dz)
