"""Inverse kinematics on poses, batched: two-bone (analytic), aim/look-at, FABRIK chains, feet on the ground.

IK runs after sampling and blending and before skinning: it takes a pose's ``local`` and ``model``
matrices (``(..., F, 4, 4)``, kinema's row-vector convention, ``p_model = p_local @ M``) and
returns corrected ones. Every solver works on arrays of characters at once (the leading axes).

Two layers:

* position solvers -- :func:`two_bone_positions`, :func:`fabrik` -- give where joints should be;
* :func:`rotation_between` / :func:`rotate_joint` turn that into joint rotations and write them
  back into the pose (a joint keeps its model-space position; its children follow).

:func:`two_bone_ik`, :func:`aim_ik`, :func:`chain_ik` and :func:`place_feet` do both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4
from .skeleton import Skeleton

__all__ = [
    "rotation_between",
    "rotate_joint",
    "two_bone_positions",
    "two_bone_ik",
    "aim_ik",
    "fabrik",
    "chain_ik",
    "Leg",
    "place_feet",
]

F64 = NDArray[np.float64]
_EPS = 1e-12


def _unit(v: F64) -> F64:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS)


def _any_perpendicular(v: F64) -> F64:
    """A unit vector perpendicular to each ``v`` (``(..., 3)``)."""
    a = np.where(np.abs(v[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    return _unit(np.cross(v, a))


def rotation_between(a: ArrayLike, b: ArrayLike) -> F64:
    """The smallest rotation ``R`` (``(..., 3, 3)``, row-vector) with ``unit(a) @ R == unit(b)``."""
    a = _unit(np.asarray(a, dtype=np.float64))
    b = _unit(np.asarray(b, dtype=np.float64))
    a, b = np.broadcast_arrays(a, b)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=-1)
    c = np.sum(a * b, axis=-1)
    angle = np.arctan2(s, c)
    axis = np.where((s > 1e-12)[..., None], axis / np.maximum(s, _EPS)[..., None], _any_perpendicular(a))
    return mat4.rotation_axis(axis, angle)[..., :3, :3]


def rotate_joint(skeleton: Skeleton, local: F64, model: F64, joint: int, rotation: ArrayLike) -> tuple[F64, F64]:
    """Turn ``joint`` by the model-space ``rotation`` (``(..., 3, 3)``) about its own position.

    ``local``/``model`` are updated in place (the joint's local matrix, then the model matrices
    of its subtree) and returned. The joint keeps its model-space position.
    """
    R = np.asarray(rotation, dtype=np.float64)
    m = model[..., joint, :, :].copy()
    m[..., :3, :3] = m[..., :3, :3] @ R
    p = skeleton.parents[joint]
    local[..., joint, :, :] = m @ np.linalg.inv(model[..., p, :, :]) if p >= 0 else m
    model[..., joint, :, :] = m
    sub = skeleton.descendants(joint, include_self=False)
    for c in sub:  # depth-first order: parents before children
        model[..., c, :, :] = local[..., c, :, :] @ model[..., skeleton.parents[c], :, :]
    return local, model


def two_bone_positions(
    root: ArrayLike,
    mid: ArrayLike,
    end: ArrayLike,
    target: ArrayLike,
    pole: ArrayLike | None = None,
    *,
    soft: float = 0.0,
) -> tuple[F64, F64, F64]:
    """Where the mid and end joints of a two-bone chain go to reach ``target``.

    Returns ``(mid', end', reached)`` with ``reached`` ``(...,)`` 1.0 where the target was in
    reach. Bone lengths are kept. An unreachable target stretches the chain straight along the
    line from the root toward it (a target closer than ``|l1 - l2|`` folds it on that line). The
    bend lies in the plane of root, target and ``pole`` (default: the current mid joint), on the
    pole's side. ``soft`` (0..1) starts easing the reach that fraction of the chain's length
    before full extension (no knee snap); ``soft=0`` reaches exactly.
    """
    a, b, c, t = (np.asarray(x, dtype=np.float64) for x in (root, mid, end, target))
    a, b, c, t = np.broadcast_arrays(a, b, c, t)
    l1 = np.linalg.norm(b - a, axis=-1)
    l2 = np.linalg.norm(c - b, axis=-1)
    at = t - a
    d = np.linalg.norm(at, axis=-1)
    u = np.where((d > _EPS)[..., None], at / np.maximum(d, _EPS)[..., None], _unit(c - a))
    lmax, lmin = l1 + l2, np.abs(l1 - l2)
    reached = ((d <= lmax + 1e-12) & (d >= lmin - 1e-12)).astype(np.float64)
    if soft > 0.0:
        da = lmax * (1.0 - soft)
        sw = lmax - da
        eased = da + sw * (1.0 - np.exp(-(d - da) / np.maximum(sw, _EPS)))
        d_eff = np.where(d > da, eased, d)
        reached = reached * (d <= da)
    else:
        d_eff = d
    d_eff = np.clip(d_eff, lmin, lmax)
    pole_p = b if pole is None else np.broadcast_to(np.asarray(pole, dtype=np.float64), a.shape)
    v = pole_p - a
    v = v - np.sum(v * u, axis=-1, keepdims=True) * u
    vn = np.linalg.norm(v, axis=-1)
    # No usable pole (on the line): keep the current bend, else any perpendicular.
    cur = b - a
    cur = cur - np.sum(cur * u, axis=-1, keepdims=True) * u
    v = np.where((vn > 1e-9)[..., None], v, np.where((np.linalg.norm(cur, axis=-1) > 1e-9)[..., None], cur, _any_perpendicular(u)))
    v = _unit(v)
    cos_a = np.clip((l1 * l1 + d_eff * d_eff - l2 * l2) / np.maximum(2.0 * l1 * d_eff, _EPS), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    mid_new = a + (l1 * cos_a)[..., None] * u + (l1 * sin_a)[..., None] * v
    end_new = a + d_eff[..., None] * u
    return mid_new, end_new, reached


def two_bone_ik(
    skeleton: Skeleton,
    local: F64,
    model: F64,
    joints: tuple[int, int, int],
    target: ArrayLike,
    pole: ArrayLike | None = None,
    *,
    soft: float = 0.0,
) -> tuple[F64, F64, F64]:
    """Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist) on a pose, in model space.

    ``joints`` are (root, mid, end) joint indices, ``end`` a descendant of ``mid`` and ``mid`` of
    ``root``. The root turns so the chain's triangle lands in the new plane (the mid joint's
    hinge axis is carried along), then the mid joint turns so the end reaches. Returns
    ``(local, model, reached)``; ``local``/``model`` are copies.
    """
    local = np.array(local, dtype=np.float64)
    model = np.array(model, dtype=np.float64)
    r, m, e = joints
    a, b, c = model[..., r, 3, :3], model[..., m, 3, :3], model[..., e, 3, :3]
    mid_new, end_new, reached = two_bone_positions(a, b, c, target, pole, soft=soft)
    # Root: map the old triangle's frame (bone direction, bend normal) onto the new one.
    n_old = np.cross(b - a, c - a)
    n_new = np.cross(mid_new - a, end_new - a)
    degenerate = np.linalg.norm(n_old, axis=-1) < 1e-9 * np.maximum(np.linalg.norm(b - a, axis=-1) ** 2, _EPS)
    n_old = np.where(degenerate[..., None], n_new, n_old)
    R1 = _frame_rotation(b - a, n_old, mid_new - a, n_new)
    local, model = rotate_joint(skeleton, local, model, r, R1)
    # Mid: turn the (already carried) lower bone onto the new end.
    b2, c2 = model[..., m, 3, :3], model[..., e, 3, :3]
    R2 = rotation_between(c2 - b2, end_new - b2)
    local, model = rotate_joint(skeleton, local, model, m, R2)
    return local, model, reached


def _frame_rotation(x0: F64, n0: F64, x1: F64, n1: F64) -> F64:
    """The rotation taking the frame (unit x0, n0 ⟂ x0) onto (x1, n1) (row vectors: ``F0 @ R = F1``)."""

    def frame(x: F64, n: F64) -> F64:
        ex = _unit(x)
        nz = n - np.sum(n * ex, axis=-1, keepdims=True) * ex
        ez = np.where((np.linalg.norm(nz, axis=-1) > 1e-12)[..., None], _unit(nz), _any_perpendicular(ex))
        ey = np.cross(ez, ex)
        return np.stack([ex, ey, ez], axis=-2)

    F0, F1 = frame(x0, n0), frame(x1, n1)
    return np.swapaxes(F0, -1, -2) @ F1


def aim_ik(
    skeleton: Skeleton,
    local: F64,
    model: F64,
    joint: int,
    axis: ArrayLike,
    target: ArrayLike,
    *,
    limit: float = np.pi,
    weight: float = 1.0,
) -> tuple[F64, F64, F64]:
    """Look-at: turn ``joint`` so its local ``axis`` points at ``target`` (model space).

    The turn is at most ``limit`` radians from where the axis points in the incoming pose: a target
    further off gives exactly ``limit`` (the cone's edge, toward the target). ``weight`` scales the
    turn. Returns ``(local, model, angle)`` with the angle turned per character.
    """
    local = np.array(local, dtype=np.float64)
    model = np.array(model, dtype=np.float64)
    m = model[..., joint, :, :]
    d0 = _unit(np.asarray(axis, dtype=np.float64) @ m[..., :3, :3])
    want = _unit(np.asarray(target, dtype=np.float64) - m[..., 3, :3])
    d0, want = np.broadcast_arrays(d0, want)
    full = np.arctan2(np.linalg.norm(np.cross(d0, want), axis=-1), np.sum(d0 * want, axis=-1))
    angle = np.minimum(full, limit) * weight
    n = np.cross(d0, want)
    n = np.where((np.linalg.norm(n, axis=-1) > 1e-12)[..., None], _unit(n), _any_perpendicular(d0))
    R = mat4.rotation_axis(n, angle)[..., :3, :3]
    local, model = rotate_joint(skeleton, local, model, joint, R)
    return local, model, angle


def fabrik(positions: ArrayLike, target: ArrayLike, *, iterations: int = 20, tolerance: float = 1e-9) -> tuple[F64, F64]:
    """FABRIK on chains of joint positions ``(..., J, 3)``: the root stays, bone lengths are kept.

    Returns ``(positions', error)`` (distance from the end to the target, per chain). An
    unreachable target straightens the chain toward it.
    """
    p = np.array(positions, dtype=np.float64)
    t = np.broadcast_to(np.asarray(target, dtype=np.float64), p.shape[:-2] + (3,))
    lengths = np.linalg.norm(np.diff(p, axis=-2), axis=-1)
    root = p[..., 0, :].copy()
    total = lengths.sum(axis=-1)
    far = np.linalg.norm(t - root, axis=-1) >= total
    J = p.shape[-2]
    for _ in range(iterations):
        # backward: end on the target
        p[..., J - 1, :] = t
        for i in range(J - 2, -1, -1):
            p[..., i, :] = p[..., i + 1, :] + _unit(p[..., i, :] - p[..., i + 1, :]) * lengths[..., i, None]
        # forward: root back in place
        p[..., 0, :] = root
        for i in range(1, J):
            p[..., i, :] = p[..., i - 1, :] + _unit(p[..., i, :] - p[..., i - 1, :]) * lengths[..., i - 1, None]
        err = np.linalg.norm(p[..., J - 1, :] - t, axis=-1)
        if np.all(err[~far] <= tolerance) if np.any(~far) else True:
            break
    # Unreachable chains: a straight line toward the target.
    if np.any(far):
        d = _unit(t - root)
        straight = root[..., None, :] + np.concatenate([np.zeros(lengths.shape[:-1] + (1,)), np.cumsum(lengths, axis=-1)], -1)[..., None] * d[..., None, :]
        p = np.where(far[..., None, None], straight, p)
    return p, np.linalg.norm(p[..., J - 1, :] - t, axis=-1)


def chain_ik(
    skeleton: Skeleton, local: F64, model: F64, chain: Sequence[int], target: ArrayLike, *, iterations: int = 20
) -> tuple[F64, F64, F64]:
    """FABRIK on a joint chain (root first, each a descendant of the previous), written back as
    rotations joint by joint. Returns ``(local, model, error)``."""
    local = np.array(local, dtype=np.float64)
    model = np.array(model, dtype=np.float64)
    chain = list(chain)
    pos = model[..., chain, 3, :3]
    new, err = fabrik(pos, target, iterations=iterations)
    for k in range(len(chain) - 1):
        j, nxt = chain[k], chain[k + 1]
        cur_dir = model[..., nxt, 3, :3] - model[..., j, 3, :3]
        R = rotation_between(cur_dir, new[..., k + 1, :] - new[..., k, :])
        local, model = rotate_joint(skeleton, local, model, j, R)
    return local, model, err


@dataclass(frozen=True)
class Leg:
    """A leg for :func:`place_feet`: hip, knee and ankle joints and the knee's forward direction (model space)."""

    hip: int
    knee: int
    ankle: int
    forward: tuple[float, float, float] = (0.0, 0.0, -1.0)


def place_feet(
    skeleton: Skeleton,
    local: F64,
    model: F64,
    legs: Sequence[Leg],
    height: Callable[[F64, F64], F64],
    *,
    world: ArrayLike | None = None,
    pelvis: int | None = None,
    up: int = 1,
    soft: float = 0.0,
) -> tuple[F64, F64, F64]:
    """Feet on uneven ground: the clip was made on flat ground (height 0); each ankle is lifted by
    the ground height under it, the pelvis lowered by the lowest of those (so the legs can reach
    downhill), then each leg is solved with :func:`two_bone_ik`.

    ``height(x, z)`` gives the ground height at world coordinates (vectorised); ``world``
    (``(..., 4, 4)``) places the characters (default identity; its up axis must be +Y). Returns
    ``(local, model, ankle_targets (..., legs, 3))`` in model space.
    """
    local = np.array(local, dtype=np.float64)
    model = np.array(model, dtype=np.float64)
    W = np.eye(4) if world is None else np.asarray(world, dtype=np.float64)
    Winv = np.linalg.inv(W)
    lead = model.shape[:-3]
    ankles = np.stack([model[..., leg.ankle, 3, :3] for leg in legs], axis=-2)  # (..., L, 3)
    ankles_w = ankles @ W[..., :3, :3] + W[..., None, 3, :3]
    h = np.asarray(height(ankles_w[..., 0], ankles_w[..., 2]), dtype=np.float64)
    h = np.broadcast_to(h, lead + (len(legs),))
    if pelvis is not None:
        drop = h.min(axis=-1)  # the hips follow the lower foot (down- and uphill)
        shift_w = np.zeros(lead + (3,))
        shift_w[..., up] = drop
        shift = np.einsum("...i,...ij->...j", shift_w, np.broadcast_to(Winv[..., :3, :3], lead + (3, 3)))
        m = model[..., pelvis, :, :].copy()
        m[..., 3, :3] += shift
        p = skeleton.parents[pelvis]
        local[..., pelvis, :, :] = m @ np.linalg.inv(model[..., p, :, :]) if p >= 0 else m
        model = skeleton.model(local)
    lift_w = np.zeros(lead + (len(legs), 3))
    lift_w[..., up] = h
    targets_w = ankles_w + lift_w
    targets = (targets_w - W[..., None, 3, :3]) @ Winv[..., :3, :3]
    for i, leg in enumerate(legs):
        knee = model[..., leg.knee, 3, :3]
        pole = knee + np.asarray(leg.forward, dtype=np.float64)
        local, model, _ = two_bone_ik(skeleton, local, model, (leg.hip, leg.knee, leg.ankle), targets[..., i, :], pole, soft=soft)
    return local, model, targets
