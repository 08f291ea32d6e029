"""Many characters of one scene, sampled, blended and skinned per frame in one numba call.

:class:`Crowd` packs the scene's clips (every channel's keys of every track, matrix keys split
into scale/rotation/translation once, so in-between poses stay rigid), the rest pose, the
skeleton and one skinned mesh into flat arrays. :meth:`Crowd.update` takes per-character clip
times and weights and runs, for every character: key search and interpolation, normalised
blending (as :func:`~.blending.blend_normalized`: per-joint weights normalised above 1, the rest
pose filling in below 1, quaternions sign-aligned and renormalised), local-to-model, bone
palettes (``offset @ combined`` plus the inverse-transpose for normals) and fused LBS of
positions and normals (:mod:`._kernels`). It equals
``SceneAnimator(scene, matrix_interpolation="rigid").evaluate_blend(..., mode="normalized")``
followed by skinning (tests check it), at a fraction of the cost.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import quat
from .animator import SceneAnimator
from .sampling import CHANNELS, bound_ticks, decompose
from .skinning import aligned_empty

__all__ = ["Crowd"]

def _kernel():  # type: ignore[no-untyped-def]
    from ._kernels import crowd_kernel

    return crowd_kernel


class Crowd:
    """``n`` copies of a scene's character: one skinned mesh, the given animation sets.

    >>> crowd = Crowd(SceneAnimator(scene), ["walk", "wave"], n=1000)      # doctest: +SKIP
    >>> positions, normals = crowd.update(times, weights)                  # (n, V, 3) float32 each
    """

    def __init__(self, animator: SceneAnimator, sets: list[str | None] | None = None, n: int = 1, *, mesh_index: int | None = None, normals: bool = True) -> None:
        self.animator = animator
        self.n = int(n)
        self.clips = [animator.clip(s) for s in (sets if sets is not None else [c.name for c in animator.clips])]
        if any(c is None for c in self.clips):
            raise KeyError(f"unknown animation set in {sets!r}")
        if mesh_index is None:
            mesh_index = next((i for i, b in enumerate(animator.skins) if b is not None), None)
            if mesh_index is None:
                raise ValueError("the scene has no skinned mesh")
        binding = animator.skins[mesh_index]
        if binding is None:
            raise ValueError(f"mesh {mesh_index} is not skinned")
        self.binding = binding
        self.mesh_index = mesh_index
        self.do_normals = bool(normals and binding.normals is not None)
        self._pack()

    def _pack(self) -> None:
        joints, has = [], []
        chans: dict[str, tuple[list, list]] = {c: ([], []) for c in CHANNELS}
        counts = {c: [] for c in CHANNELS}
        clip_start = [0]
        for clip in self.clips:
            for k in range(clip.n_tracks):
                joints.append(int(clip.joints[k]))
                row = []
                for c in CHANNELS:
                    ch = getattr(clip, c)
                    where = np.flatnonzero(ch.tracks == k)
                    if len(where):
                        i = int(where[0])
                        a, b = ch.offsets[i], ch.offsets[i + 1]
                        chans[c][0].append(ch.times[a:b])
                        chans[c][1].append(ch.values[a:b])
                        counts[c].append(b - a)
                        row.append(True)
                    else:
                        counts[c].append(0)
                        row.append(False)
                has.append(row)
            clip_start.append(len(joints))
        T = len(joints)
        self.track_joint = np.array(joints, dtype=np.int64)
        self.has = np.array(has, dtype=np.bool_).reshape(T, 4)
        self.clip_start = np.array(clip_start, dtype=np.int64)
        self.off = np.stack([np.concatenate([[0], np.cumsum(counts[c], dtype=np.int64)]) for c in CHANNELS]).astype(np.int64)

        def cat(c: str, shape: tuple[int, ...]) -> tuple[NDArray, NDArray]:
            t, v = chans[c]
            if not t:
                return np.zeros(1), np.zeros((1,) + shape)
            return np.ascontiguousarray(np.concatenate(t)), np.ascontiguousarray(np.concatenate(v).reshape((-1,) + shape))

        self.times_s, self.val_s = cat("scale", (3,))
        self.times_r, self.val_r = cat("rotation", (4,))
        self.times_p, self.val_p = cat("position", (3,))
        self.times_m, mv = cat("matrix", (4, 4))
        if self.has[:, 3].any():
            ms, mq, mt = decompose(mv)
            # each matrix track's keys on one hemisphere, so slerp takes the short way
            o = self.off[3]
            for tr in range(T):
                for i in range(int(o[tr]) + 1, int(o[tr + 1])):
                    if np.dot(mq[i], mq[i - 1]) < 0:
                        mq[i] = -mq[i]
        else:
            ms, mq, mt = np.ones((1, 3)), quat.identity(1), np.zeros((1, 3))
        self.ms, self.mq, self.mt = np.ascontiguousarray(ms), np.ascontiguousarray(mq), np.ascontiguousarray(mt)
        sk = self.animator.skeleton
        self.rest_s, self.rest_q, self.rest_t = (np.ascontiguousarray(x) for x in decompose(sk.rest))
        self.rest_local = np.ascontiguousarray(sk.rest)
        self.parents = np.ascontiguousarray(sk.parents, dtype=np.int64)
        b = self.binding
        self.bone_frames = np.ascontiguousarray(b.bone_frames, dtype=np.int64)
        self.offsets = np.ascontiguousarray(b.offsets)
        self.mesh_frame = -1 if b.mesh_frame is None else int(b.mesh_frame)
        dt = b.positions.dtype
        self.pos = np.ascontiguousarray(b.positions).reshape(-1)
        self.nrm = np.ascontiguousarray(b.normals if b.normals is not None else b.positions).reshape(-1)
        self.idx = np.ascontiguousarray(b.indices).reshape(-1)
        self.wts = np.ascontiguousarray(b.weights).reshape(-1)
        self.K = b.indices.shape[1]
        npal = b.n_bones + 1
        self.P = aligned_empty((self.n * npal * 16,), dt)
        self.NP = aligned_empty((self.n * npal * 16,), dt)
        self.P[:] = 0
        self.NP[:] = 0
        V = b.n_vertices
        self.positions = np.empty((self.n, V, 3), dt)
        self.normals = np.empty((self.n, V, 3), dt) if self.do_normals else np.zeros((1, 1, 3), dt)

    def ticks(self, times: ArrayLike, loop: bool | str = True) -> NDArray[np.float64]:
        """Seconds ``(n,)`` or ``(n, C)`` → bounded ticks ``(n, C)`` per clip."""
        t = np.asarray(times, dtype=np.float64)
        if t.ndim <= 1:
            t = np.broadcast_to(t.reshape(-1, 1) if t.ndim else t, (self.n, len(self.clips)))
        out = np.empty((self.n, len(self.clips)))
        for c, clip in enumerate(self.clips):
            out[:, c] = bound_ticks(t[:, c] * clip.ticks_per_second, clip.length, loop)
        return out

    def update_ticks(self, ticks: ArrayLike, weights: ArrayLike) -> tuple[NDArray, NDArray | None]:
        """Pose and skin every character from bounded ``ticks (n, C)`` and ``weights (n, C)``."""
        ticks = np.ascontiguousarray(np.broadcast_to(np.asarray(ticks, dtype=np.float64), (self.n, len(self.clips))))
        weights = np.ascontiguousarray(np.broadcast_to(np.asarray(weights, dtype=np.float64), (self.n, len(self.clips))))
        _kernel()(
            ticks, weights, self.clip_start, self.track_joint, self.has,
            self.off, self.times_s, self.val_s, self.times_r, self.val_r, self.times_p, self.val_p, self.times_m, self.ms, self.mq, self.mt,
            self.rest_s, self.rest_q, self.rest_t, self.rest_local, self.parents,
            self.bone_frames, self.offsets, self.mesh_frame,
            self.pos, self.nrm, self.idx, self.wts, self.K,
            self.P, self.NP, self.positions.reshape(-1), self.normals.reshape(-1), self.do_normals,
        )
        return self.positions, (self.normals if self.do_normals else None)

    def update(self, times: ArrayLike, weights: ArrayLike, loop: bool | str = True) -> tuple[NDArray, NDArray | None]:
        """Pose and skin every character at ``times`` seconds (``(n,)`` or ``(n, C)``) with ``weights (n, C)``."""
        return self.update_ticks(self.ticks(times, loop), weights)

    def palettes(self) -> NDArray:
        """The last update's bone palettes, ``(n, B + 1, 4, 4)``."""
        return self.P.reshape(self.n, -1, 4, 4)
