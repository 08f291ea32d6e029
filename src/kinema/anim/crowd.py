"""Many characters of one scene, sampled, blended and skinned per frame in one numba call.

:class:`Crowd` packs the scene's clips (every channel's keys of every track, matrix keys split
into scale/rotation/translation once, so in-between poses stay rigid), the rest pose, the
skeleton and one skinned mesh into flat arrays. :meth:`Crowd.update` takes per-character clip
times and weights and runs, for every character: key search and interpolation, normalised
blending (as :func:`~.blending.blend_normalized`: per-joint weights normalised above 1, the rest
pose filling in below 1, quaternions sign-aligned and renormalised), local-to-model, bone
palettes (``offset @ combined`` plus the inverse-transpose for normals) and fused LBS of
positions and normals (:mod:`._simd`). It equals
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

_KERNEL = None


def _kernel():  # type: ignore[no-untyped-def]
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL
    import numba

    from ._simd import blend_transform_normal, blend_transform_point

    njit = numba.njit(cache=True, boundscheck=False, nogil=True, fastmath=False)

    @njit
    def search(times, lo, hi, t):  # type: ignore[no-untyped-def]
        # last key in [lo, hi) with time <= t (lo if none), the next one, and s in [0, 1]
        a = lo
        b = hi - 1
        if t <= times[a]:
            k1 = a
        elif t >= times[b]:
            k1 = b
        else:
            while b - a > 1:
                m = (a + b) // 2
                if times[m] <= t:
                    a = m
                else:
                    b = m
            k1 = a
        k2 = k1 + 1 if k1 + 1 < hi else k1
        dt = times[k2] - times[k1]
        if dt == 0.0:
            dt = 1.0
        s = (t - times[k1]) / dt
        if s < 0.0:
            s = 0.0
        elif s > 1.0:
            s = 1.0
        return k1, k2, s

    @njit
    def slerp(qs, k1, k2, s, out):  # type: ignore[no-untyped-def]
        d = qs[k1, 0] * qs[k2, 0] + qs[k1, 1] * qs[k2, 1] + qs[k1, 2] * qs[k2, 2] + qs[k1, 3] * qs[k2, 3]
        sign = 1.0
        if d < 0.0:
            sign = -1.0
            d = -d
        if 1.0 - d > 0.001:
            th = np.arccos(min(d, 1.0))
            st = np.sin(th)
            w1 = np.sin((1.0 - s) * th) / st
            w2 = np.sin(s * th) / st
        else:
            w1 = 1.0 - s
            w2 = s
        w2 *= sign
        n = 0.0
        for i in range(4):
            out[i] = w1 * qs[k1, i] + w2 * qs[k2, i]
            n += out[i] * out[i]
        n = np.sqrt(n)
        if n > 0:
            for i in range(4):
                out[i] /= n

    @njit
    def compose(s, q, t, m):  # type: ignore[no-untyped-def]
        x, y, z, w = q[0], q[1], q[2], q[3]
        m[0, 0] = (1 - 2 * (y * y + z * z)) * s[0]
        m[0, 1] = 2 * (x * y + z * w) * s[0]
        m[0, 2] = 2 * (x * z - y * w) * s[0]
        m[1, 0] = 2 * (x * y - z * w) * s[1]
        m[1, 1] = (1 - 2 * (x * x + z * z)) * s[1]
        m[1, 2] = 2 * (y * z + x * w) * s[1]
        m[2, 0] = 2 * (x * z + y * w) * s[2]
        m[2, 1] = 2 * (y * z - x * w) * s[2]
        m[2, 2] = (1 - 2 * (x * x + y * y)) * s[2]
        m[0, 3] = 0.0
        m[1, 3] = 0.0
        m[2, 3] = 0.0
        m[3, 0] = t[0]
        m[3, 1] = t[1]
        m[3, 2] = t[2]
        m[3, 3] = 1.0

    @njit
    def matmul4(a, b, out):  # type: ignore[no-untyped-def]
        for i in range(4):
            for j in range(4):
                out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j] + a[i, 3] * b[3, j]

    @njit
    def crowd_kernel(  # type: ignore[no-untyped-def]
        ticks, weights,                       # (N, C) bounded ticks, weights
        clip_start, track_joint, has,         # (C+1,), (T,), (T, 4) channels s, r, p, m
        off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
        rest_s, rest_q, rest_t, rest_local, parents,
        bone_frames, offsets, mesh_frame,
        pos, nrm, idx, wts, K,
        P, NP, out_p, out_n, do_normals,
    ):
        N = ticks.shape[0]
        C = ticks.shape[1]
        F = parents.shape[0]
        B = bone_frames.shape[0]
        V = pos.shape[0] // 3
        acc = np.zeros((F, 11))
        local = np.empty((F, 4, 4))
        model = np.empty((F, 4, 4))
        pal = np.empty((4, 4))
        s3 = np.empty(3)
        q4 = np.empty(4)
        t3 = np.empty(3)
        qm = np.empty(4)
        m1 = np.empty((4, 4))
        m2 = np.empty((4, 4))
        m3 = np.empty((4, 4))
        npal = B + 1
        for n in range(N):
            acc[:, :] = 0.0
            for c in range(C):
                w = weights[n, c]
                if w <= 0.0:
                    continue
                T = ticks[n, c]
                for tr in range(clip_start[c], clip_start[c + 1]):
                    j = track_joint[tr]
                    s3[0] = 1.0
                    s3[1] = 1.0
                    s3[2] = 1.0
                    q4[0] = 0.0
                    q4[1] = 0.0
                    q4[2] = 0.0
                    q4[3] = 1.0
                    t3[0] = 0.0
                    t3[1] = 0.0
                    t3[2] = 0.0
                    if has[tr, 0]:
                        k1, k2, s = search(times_s, off[0, tr], off[0, tr + 1], T)
                        for i in range(3):
                            s3[i] = val_s[k1, i] + s * (val_s[k2, i] - val_s[k1, i])
                    if has[tr, 1]:
                        k1, k2, s = search(times_r, off[1, tr], off[1, tr + 1], T)
                        slerp(val_r, k1, k2, s, q4)
                    if has[tr, 2]:
                        k1, k2, s = search(times_p, off[2, tr], off[2, tr + 1], T)
                        for i in range(3):
                            t3[i] = val_p[k1, i] + s * (val_p[k2, i] - val_p[k1, i])
                    if has[tr, 3]:
                        k1, k2, s = search(times_m, off[3, tr], off[3, tr + 1], T)
                        slerp(mq, k1, k2, s, qm)
                        if has[tr, 0] or has[tr, 1] or has[tr, 2]:
                            # S·R·T·Mkey: compose both, multiply, split again
                            compose(s3, q4, t3, m1)
                            for i in range(3):
                                s3[i] = ms[k1, i] + s * (ms[k2, i] - ms[k1, i])
                                t3[i] = mt[k1, i] + s * (mt[k2, i] - mt[k1, i])
                            compose(s3, qm, t3, m2)
                            matmul4(m1, m2, m3)
                            for i in range(3):
                                s3[i] = np.sqrt(m3[i, 0] ** 2 + m3[i, 1] ** 2 + m3[i, 2] ** 2)
                                t3[i] = m3[3, i]
                            # rotation of the product (rows normalised), Shepperd's method
                            r00 = m3[0, 0] / s3[0]
                            r11 = m3[1, 1] / s3[1]
                            r22 = m3[2, 2] / s3[2]
                            r01 = m3[0, 1] / s3[0]
                            r10 = m3[1, 0] / s3[1]
                            r02 = m3[0, 2] / s3[0]
                            r20 = m3[2, 0] / s3[2]
                            r12 = m3[1, 2] / s3[1]
                            r21 = m3[2, 1] / s3[2]
                            tr_ = r00 + r11 + r22
                            if tr_ > 0:
                                h = np.sqrt(1.0 + tr_) * 2
                                q4[3] = 0.25 * h
                                q4[0] = (r12 - r21) / h
                                q4[1] = (r20 - r02) / h
                                q4[2] = (r01 - r10) / h
                            elif r00 > r11 and r00 > r22:
                                h = np.sqrt(1.0 + r00 - r11 - r22) * 2
                                q4[3] = (r12 - r21) / h
                                q4[0] = 0.25 * h
                                q4[1] = (r01 + r10) / h
                                q4[2] = (r02 + r20) / h
                            elif r11 > r22:
                                h = np.sqrt(1.0 + r11 - r00 - r22) * 2
                                q4[3] = (r20 - r02) / h
                                q4[0] = (r01 + r10) / h
                                q4[1] = 0.25 * h
                                q4[2] = (r12 + r21) / h
                            else:
                                h = np.sqrt(1.0 + r22 - r00 - r11) * 2
                                q4[3] = (r01 - r10) / h
                                q4[0] = (r02 + r20) / h
                                q4[1] = (r12 + r21) / h
                                q4[2] = 0.25 * h
                        else:
                            for i in range(3):
                                s3[i] = ms[k1, i] + s * (ms[k2, i] - ms[k1, i])
                                t3[i] = mt[k1, i] + s * (mt[k2, i] - mt[k1, i])
                            for i in range(4):
                                q4[i] = qm[i]
                    d = q4[0] * rest_q[j, 0] + q4[1] * rest_q[j, 1] + q4[2] * rest_q[j, 2] + q4[3] * rest_q[j, 3]
                    sg = w if d >= 0.0 else -w
                    for i in range(3):
                        acc[j, i] += w * s3[i]
                        acc[j, 7 + i] += w * t3[i]
                    for i in range(4):
                        acc[j, 3 + i] += sg * q4[i]
                    acc[j, 10] += w
            # blend -> local, then local -> model
            for j in range(F):
                W = acc[j, 10]
                if W <= 0.0:
                    for a in range(4):
                        for b in range(4):
                            local[j, a, b] = rest_local[j, a, b]
                else:
                    fill = 1.0 - W if W < 1.0 else 0.0
                    norm = W if W > 1.0 else 1.0
                    for i in range(3):
                        s3[i] = (acc[j, i] + fill * rest_s[j, i]) / norm
                        t3[i] = (acc[j, 7 + i] + fill * rest_t[j, i]) / norm
                    qn = 0.0
                    for i in range(4):
                        q4[i] = acc[j, 3 + i] + fill * rest_q[j, i]
                        qn += q4[i] * q4[i]
                    qn = np.sqrt(qn)
                    for i in range(4):
                        q4[i] /= qn
                    compose(s3, q4, t3, local[j])
                p = parents[j]
                if p < 0:
                    for a in range(4):
                        for b in range(4):
                            model[j, a, b] = local[j, a, b]
                else:
                    matmul4(local[j], model[p], model[j])
            # palettes (16 floats per entry) and inverse-transpose palettes for normals
            po = n * npal * 16
            for b in range(npal):
                if b < B:
                    f = bone_frames[b]
                    if f >= 0:
                        matmul4(offsets[b], model[f], pal)
                    else:
                        for a in range(4):
                            for c2 in range(4):
                                pal[a, c2] = offsets[b, a, c2]
                elif mesh_frame >= 0:
                    for a in range(4):
                        for c2 in range(4):
                            pal[a, c2] = model[mesh_frame, a, c2]
                else:
                    for a in range(4):
                        for c2 in range(4):
                            pal[a, c2] = 1.0 if a == c2 else 0.0
                o = po + 16 * b
                for a in range(4):
                    for c2 in range(4):
                        P[o + 4 * a + c2] = pal[a, c2]
                if do_normals:
                    # cofactor rows (crosses of the other rows) / determinant
                    c00 = pal[1, 1] * pal[2, 2] - pal[1, 2] * pal[2, 1]
                    c01 = pal[1, 2] * pal[2, 0] - pal[1, 0] * pal[2, 2]
                    c02 = pal[1, 0] * pal[2, 1] - pal[1, 1] * pal[2, 0]
                    c10 = pal[2, 1] * pal[0, 2] - pal[2, 2] * pal[0, 1]
                    c11 = pal[2, 2] * pal[0, 0] - pal[2, 0] * pal[0, 2]
                    c12 = pal[2, 0] * pal[0, 1] - pal[2, 1] * pal[0, 0]
                    c20 = pal[0, 1] * pal[1, 2] - pal[0, 2] * pal[1, 1]
                    c21 = pal[0, 2] * pal[1, 0] - pal[0, 0] * pal[1, 2]
                    c22 = pal[0, 0] * pal[1, 1] - pal[0, 1] * pal[1, 0]
                    det = pal[0, 0] * c00 + pal[0, 1] * c01 + pal[0, 2] * c02
                    inv = 1.0 / det if det != 0.0 else 1.0
                    NP[o + 0] = c00 * inv
                    NP[o + 1] = c01 * inv
                    NP[o + 2] = c02 * inv
                    NP[o + 4] = c10 * inv
                    NP[o + 5] = c11 * inv
                    NP[o + 6] = c12 * inv
                    NP[o + 8] = c20 * inv
                    NP[o + 9] = c21 * inv
                    NP[o + 10] = c22 * inv
            # skin
            do = n * V * 3
            if do_normals:
                for v in range(V):
                    blend_transform_point(P, po, idx, wts, v * K, K, pos, 3 * v, out_p, do + 3 * v)
                    blend_transform_normal(NP, po, idx, wts, v * K, K, nrm, 3 * v, out_n, do + 3 * v)
            else:
                for v in range(V):
                    blend_transform_point(P, po, idx, wts, v * K, K, pos, 3 * v, out_p, do + 3 * v)

    _KERNEL = crowd_kernel
    return _KERNEL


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
