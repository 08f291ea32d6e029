"""Locomotion for many characters: a blend space, root motion and feet on the ground, in one step.

:class:`Locomotion` keeps, for ``N`` characters, a blended phase and a world matrix. Each
:meth:`Locomotion.step` advances the phase by the blend space's cycle, moves the characters by the
blended root motion (the clips drive the travel, so the feet do not slide), blends the pose in
place and, given a ground ``height(x, z)``, plants the feet with two-bone IK (the pelvis drops
when a foot is downhill). Steering (a path, a controller) changes the heading with
:meth:`Locomotion.turn` or sets ``world`` directly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .animator import Pose, SceneAnimator
from .blendspace import BlendSpace
from .ik import Leg, place_feet
from .rootmotion import motion_matrix

__all__ = ["Locomotion", "legs_of"]

F64 = NDArray[np.float64]


def legs_of(animator: SceneAnimator, sides: Sequence[str] = ("L", "R"), forward: tuple[float, float, float] = (0.0, 0.0, -1.0)) -> list[Leg]:
    """The legs of a skeleton by canonical names (thigh, shin, foot per side): built-in, Biped, Mixamo..."""
    from .retarget import canonical_name

    sk = animator.skeleton
    found: dict[str, int] = {}
    for j, n in enumerate(sk.names):
        c = canonical_name(n)
        if c is not None and c not in found:
            found[c] = j
    legs = []
    for s in sides:
        s = s.lower()
        try:
            legs.append(Leg(found[f"{s}_thigh"], found[f"{s}_shin"], found[f"{s}_foot"], forward))
        except KeyError as e:
            raise KeyError(f"no {e.args[0]} bone in the skeleton") from None
    return legs


class Locomotion:
    """``n`` characters moving through ``space`` (built with ``root_motion=True``)."""

    def __init__(
        self,
        space: BlendSpace,
        n: int = 1,
        *,
        legs: Sequence[Leg] | None = None,
        height: Callable[[F64, F64], F64] | None = None,
        pelvis: str | None = "Hips",
        world: ArrayLike | None = None,
        soft: float = 0.02,
    ) -> None:
        if not space.root_motion:
            raise ValueError("Locomotion needs a blend space built with root_motion=True")
        self.space = space
        self.animator = space.animator
        self.n = n
        self.phase = np.zeros(n)
        self.world = np.broadcast_to(np.eye(4) if world is None else np.asarray(world, dtype=np.float64), (n, 4, 4)).copy()
        self.legs = list(legs) if legs is not None else (legs_of(self.animator) if height is not None else [])
        self.height = height
        self.pelvis = None if pelvis is None else self.animator.skeleton.index(pelvis)
        self.soft = soft
        self.travelled = np.zeros(n)

    def turn(self, yaw: ArrayLike) -> None:
        """Turn every character about its own position by ``yaw`` radians (RotationY sense)."""
        R = motion_matrix(np.broadcast_to(np.asarray(yaw, dtype=np.float64), (self.n,)), 0.0, 0.0)
        pos = self.world[:, 3, :3].copy()
        self.world[:, 3, :3] = 0.0
        self.world = R @ self.world
        self.world[:, 3, :3] = pos

    def step(self, params: ArrayLike, dt: float) -> Pose:
        """Advance ``dt`` seconds at ``params`` (speed ``(n,)`` or velocity ``(n, 2)``); the new pose."""
        p0 = self.phase
        p1 = self.space.advance(p0, params, dt)
        D = self.space.root_delta(p0, p1, params)
        self.travelled += np.hypot(D[:, 3, 0], D[:, 3, 2])
        self.world = D @ self.world
        self.phase = p1
        return self.pose(params)

    def pose(self, params: ArrayLike) -> Pose:
        """The pose at the current phase (feet placed when a ground ``height`` was given)."""
        pose = self.space.pose(self.phase, params)
        if self.height is None or not self.legs:
            return pose
        ground = self.height
        local, model, _ = place_feet(self.animator.skeleton, pose.local, pose.model, self.legs, ground, world=self.world, pelvis=self.pelvis, soft=self.soft)
        return Pose(local, model, pose.ticks, pose.weight_sum)


class HeightField:
    """Ground heights on a regular grid (``heights[iz, ix]`` at ``x0 + ix·cell``, ``z0 + iz·cell``),
    bilinear in between: what the compiled IK reads. :meth:`sample` grids any ``height(x, z)``."""

    def __init__(self, heights: ArrayLike, x0: float, z0: float, cell: float) -> None:
        self.heights = np.ascontiguousarray(heights, dtype=np.float64)
        self.x0, self.z0, self.cell = float(x0), float(z0), float(cell)

    @classmethod
    def sample(cls, height: Callable[[F64, F64], F64], lo: tuple[float, float], hi: tuple[float, float], cell: float) -> "HeightField":
        xs = np.arange(lo[0], hi[0] + cell, cell)
        zs = np.arange(lo[1], hi[1] + cell, cell)
        xx, zz = np.meshgrid(xs, zs)
        return cls(np.asarray(height(xx, zz), dtype=np.float64), lo[0], lo[1], cell)

    def __call__(self, x: ArrayLike, z: ArrayLike) -> F64:
        x, z = np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64)
        nz, nx = self.heights.shape
        fx = np.clip((x - self.x0) / self.cell, 0.0, nx - 1.000001)
        fz = np.clip((z - self.z0) / self.cell, 0.0, nz - 1.000001)
        ix, iz = fx.astype(np.int64), fz.astype(np.int64)
        sx, sz = fx - ix, fz - iz
        h = self.heights
        h0 = h[iz, ix] * (1 - sx) + h[iz, ix + 1] * sx
        h1 = h[iz + 1, ix] * (1 - sx) + h[iz + 1, ix + 1] * sx
        return h0 * (1 - sz) + h1 * sz


class CompiledLocomotion(Locomotion):
    """:class:`Locomotion` with the pose (blend, root motion removal, foot IK on a :class:`HeightField`)
    in one numba call over all characters (:mod:`._loco_kernels`, parallel over characters).

    The clips must use scale/rotation/translation keys (matrix keys: use :class:`Locomotion`) and
    the space translation-only root motion (``root_yaw=False``). Equals :class:`Locomotion` with the
    same height field (tests check it).
    """

    def __init__(self, space: BlendSpace, n: int = 1, *, legs: Sequence[Leg] | None = None, height: HeightField | None = None,
                 pelvis: str | None = "Hips", world: ArrayLike | None = None, soft: float = 0.02) -> None:
        if height is not None and not isinstance(height, HeightField):
            raise TypeError("CompiledLocomotion needs a HeightField (HeightField.sample(fn, lo, hi, cell))")
        if space.root_yaw:
            raise ValueError("CompiledLocomotion supports translation-only root motion (root_yaw=False)")
        super().__init__(space, n, legs=legs, height=height, pelvis=pelvis, world=world, soft=soft)
        self._pack()

    def _pack(self) -> None:
        from .sampling import decompose

        sp, an = self.space, self.animator
        sk = an.skeleton
        tj, ro, rn, rt, rv, po, pn, pt, pv, so, sn, st, sv = ([] for _ in range(13))
        t0, t1 = [], []
        shared_t, shared_off, shared_n = [], [], []
        counts = {"r": 0, "p": 0, "s": 0}
        for clip in sp.clips:
            if len(clip.matrix):
                raise ValueError(f"clip {clip.name!r} has matrix keys: use Locomotion (NumPy) for it")
            t0.append(len(tj))
            per = {a: {} for a in range(clip.n_tracks)}
            for key, ch in (("r", clip.rotation), ("p", clip.position), ("s", clip.scale)):
                for c, a in enumerate(ch.tracks):
                    per[int(a)][key] = (ch.times[ch.offsets[c]:ch.offsets[c + 1]], ch.values[ch.offsets[c]:ch.offsets[c + 1]])
            all_times = [tt for a in range(clip.n_tracks) for tt, _ in per[a].values()]
            same = bool(all_times) and all(len(x) == len(all_times[0]) and np.array_equal(x, all_times[0]) for x in all_times)
            shared_off.append(sum(len(x) for x in shared_t))
            shared_n.append(len(all_times[0]) if same else 0)
            if same:
                shared_t.append(all_times[0])
            for a in range(clip.n_tracks):
                tj.append(int(clip.joints[a]))
                for key, off, num, tl, vl in (("r", ro, rn, rt, rv), ("p", po, pn, pt, pv), ("s", so, sn, st, sv)):
                    if key in per[a]:
                        tt, vv = per[a][key]
                        off.append(counts[key])
                        num.append(len(tt))
                        tl.append(tt)
                        vl.append(vv)
                        counts[key] += len(tt)
                    else:
                        off.append(0)
                        num.append(0)
            t1.append(len(tj))

        def cat(times, vals, width):
            return (np.concatenate(times) if times else np.zeros(1), np.ascontiguousarray(np.concatenate(vals) if vals else np.zeros((1, width))))

        self._rot = cat(rt, rv, 4)
        self._pos = cat(pt, pv, 3)
        self._scl = cat(st, sv, 3)
        self._tracks = tuple(np.asarray(x, dtype=np.int64) for x in (tj, ro, rn, po, pn, so, sn))
        self._clip_ranges = (np.asarray(t0, np.int64), np.asarray(t1, np.int64))
        self._shared = (np.concatenate(shared_t) if shared_t else np.zeros(1), np.asarray(shared_off, np.int64), np.asarray(shared_n, np.int64))
        self._length = np.array([c.length for c in sp.clips])
        K = max([len(m) for m in sp.markers if m is not None] + [1])
        self._markers = np.zeros((len(sp.clips), K))
        self._n_markers = np.zeros(len(sp.clips), np.int64)
        for c, m in enumerate(sp.markers):
            if m is not None and sp.sync:
                self._markers[c, : len(m)] = m
                self._n_markers[c] = len(m)
        S = len(sp._tracks[0].times)
        self._rm = (np.stack([tr.times for tr in sp._tracks]), np.stack([tr.offset[:, 0] for tr in sp._tracks]),
                    np.stack([tr.offset[:, 1] for tr in sp._tracks]), np.array([tr.period for tr in sp._tracks]))
        assert self._rm[0].shape[1] == S
        rest = np.ascontiguousarray(sk.rest)
        rs, rq, rtt = decompose(rest)
        self._rest = (rest, rs, rq, rtt)
        self._parents = np.asarray(sk.parents, np.int64)
        self._sub_end = np.array([sk.frames.subtree(j).stop for j in range(len(sk))], np.int64)
        legs = self.legs
        self._legs = np.array([[lg.hip, lg.knee, lg.ankle] for lg in legs], np.int64).reshape(-1, 3)
        self._forward = np.array([lg.forward for lg in legs], np.float64).reshape(-1, 3)
        self._local = np.empty((self.n, len(sk), 4, 4))
        self._model = np.empty((self.n, len(sk), 4, 4))

    def pose(self, params: ArrayLike) -> Pose:
        from ._loco_kernels import loco_kernel

        w = np.ascontiguousarray(self.space.weights(params), dtype=np.float64).reshape(self.n, -1)
        hf = self.height if self.height is not None else HeightField(np.zeros((2, 2)), 0.0, 0.0, 1.0)
        rest, rs, rq, rt = self._rest
        tj, ro, rn, po, pn, so, sn = self._tracks
        loco_kernel(
            np.ascontiguousarray(self.phase, dtype=np.float64), w, float(self.space.threshold),
            self._clip_ranges[0], self._clip_ranges[1], self._length, self._markers, self._n_markers, *self._shared,
            tj, ro, rn, self._rot[0], self._rot[1], po, pn, self._pos[0], self._pos[1], so, sn, self._scl[0], self._scl[1],
            int(self.space.root_joint), *self._rm,
            rest, rs, rq, rt, self._parents, self._sub_end, bool(self.animator.normalize_rotations),
            np.ascontiguousarray(self.world), self._legs, self._forward, -1 if self.pelvis is None else int(self.pelvis),
            hf.heights, hf.x0, hf.z0, hf.cell, float(self.soft), self.height is not None and len(self.legs) > 0,
            self._local, self._model,
        )
        return Pose(self._local, self._model)
