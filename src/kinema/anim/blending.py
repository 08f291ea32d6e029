"""Combining sampled clips into one skeleton pose (spec ch04-06 §6).

A :class:`Layer` is one sampled clip: the joints it drives, their local matrices, a weight and an
optional per-joint mask (partial-body blending). Three ways to combine layers:

* :func:`apply_update` -- the book's ``Update``: a clip's matrices *replace* the joints it drives.
* :func:`blend_book` -- the book's ``Blend`` after ``Reset``: ``L = O + Σ wᵢ·(Aᵢ - O)`` element-wise
  on matrices, unbounded weights (T11, T12).
* :func:`blend_normalized` -- what modern runtimes do (three.js ``PropertyMixer``, ozz
  ``BlendingJob``): per joint, weights that add up to more than 1 are normalised, and when they add
  up to less the rest pose fills the remainder; blended as scale/rotation/translation (quaternions
  on one hemisphere, renormalised) so the result stays rigid.
* :func:`blend_additive` -- additive layers on top of a base pose: each layer adds its difference
  from a reference pose (translation/scale differences, rotation ``q_ref⁻¹·q``), scaled by weight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4, quat
from .sampling import decompose

__all__ = ["Layer", "apply_update", "blend_book", "blend_normalized", "blend_additive", "effective_weights"]

F64 = NDArray[np.float64]


@dataclass(eq=False)
class Layer:
    """A sampled clip: ``local (..., A, 4, 4)`` for ``joints (A,)``, a weight, an optional mask ``(F,)``."""

    joints: NDArray[np.intp]
    local: F64
    weight: float | F64 = 1.0
    mask: F64 | None = None

    def joint_weights(self) -> F64:
        """``(..., A)`` effective weight per driven joint (weight × mask); ``weight`` may be per character."""
        w = np.asarray(self.weight, dtype=np.float64)
        base = np.broadcast_to(w[..., None], w.shape + (len(self.joints),))
        if self.mask is not None:
            base = base * np.asarray(self.mask, dtype=np.float64)[self.joints]
        return base


def apply_update(local: F64, layer: Layer) -> F64:
    """The book's ``Update``: write the layer's matrices into ``local`` (in place, returned)."""
    local[..., layer.joints, :, :] = layer.local
    return local


def blend_book(rest: ArrayLike, layers: Sequence[Layer], base: ArrayLike | None = None) -> F64:
    """The book's difference blending: ``L = base + Σ wᵢ·(Aᵢ - rest)`` on the joints each layer drives.

    ``base`` defaults to ``rest`` (the ``Reset()`` protocol). Weights are not clamped or normalised.
    Leading axes (characters) broadcast.
    """
    rest = np.asarray(rest, dtype=np.float64)
    lead = np.broadcast_shapes(*[lay.local.shape[:-3] for lay in layers]) if layers else ()
    out = np.broadcast_to(rest if base is None else np.asarray(base, dtype=np.float64), lead + rest.shape[-3:]).copy()
    for lay in layers:
        w = lay.joint_weights()
        contrib = w[..., None, None] * (lay.local - rest[lay.joints])
        _scatter_add(out, lay.joints, contrib)
    return out


def _scatter_add(out: F64, joints: NDArray[np.intp], values: F64) -> None:
    """``out[..., joints[k], :, :] += values[..., k, :, :]``, correct for repeated joints."""
    if len(np.unique(joints)) == len(joints):
        out[..., joints, :, :] += values
    else:
        for k, j in enumerate(joints):
            out[..., j, :, :] += values[..., k, :, :]


def effective_weights(n_joints: int, layers: Sequence[Layer]) -> F64:
    """Per joint, the sum of the weights of the layers that drive it: ``(..., F)``."""
    lead = np.broadcast_shapes(*[lay.local.shape[:-3] for lay in layers]) if layers else ()
    tot = np.zeros(lead + (n_joints,))
    for lay in layers:
        w = np.broadcast_to(lay.joint_weights(), lead + (len(lay.joints),))
        for k, j in enumerate(lay.joints):
            tot[..., j] += w[..., k]
    return tot


def blend_normalized(rest: ArrayLike, layers: Sequence[Layer]) -> tuple[F64, F64]:
    """Weighted blend with per-joint normalisation; returns ``(local (..., F, 4, 4), weight_sum (..., F))``.

    For each joint, with ``W = Σ wᵢ`` over the layers driving it (masks included, negative weights
    count as 0): ``W >= 1`` gives the weighted average of the layers; ``W < 1`` mixes in the rest
    pose with weight ``1 - W``. A joint driven by exactly one layer with weight >= 1 gets that
    layer's matrix unchanged; others blend scale and translation linearly and rotations as a
    sign-aligned, renormalised quaternion sum (nlerp).
    """
    rest = np.asarray(rest, dtype=np.float64)
    F = rest.shape[-3]
    lead = np.broadcast_shapes(*[lay.local.shape[:-3] for lay in layers]) if layers else ()
    rs, rq, rt = decompose(rest)
    # Accumulators with the joint axis first, so np.add.at can scatter whole layers at once.
    acc = np.zeros((F,) + lead + (11,))  # scale 3, quaternion 4, translation 3, weight 1
    count = np.zeros((F,) + lead, dtype=np.int64)
    last = np.zeros((F,) + lead + (4, 4))
    for lay in layers:
        loc = np.broadcast_to(lay.local, lead + lay.local.shape[-3:])
        w = np.maximum(np.broadcast_to(lay.joint_weights(), lead + (len(lay.joints),)), 0.0)
        s, q, t = decompose(loc)
        # Put each quaternion on the rest rotation's hemisphere so the sum does not cancel.
        sign = np.where(np.sum(q * rq[lay.joints], axis=-1) < 0, -1.0, 1.0)
        contrib = np.concatenate([w[..., None] * s, (w * sign)[..., None] * q, w[..., None] * t, w[..., None]], axis=-1)
        np.add.at(acc, lay.joints, np.moveaxis(contrib, -2, 0))
        on = w > 0
        np.add.at(count, lay.joints, np.moveaxis(on, -1, 0).astype(np.int64))
        on_m = np.moveaxis(on, -1, 0)[..., None, None]
        last[lay.joints] = np.where(on_m, np.moveaxis(loc, -3, 0), last[lay.joints])
    acc = np.moveaxis(acc, 0, -2)
    count = np.moveaxis(count, 0, -1)
    last = np.moveaxis(last, 0, -3)
    wsum = acc[..., 10]
    fill = np.maximum(1.0 - wsum, 0.0)[..., None]
    norm = np.maximum(wsum, 1.0)[..., None]
    s = (acc[..., 0:3] + fill * rs) / norm
    q = quat.normalize(acc[..., 3:7] + fill * rq)
    t = (acc[..., 7:10] + fill * rt) / norm
    out = mat4.compose(s, q, t)
    exact = (count == 1) & (wsum >= 1.0)
    out = np.where(exact[..., None, None], last, out)
    out = np.where((wsum <= 0.0)[..., None, None], rest, out)
    return out, wsum


def blend_additive(base: ArrayLike, layers: Sequence[Layer], reference: ArrayLike) -> F64:
    """Add each layer's difference from ``reference`` (``(F, 4, 4)`` locals) onto ``base``.

    Per driven joint, with weight ``w``: ``t = t_base + w·(t - t_ref)``,
    ``s = s_base + w·(s - s_ref)``, ``q = q_base · slerp(1, q_ref⁻¹·q, w)`` (apply the layer's
    rotation relative to the reference, then the base's) -- three.js' additive mode.
    """
    base = np.asarray(base, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    lead = np.broadcast_shapes(base.shape[:-3], *[lay.local.shape[:-3] for lay in layers])
    out = np.broadcast_to(base, lead + base.shape[-3:]).copy()
    for lay in layers:
        j = lay.joints
        w = np.broadcast_to(lay.joint_weights(), lead + (len(j),))
        bs, bq, bt = decompose(out[..., j, :, :])
        ls, lq, lt = decompose(np.broadcast_to(lay.local, lead + lay.local.shape[-3:]))
        rs, rq, rt = decompose(ref[j])
        delta = quat.multiply(quat.conjugate(rq), lq)
        ident = quat.identity(delta.shape[:-1])
        dq = quat.slerp(ident, delta, w, normalize=True)
        q = quat.normalize(quat.multiply(bq, dq))
        s = bs + w[..., None] * (ls - rs)
        t = bt + w[..., None] * (lt - rt)
        out[..., j, :, :] = mat4.compose(s, q, t)
    return out
