"""Many characters of one scene, sampled, blended and skinned per frame in two numba calls.

:class:`Crowd` packs the scene's clips (every channel's keys of every track, matrix keys split
into scale/rotation/translation once, so in-between poses stay rigid), the rest pose, the
skeleton and its skinned meshes into flat arrays. :meth:`Crowd.update` takes per-character clip
times and weights and runs, for chunks of characters on a thread pool (the numba kernels
release the GIL, so every core works):
key search and interpolation; blending -- ``mode="normalized"`` as
:func:`~.blending.blend_normalized` (per-joint weights normalised above 1, the rest pose filling
in below 1, quaternions sign-aligned and renormalised) or ``mode="book"``, the book's difference
blend :func:`~.blending.blend_book` (``L = O + Σ w·(A - O)``); per-clip joint ``masks``;
``additive`` clips layered on top as :func:`~.blending.blend_additive`; local-to-model; every
skinned mesh's bone palette (``offset @ combined``); then fused LBS of positions and normals for
every (character, mesh) pair (:mod:`._kernels`), written with non-temporal stores (``stream``). When a character's palette entries share one
``Pᵢ·Pᵢᵀ`` (rigid bones under one bind scale, as tiny.x) the normals come from the same blend as
the positions (exact, see :func:`.skinning.shared_normal_correction`); when that correction is
the mesh's rest-pose one (rigid animation), the normals premultiplied by it once are used. It equals
``SceneAnimator(scene, matrix_interpolation="rigid", normalize_rotations=True).evaluate_blend``
followed by skinning (tests check every mode against it), at a fraction of the cost.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cpus import usable_cpus
from ..math import quat
from .animator import SceneAnimator
from .sampling import CHANNELS, bound_ticks, decompose
from .skinning import SHARED_NORMAL_TOL, aligned_empty, shared_normal_correction

__all__ = ["Crowd"]


def _kernels():  # type: ignore[no-untyped-def]
    from ._kernels import crowd_pose_kernel, crowd_skin_kernel

    return crowd_pose_kernel, crowd_skin_kernel


class Crowd:
    """``n`` copies of a scene's character: its skinned meshes, the given animation sets.

    >>> crowd = Crowd(SceneAnimator(scene), ["walk", "wave"], n=1000)      # doctest: +SKIP
    >>> positions, normals = crowd.update(times, weights)                  # (n, V, 3) float32 each

    ``sets`` are the blended clips, ``additive`` the clips added on top (columns after ``sets`` in
    ``times``/``weights``); ``masks`` per-joint weights ``(F,)`` per column (a sequence aligned
    with the columns, or a mapping column → mask); ``reference`` the additive clips' reference
    locals ``(F, 4, 4)`` (default the rest pose); ``meshes`` the skinned meshes to pose (default
    all; ``mesh_index`` one). :attr:`positions`/:attr:`normals` are the first mesh's outputs,
    :meth:`mesh_output` any mesh's. ``threads`` is how many threads :meth:`update` runs chunks of characters on (default: the
    cores this process may use). ``stream`` writes the outputs with non-temporal stores (default):
    they bypass the caches, so a large crowd moves half the bytes (a plain store reads each line
    first) and two cores are not held back by memory; pass False when the outputs are small and
    read straight away (then they are still in cache).
    """

    def __init__(
        self,
        animator: SceneAnimator,
        sets: list[str | None] | None = None,
        n: int = 1,
        *,
        additive: Sequence[str | None] = (),
        mode: Literal["normalized", "book"] = "normalized",
        masks: Sequence[ArrayLike | None] | Mapping[int, ArrayLike] | None = None,
        reference: ArrayLike | None = None,
        meshes: Sequence[int] | None = None,
        mesh_index: int | None = None,
        normals: bool = True,
        threads: int | None = None,
        skin: bool = True,
        stream: bool = True,
    ) -> None:
        self.animator = animator
        self.n = int(n)
        if mode not in ("normalized", "book"):
            raise ValueError(f"unknown blend mode {mode!r} (expected 'normalized' or 'book')")
        self.mode = mode
        base = sets if sets is not None else [c.name for c in animator.clips]
        names = list(base) + list(additive)
        self.clips = [animator.clip(s) for s in names]
        if any(c is None for c in self.clips):
            raise KeyError(f"unknown animation set in {names!r}")
        self.additive = np.array([False] * len(base) + [True] * len(additive), dtype=np.bool_)
        F = len(animator.skeleton.parents)
        self.masks = np.ones((max(len(names), 1), F))
        if masks is not None:
            items = masks.items() if isinstance(masks, Mapping) else enumerate(masks)
            for c, mk in items:
                if mk is None:
                    continue
                if not 0 <= int(c) < len(names):
                    raise ValueError(f"mask for column {c}, but there are {len(names)} clip columns")
                mk = np.asarray(mk, dtype=np.float64)
                if mk.shape != (F,):
                    raise ValueError(f"mask for column {c} has shape {mk.shape}, expected ({F},) (one weight per frame)")
                self.masks[int(c)] = mk
        ref = animator.skeleton.rest if reference is None else np.asarray(reference, dtype=np.float64)
        if ref.shape != (F, 4, 4):
            raise ValueError(f"reference has shape {ref.shape}, expected ({F}, 4, 4)")
        self.ref_s, self.ref_q, self.ref_t = (np.ascontiguousarray(x) for x in decompose(ref))
        if mesh_index is not None:
            meshes = [mesh_index]
        if meshes is None:
            meshes = [i for i, b in enumerate(animator.skins) if b is not None]
            if not meshes:
                raise ValueError("the scene has no skinned mesh")
        for i in meshes:
            if not 0 <= i < len(animator.skins) or animator.skins[i] is None:
                raise ValueError(f"mesh {i} is not skinned")
        self.meshes = list(meshes)
        self.bindings = [animator.skins[i] for i in self.meshes]
        self.binding = self.bindings[0]
        self.mesh_index = self.meshes[0]
        self.do_normals = bool(normals and all(b.normals is not None for b in self.bindings))
        self.threads = threads
        #: True: the outputs are written with non-temporal stores (they bypass the caches: a 1000-Tiny
        #: crowd writes ~106 MB a frame, and a normal store reads each line before writing it)
        self.stream = bool(stream)
        #: False: :meth:`update` poses and builds palettes only (GPU skinning draws from :meth:`palettes`)
        self.skin = bool(skin)
        self._pool: ThreadPoolExecutor | None = None
        self._pool_size = 0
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
        bs = self.bindings
        self.bone_frames = np.ascontiguousarray(np.concatenate([b.bone_frames for b in bs]), dtype=np.int64)
        self.offsets = np.ascontiguousarray(np.concatenate([b.offsets for b in bs]))
        self.pal_start = np.concatenate([[0], np.cumsum([b.n_bones + 1 for b in bs])]).astype(np.int64)
        self.mesh_frames = np.array([-1 if b.mesh_frame is None else int(b.mesh_frame) for b in bs], dtype=np.int64)
        self.vert_start = np.concatenate([[0], np.cumsum([b.n_vertices for b in bs])]).astype(np.int64)
        self.infl_start = np.concatenate([[0], np.cumsum([b.indices.size for b in bs])]).astype(np.int64)
        self.Ks = np.array([b.indices.shape[1] for b in bs], dtype=np.int64)
        dt = np.result_type(*[b.positions.dtype for b in bs])
        itype = np.result_type(*[b.indices.dtype for b in bs])
        self.pos = np.ascontiguousarray(np.concatenate([b.positions.reshape(-1) for b in bs]), dtype=dt)
        self.nrm = np.ascontiguousarray(np.concatenate([(b.normals if b.normals is not None else b.positions).reshape(-1) for b in bs]), dtype=dt)
        self.idx = np.ascontiguousarray(np.concatenate([b.indices.reshape(-1) for b in bs]), dtype=itype)
        self.wts = np.ascontiguousarray(np.concatenate([b.weights.reshape(-1) for b in bs]), dtype=dt)
        N, M, F = self.n, len(bs), len(self.parents)
        ptot = int(self.pal_start[-1])
        self.P = aligned_empty((N * ptot * 16,), dt)
        self.NP = aligned_empty((N * ptot * 16,), dt)
        self.P[:] = 0
        self.NP[:] = 0
        self.G = np.zeros(N * M * 12, dt)
        self.shared = np.zeros(N * M, np.bool_)
        #: local and combined (model) matrices of every character after :meth:`update`, ``(n, F, 4, 4)``
        self.local = np.zeros((N, F, 4, 4))
        self.model = np.zeros((N, F, 4, 4))
        # each mesh's usual normal correction (its rest pose's; rigid animation keeps it) and its
        # normals times it, so characters whose correction matches skip that product per vertex
        self.G_ref = np.full(M * 12, np.nan, dt)
        self.nrm_g = self.nrm.copy()
        if self.do_normals:
            for m, b in enumerate(bs):
                ok, g = shared_normal_correction(b.full_palette(sk.model())[None])
                if ok[0]:
                    self.G_ref[12 * m : 12 * m + 12] = g[0].reshape(-1)
                    a, V = 3 * int(self.vert_start[m]), b.n_vertices
                    n3 = self.nrm[a : a + 3 * V].reshape(V, 3).astype(np.float64)
                    self.nrm_g[a : a + 3 * V] = (n3 @ self.G_ref[12 * m : 12 * m + 12].reshape(3, 4)[:, :3].astype(np.float64)).reshape(-1)
        vtot = int(self.vert_start[-1])
        # 64-byte aligned: the streaming stores need each 64-vertex block of a mesh 32-byte aligned
        self._out_p = aligned_empty((N * vtot * 3,), dt)
        self._out_n = aligned_empty((N * vtot * 3,), dt) if self.do_normals else np.zeros(3, dt)
        self.mesh_positions: list[NDArray] = []
        self.mesh_normals: list[NDArray | None] = []
        for m, b in enumerate(bs):
            a, V = N * int(self.vert_start[m]) * 3, b.n_vertices
            self.mesh_positions.append(self._out_p[a : a + N * V * 3].reshape(N, V, 3))
            self.mesh_normals.append(self._out_n[a : a + N * V * 3].reshape(N, V, 3) if self.do_normals else None)
        self.positions = self.mesh_positions[0]
        self.normals = self.mesh_normals[0] if self.do_normals else np.zeros((1, 1, 3), dt)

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
        C = len(self.clips)
        ticks = np.ascontiguousarray(np.broadcast_to(np.asarray(ticks, dtype=np.float64), (self.n, C)))
        weights = np.ascontiguousarray(np.broadcast_to(np.asarray(weights, dtype=np.float64), (self.n, C)))
        pose_k, skin_k = _kernels()
        N = self.n

        def work(n0: int, n1: int) -> None:
            pose_k(
                ticks, weights, 1 if self.mode == "book" else 0,
                self.clip_start, self.track_joint, self.has, self.additive, self.masks,
                self.off, self.times_s, self.val_s, self.times_r, self.val_r, self.times_p, self.val_p, self.times_m, self.ms, self.mq, self.mt,
                self.rest_s, self.rest_q, self.rest_t, self.rest_local, self.parents, self.ref_s, self.ref_q, self.ref_t,
                self.bone_frames, self.offsets, self.pal_start, self.mesh_frames, self.do_normals, SHARED_NORMAL_TOL,
                self.local, self.model, self.P, self.NP, self.G, self.shared, n0, n1,
            )
            if not self.skin:
                return
            skin_k(
                N, self.pal_start, self.vert_start, self.infl_start, self.Ks, self.pos, self.nrm, self.idx, self.wts,
                self.P, self.NP, self.G, self.shared, self._out_p, self._out_n, self.do_normals, n0, n1, self.G_ref, self.nrm_g,
                self.stream,
            )

        threads = self._threads()
        if threads <= 1 or N < 2:
            work(0, N)
        else:
            # chunks of characters on a thread pool (the kernels release the GIL): a few chunks per
            # thread, taken as threads free up, so a thread the OS preempts does not hold the frame
            if self._pool is None or self._pool_size != threads:
                self.close()
                self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="kinema-crowd")
                self._pool_size = threads
            chunks = min(N, 4 * threads)
            bounds = [N * i // chunks for i in range(chunks + 1)]
            for f in [self._pool.submit(work, a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]:
                f.result()
        return self.positions, (self.normals if self.do_normals else None)

    def _threads(self) -> int:
        if self.threads is not None:
            return max(1, int(self.threads))
        return usable_cpus()

    def close(self) -> None:
        """Stop the worker threads (a later :meth:`update` starts them again)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def update(self, times: ArrayLike, weights: ArrayLike, loop: bool | str = True) -> tuple[NDArray, NDArray | None]:
        """Pose and skin every character at ``times`` seconds (``(n,)`` or ``(n, C)``) with ``weights (n, C)``."""
        return self.update_ticks(self.ticks(times, loop), weights)

    def mesh_output(self, mesh_index: int) -> tuple[NDArray, NDArray | None]:
        """The last update's ``(positions, normals)`` ``(n, V, 3)`` of scene mesh ``mesh_index``."""
        if mesh_index not in self.meshes:
            raise ValueError(f"mesh {mesh_index} is not posed by this crowd (it has {self.meshes})")
        m = self.meshes.index(mesh_index)
        return self.mesh_positions[m], self.mesh_normals[m]

    def palettes(self, mesh_index: int | None = None) -> NDArray:
        """The last update's bone palettes of a mesh (default the first), ``(n, B + 1, 4, 4)``."""
        m = 0 if mesh_index is None else self.meshes.index(mesh_index)
        allp = self.P.reshape(self.n, -1, 4, 4)
        return allp[:, int(self.pal_start[m]) : int(self.pal_start[m + 1])]
