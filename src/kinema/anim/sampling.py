"""Key-framed clips as structure-of-arrays, sampled into local matrices (spec ch04-06 §5.4–5.6).

A :class:`Clip` is an :class:`~kinema.scene.AnimationSet` bound to a skeleton by frame name
(case-sensitive, first match, like D3DX ``Find``). Each channel -- scale, rotation, position,
matrix -- keeps all of its tracks' keys in one array with per-track offsets, so one call samples
every track of the clip, for one time or for many characters' times at once.

Sampling is the book's ``Update`` (CD ``cAnimationCollection::Update``):

* key search ``k1`` = last key with ``T >= time`` (first key if none), ``k2 = k1 + 1`` (or
  ``k1`` at the end), ``s = (T - t1) / (t2 - t1)`` in float (``dt = 0`` counts as 1);
* vector keys lerp, rotation keys ``D3DXQuaternionSlerp``, matrix keys element-wise lerp;
* a track's local matrix is ``S · R · T · Mkey`` of the channels it has.

Options on top: ``clamp`` (default) keeps ``s`` in ``[0, 1]`` (the CD code extrapolates before the
first key); ``matrix_interpolation="rigid"`` decomposes matrix keys into scale/rotation/translation
so in-between poses stay rigid; ``normalize_rotations`` (default on) makes every rotation key a
unit quaternion before slerp and renormalises the result, so a bone's rotation is a rotation
(exporters write keys with norms down to 0.998; Irrlicht and glTF normalise them). ``False`` is
the book's D3DX behaviour: keys and slerp results used as they are (a limb shrinks by the norm²).

Time: the loop bounds of :func:`bound_ticks` -- ``"book"`` wraps with period ``length + 1`` only
once ``T > length`` (T7: 5000 → 39), plus ``"repeat"``, ``"pingpong"``, ``"clamp"``/``"once"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..math import mat4, quat
from ..scene import AnimationSet, KeyTrack
from ..timing import DEFAULT_TICKS_PER_SECOND, LOOP_MODES, LoopMode, bound_ticks, loop_mode  # noqa: F401 (re-exported)
from .skeleton import Skeleton

__all__ = ["Clip", "ChannelKeys", "bound_ticks", "loop_mode", "LOOP_MODES", "CHANNELS"]

F64 = NDArray[np.float64]
CHANNELS: tuple[str, ...] = ("scale", "rotation", "position", "matrix")


@dataclass(eq=False)
class ChannelKeys:
    """One channel's keys for every track of a clip that has it.

    ``tracks[c]`` is the clip-animation index of track ``c``; its keys are
    ``times[offsets[c]:offsets[c + 1]]`` (ascending) and the matching ``values``.
    """

    tracks: NDArray[np.intp]
    offsets: NDArray[np.int64]
    times: F64
    values: F64
    _shifted: F64 = field(init=False, repr=False)
    _span: float = field(init=False, repr=False)
    _lo: float = field(init=False, repr=False)
    _hi: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.tracks)
        counts = np.diff(self.offsets)
        self._lo = float(self.times.min()) if len(self.times) else 0.0
        self._hi = float(self.times.max()) if len(self.times) else 0.0
        # Every track's times shifted into its own window, so one searchsorted finds all k1.
        self._span = self._hi - self._lo + 4.0
        track_of_key = np.repeat(np.arange(n), counts)
        self._shifted = self.times + track_of_key * self._span

    @classmethod
    def build(cls, tracks: list[tuple[int, KeyTrack]], value_shape: tuple[int, ...]) -> "ChannelKeys":
        idx = np.array([a for a, _ in tracks], dtype=np.intp)
        counts = np.array([len(t) for _, t in tracks], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        if tracks:
            times = np.concatenate([t.times for _, t in tracks])
            values = np.concatenate([np.asarray(t.values, dtype=np.float64).reshape((len(t),) + value_shape) for _, t in tracks])
        else:
            times = np.zeros(0)
            values = np.zeros((0,) + value_shape)
        return cls(idx, offsets, times, values)

    def __len__(self) -> int:
        return len(self.tracks)

    def search(self, ticks: ArrayLike, clamp: bool = True) -> tuple[NDArray[np.intp], NDArray[np.intp], F64]:
        """Key pairs and interpolation scalars: ``k1, k2, s``, each ``(..., C)`` for times ``(...)``."""
        t = np.asarray(ticks, dtype=np.float64)[..., None]
        n = len(self.tracks)
        first = self.offsets[:-1]
        last = self.offsets[1:] - 1
        q = np.clip(t, self._lo - 1.0, self._hi + 1.0) + np.arange(n) * self._span
        k1 = np.searchsorted(self._shifted, q, side="right") - 1
        k1 = np.clip(k1, first, last)
        k2 = np.minimum(k1 + 1, last)
        dt = self.times[k2] - self.times[k1]
        dt = np.where(dt == 0.0, 1.0, dt)
        s = (t - self.times[k1]) / dt
        if clamp:
            s = np.clip(s, 0.0, 1.0)
        return k1, k2, s


@dataclass(eq=False)
class Clip:
    """An animation set bound to a skeleton, ready to sample.

    ``joints[a]`` is the skeleton joint animation ``a`` drives. ``unmatched`` lists targets with no
    frame of that name (skipped, as the book does, but reported); ``empty`` lists animations with
    no keys (skipped: the book would add ``w·(I - O)`` and corrupt blends, spec §6.6).
    """

    name: str | None
    joints: NDArray[np.intp]
    length: float
    ticks_per_second: float
    scale: ChannelKeys
    rotation: ChannelKeys
    position: ChannelKeys
    matrix: ChannelKeys
    n_joints: int
    unmatched: list[str | None] = field(default_factory=list)
    empty: list[str | None] = field(default_factory=list)
    targets: list[str] = field(default_factory=list)
    _rigid: tuple[F64, F64, F64] | None = field(default=None, repr=False)
    _unit_rot: F64 | None = field(default=None, repr=False)

    @classmethod
    def from_set(
        cls, anim_set: AnimationSet, skeleton: Skeleton, *, default_ticks_per_second: float | None = None
    ) -> "Clip":
        """Bind ``anim_set``'s animations to ``skeleton`` joints by name."""
        joints: list[int] = []
        targets: list[str] = []
        unmatched: list[str | None] = []
        empty: list[str | None] = []
        chans: dict[str, list[tuple[int, KeyTrack]]] = {c: [] for c in CHANNELS}
        for a in anim_set.animations:
            j = skeleton.find(a.target)
            if j is None:
                unmatched.append(a.target)
                continue
            if not a.has_keys:
                empty.append(a.target)
                continue
            k = len(joints)
            joints.append(j)
            targets.append(a.target or "")
            for c in CHANNELS:
                tr = getattr(a, c)
                if tr is not None and len(tr):
                    chans[c].append((k, tr))
        tps = anim_set.ticks_per_second or default_ticks_per_second or DEFAULT_TICKS_PER_SECOND
        return cls(
            name=anim_set.name,
            joints=np.array(joints, dtype=np.intp),
            length=float(anim_set.length),
            ticks_per_second=float(tps),
            scale=ChannelKeys.build(chans["scale"], (3,)),
            rotation=ChannelKeys.build(chans["rotation"], (4,)),
            position=ChannelKeys.build(chans["position"], (3,)),
            matrix=ChannelKeys.build(chans["matrix"], (4, 4)),
            n_joints=len(skeleton),
            unmatched=unmatched,
            empty=empty,
            targets=targets,
        )

    @property
    def n_tracks(self) -> int:
        """Animations bound to a joint (one local matrix each)."""
        return len(self.joints)

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.length / self.ticks_per_second

    def ticks(self, seconds: ArrayLike) -> F64:
        return np.asarray(seconds, dtype=np.float64) * self.ticks_per_second

    @property
    def joint_mask(self) -> NDArray[np.bool_]:
        """``(F,)``: which skeleton joints this clip animates."""
        m = np.zeros(self.n_joints, dtype=bool)
        m[self.joints] = True
        return m

    def _unit_rotations(self) -> F64:
        """The rotation keys as unit quaternions (computed once; a zero key becomes the identity)."""
        if self._unit_rot is None:
            self._unit_rot = quat.normalize(self.rotation.values)
        return self._unit_rot

    def _rigid_keys(self) -> tuple[F64, F64, F64]:
        if self._rigid is None:
            vals = self.matrix.values
            if len(vals):
                s, q, t = decompose(vals)
                # Successive keys on the shortest arc, so slerp between them never flips.
                off = self.matrix.offsets
                for c in range(len(self.matrix)):
                    qq = q[off[c] : off[c + 1]]
                    for i in range(1, len(qq)):
                        if np.dot(qq[i], qq[i - 1]) < 0:
                            qq[i] = -qq[i]
            else:
                s, q, t = np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3))
            self._rigid = (s, q, t)
        return self._rigid

    def sample(
        self,
        ticks: ArrayLike,
        *,
        clamp: bool = True,
        matrix_interpolation: Literal["lerp", "rigid"] = "lerp",
        normalize_rotations: bool = True,
    ) -> F64:
        """Local matrices ``(..., A, 4, 4)`` of the clip's tracks at ``ticks`` (already bounded).

        ``ticks`` may be an array (many characters); the result gains its shape in front.
        """
        t = np.asarray(ticks, dtype=np.float64)
        lead = t.shape
        A = self.n_tracks
        m3 = np.broadcast_to(np.eye(3), lead + (A, 3, 3)).copy()
        out = np.zeros(lead + (A, 4, 4))
        if len(self.scale):
            k1, k2, s = self.scale.search(t, clamp)
            v = self.scale.values
            sc = v[k1] + s[..., None] * (v[k2] - v[k1])
            idx = self.scale.tracks
            m3[..., idx, 0, 0] = sc[..., 0]
            m3[..., idx, 1, 1] = sc[..., 1]
            m3[..., idx, 2, 2] = sc[..., 2]
        if len(self.rotation):
            k1, k2, s = self.rotation.search(t, clamp)
            v = self._unit_rotations() if normalize_rotations else self.rotation.values
            q = quat.slerp(v[k1], v[k2], s, normalize=normalize_rotations)
            idx = self.rotation.tracks
            m3[..., idx, :, :] = m3[..., idx, :, :] @ mat4.rotation_quaternion(q)[..., :3, :3]
        out[..., :3, :3] = m3
        out[..., 3, 3] = 1.0
        if len(self.position):
            k1, k2, s = self.position.search(t, clamp)
            v = self.position.values
            out[..., self.position.tracks, 3, :3] = v[k1] + s[..., None] * (v[k2] - v[k1])
        if len(self.matrix):
            k1, k2, s = self.matrix.search(t, clamp)
            if matrix_interpolation == "lerp":
                v = self.matrix.values
                mk = v[k1] + s[..., None, None] * (v[k2] - v[k1])
            elif matrix_interpolation == "rigid":
                sv, qv, tv = self._rigid_keys()
                ss = s[..., None]
                mk = mat4.compose(
                    sv[k1] + ss * (sv[k2] - sv[k1]),
                    quat.slerp(qv[k1], qv[k2], s, normalize=True),
                    tv[k1] + ss * (tv[k2] - tv[k1]),
                )
            else:
                raise ValueError(f"unknown matrix_interpolation {matrix_interpolation!r} (expected 'lerp' or 'rigid')")
            idx = self.matrix.tracks
            out[..., idx, :, :] = out[..., idx, :, :] @ mk
        return out


def decompose(m: ArrayLike) -> tuple[F64, F64, F64]:
    """``(scale, quaternion, translation)`` of ``S·R·T`` matrices, tolerant of zero scale.

    Unlike :func:`kinema.math.mat4.decompose` it never raises: a zero axis gets scale 0 and the
    rotation is taken from the remaining rows (identity if none).
    """
    m = np.asarray(m, dtype=np.float64)
    rows = m[..., :3, :3]
    scale = np.linalg.norm(rows, axis=-1)
    det = np.linalg.det(rows)
    scale = np.where((det < 0)[..., None], scale * np.array([-1.0, 1.0, 1.0]), scale)
    safe = np.where(scale == 0.0, 1.0, scale)
    rot = rows / safe[..., :, None]
    bad = np.any(scale == 0.0, axis=-1)
    if np.any(bad):
        rot = np.where(bad[..., None, None], np.eye(3), rot)
    q = quat.from_matrix(rot)
    return scale, q, m[..., 3, :3].copy()
