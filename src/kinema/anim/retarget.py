"""Retargeting: play one skeleton's animation on another of different proportions and bone names.

* :func:`canonical_name` reads a bone name in the common conventions (3ds Max Biped ``Bip01_L_Thigh``,
  Mixamo ``mixamorig:LeftUpLeg``, Blender ``thigh.L``, kinema's ``L_Thigh``...) as a canonical
  ``side_part`` name; :func:`bone_map` pairs two skeletons by it (overrides win).
* :class:`Retargeter` transfers a pose through the bind poses: each mapped bone's *world* rotation
  relative to its bind pose, ``Δ = R_bind⁻¹·R(t)`` (row vectors), is expressed in the target's
  world axes (a basis found from the skeletons' up and left directions) and applied to the target
  bone's bind rotation; bones without a partner keep their bind rotation relative to their parent.
  Bone lengths stay the target's; the root's travel is scaled by the ratio of hip heights.
  Batched over leading axes (frames, characters).

Where two skeletons match in orientation (the same bind rotations), the retargeted local
rotations equal the source's; a retarget there and back returns every mapped bone's world
rotation.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene import Scene
from .skeleton import Skeleton

__all__ = ["canonical_name", "bone_map", "bind_pose", "Retargeter"]

F64 = NDArray[np.float64]

_PART_SYNONYMS = {
    "hips": ("hips", "hip", "pelvis"),
    "spine": ("spine", "spine0", "spine1", "abdomen", "torso"),
    "chest": ("chest", "upperchest", "spine2", "spine3", "ribcage", "thorax"),
    "neck": ("neck", "neck1"),
    "head": ("head",),
    "clavicle": ("clavicle", "shoulder", "collar", "collarbone"),
    "upperarm": ("upperarm", "arm", "uparm", "humerus"),
    "forearm": ("forearm", "lowerarm", "elbow"),
    "hand": ("hand", "wrist"),
    "thigh": ("thigh", "upleg", "upperleg", "femur"),
    "shin": ("shin", "calf", "leg", "lowerleg", "knee", "tibia"),
    "foot": ("foot", "ankle"),
    "toe": ("toe", "toe0", "toebase", "toes", "ball"),
}
_LOOKUP = {syn: part for part, syns in _PART_SYNONYMS.items() for syn in syns}
_PREFIXES = ("mixamorig", "bip01", "bip001", "bip", "armature", "def", "org", "character", "rig", "skeleton")
_SIDED = {"clavicle", "upperarm", "forearm", "hand", "thigh", "shin", "foot", "toe"}


def canonical_name(name: str | None) -> str | None:
    """``"l_thigh"``, ``"r_hand"``, ``"hips"``... for a bone name, or ``None`` if it is not a body bone."""
    if not name:
        return None
    s = re.sub(r"([a-z])([A-Z])", r"\1 \2", name)  # camelCase -> words
    words = [w for w in re.split(r"[\s_:.\-|]+", s.lower()) if w]
    while words and words[0] in _PREFIXES:
        words = words[1:]
    side = None
    rest: list[str] = []
    for i, w in enumerate(words):
        if w in ("l", "left") and side is None:
            side = "l"
        elif w in ("r", "right") and side is None:
            side = "r"
        elif w.startswith("left") and len(w) > 4 and side is None:
            side, w = "l", w[4:]
            rest.append(w)
        elif w.startswith("right") and len(w) > 5 and side is None:
            side, w = "r", w[5:]
            rest.append(w)
        else:
            rest.append(w)
    part = _LOOKUP.get("".join(rest))
    if part is None:
        return None
    if part in _SIDED:
        return None if side is None else f"{side}_{part}"
    return None if side is not None else part


def bone_map(source: Skeleton, target: Skeleton, overrides: Mapping[str, str] | None = None) -> dict[int, int]:
    """``{target joint: source joint}`` by canonical names; ``overrides`` maps target names to source names.

    Where several bones read as one canonical part (``Spine2`` and ``Spine3`` both as ``chest``),
    the one nearest the head wins for ``chest`` and the one nearest the hips for the others.
    """

    def table(sk: Skeleton) -> dict[str, int]:
        out: dict[str, int] = {}
        for j, n in enumerate(sk.names):
            c = canonical_name(n)
            if c is None:
                continue
            if c not in out or (c == "chest" and j > out[c]):
                out[c] = j
        return out

    ts, ss = table(target), table(source)
    m = {tj: ss[c] for c, tj in ts.items() if c in ss}
    for tn, sn in (overrides or {}).items():
        m[target.index(tn)] = source.index(sn)
    return m


def bind_pose(scene: Scene) -> F64:
    """Model-space bind matrices ``(F, 4, 4)`` of a scene's frames: ``offset⁻¹`` where a skin names
    the bone, the rest pose elsewhere (children of bound bones follow their parent).

    Offsets live in the mesh's space, which need not be the skeleton's (tiny.x's mesh is Z-up and
    its hierarchy turns it Y-up): the bound bones are placed by the rigid transform that aligns
    their body axes (up: hips to head, left: right to left thigh) and hips with the rest pose's,
    so bind and animated poses share one space.
    """
    sk = Skeleton(scene.frames)
    rest = sk.model()
    out = rest.copy()
    bound = np.zeros(len(sk), dtype=bool)
    for mesh in scene.meshes:
        if mesh.skin is None:
            continue
        for b, name in enumerate(mesh.skin.bone_names):
            j = sk.find(name)
            if j is not None and not bound[j]:
                out[j] = np.linalg.inv(mesh.skin.offsets[b])
                bound[j] = True
    if bound.any():
        fb, _ = _body_frame(sk, out)
        fr, _ = _body_frame(sk, rest)
        R = fb.T @ fr  # row vectors: body axes in bind -> body axes at rest
        hips = next((j for j, n in enumerate(sk.names) if canonical_name(n) == "hips" and bound[j]), int(np.flatnonzero(bound)[0]))
        W = np.eye(4)
        W[:3, :3] = R
        W[3, :3] = rest[hips, 3, :3] - out[hips, 3, :3] @ R
        out[bound] = out[bound] @ W
    for j in range(len(sk)):
        p = sk.parents[j]
        if not bound[j] and p >= 0:
            out[j] = sk.rest[j] @ out[p]
    return out


def _rot(m: F64) -> F64:
    """Orthonormal rotation part of affine row-vector matrices (polar, via SVD)."""
    u, _, vt = np.linalg.svd(m[..., :3, :3])
    r = u @ vt
    fix = np.linalg.det(r) < 0
    if np.any(fix):
        u = u.copy()
        u[fix, :, -1] *= -1
        r = u @ vt
    return r


def _body_frame(sk: Skeleton, bind: F64) -> tuple[F64, float]:
    """Rows (left, up, forward) of a skeleton's body axes in bind pose, and its hip height."""
    def pos(c: str) -> F64 | None:
        for j, n in enumerate(sk.names):
            if canonical_name(n) == c:
                return bind[j, 3, :3]
        return None

    hips, head = pos("hips"), pos("head") if pos("head") is not None else pos("neck")
    lt, rt = pos("l_thigh"), pos("r_thigh")
    if hips is None or head is None or lt is None or rt is None:
        return np.eye(3), 1.0
    up = head - hips
    up /= np.linalg.norm(up)
    left = lt - rt
    left -= np.dot(left, up) * up
    left /= np.linalg.norm(left)
    fwd = np.cross(left, up)
    lf = pos("l_foot")
    height = float(np.dot(hips - lf, up)) if lf is not None else float(np.linalg.norm(head - hips))
    return np.stack([left, up, fwd]), max(height, 1e-9)


class Retargeter:
    """Maps ``source`` poses onto ``target`` (see the module docstring).

    ``source_bind``/``target_bind`` are model-space bind matrices (default: each skeleton's rest
    pose; :func:`bind_pose` reads a skinned scene's). ``mapping`` is ``{target joint: source
    joint}`` (default :func:`bone_map`). ``basis`` (3x3, ``v_source @ basis = v_target``) defaults to
    the one aligning the skeletons' body axes; ``root_scale`` to the ratio of hip heights.
    """

    def __init__(
        self,
        source: Skeleton,
        target: Skeleton,
        mapping: Mapping[int, int] | None = None,
        *,
        source_bind: ArrayLike | None = None,
        target_bind: ArrayLike | None = None,
        basis: ArrayLike | None = None,
        root_scale: float | None = None,
    ) -> None:
        self.source, self.target = source, target
        self.map = dict(bone_map(source, target) if mapping is None else mapping)
        if not self.map:
            raise ValueError("no bones of the two skeletons correspond (give a mapping)")
        self.sbind = source.model() if source_bind is None else np.asarray(source_bind, dtype=np.float64)
        self.tbind = target.model() if target_bind is None else np.asarray(target_bind, dtype=np.float64)
        fs, hs = _body_frame(source, self.sbind)
        ft, ht = _body_frame(target, self.tbind)
        self.basis = fs.T @ ft if basis is None else np.asarray(basis, dtype=np.float64)
        self.root_scale = ht / hs if root_scale is None else float(root_scale)
        self.sbind_rot = _rot(self.sbind)
        self.tbind_rot = _rot(self.tbind)
        # the target's bind locals (rotation part relative to the parent, in bind pose)
        tb = self.tbind_rot
        self.tbind_local_rot = np.stack([tb[j] @ tb[p].T if p >= 0 else tb[j] for j, p in enumerate(target.parents)])
        mapped = sorted(self.map)
        self.root_pair = (mapped[0], self.map[mapped[0]])  # the topmost mapped target joint (depth-first)

    def __call__(self, source_local: ArrayLike) -> F64:
        """Target locals ``(..., Ft, 4, 4)`` for source locals ``(..., Fs, 4, 4)``."""
        sl = np.asarray(source_local, dtype=np.float64)
        lead = sl.shape[:-3]
        sm = self.source.model(sl)
        srot = _rot(sm)
        C = self.basis
        tgt = self.target
        n = len(tgt)
        world = np.zeros(lead + (n, 3, 3))
        out = np.broadcast_to(tgt.rest, lead + tgt.rest.shape).copy()
        for j in range(n):
            p = tgt.parents[j]
            i = self.map.get(j)
            if i is not None:
                delta = np.swapaxes(self.sbind_rot[i], -1, -2) @ srot[..., i, :, :]
                world[..., j, :, :] = self.tbind_rot[j] @ (C.T @ delta @ C)
            else:
                world[..., j, :, :] = self.tbind_local_rot[j] @ (world[..., p, :, :] if p >= 0 else np.eye(3))
            local_rot = world[..., j, :, :] @ np.swapaxes(world[..., p, :, :], -1, -2) if p >= 0 else world[..., j, :, :]
            scale = np.linalg.norm(tgt.rest[j, :3, :3], axis=-1)  # keep the target's own scale per row
            out[..., j, :3, :3] = local_rot * scale[:, None]
        # root travel: the source root's displacement from bind, in target axes, scaled
        tj, sj = self.root_pair
        disp = (sm[..., sj, 3, :3] - self.sbind[sj, 3, :3]) @ C * self.root_scale
        want = self.tbind[tj, 3, :3] + disp
        p = tgt.parents[tj]
        if p >= 0:
            # solve the local translation that puts the joint at `want` under its (unanimated) parent chain
            pm = tgt.model(out)[..., p, :, :]
            out[..., tj, 3, :3] = np.einsum("...i,...ij->...j", want - pm[..., 3, :3], np.linalg.inv(pm[..., :3, :3]))
        else:
            out[..., tj, 3, :3] = want
        return out
