"""A face rig: phoneme track + blink + expressions -> one weight per morph target of a face mesh.

:func:`face_mesh` turns the book's absolute target meshes (``faces.x``: ``neutral`` plus ``aaa``,
``eee`` ...) into one base :class:`~kinema.scene.Mesh` carrying ``morph_deltas`` (target minus
base, base vertex order). :class:`FaceRig` then produces, for any times, the ``(N, T)`` weights
that go into :attr:`kinema.scene.Drawable.morph_weights`; it never touches vertices.

Channel layering (spec ch. 11 items 10 and 5, demo channel allocation): the two visemes of the
current phoneme pair (``w1 + w2 = 1``, an exact lerp between visemes over the neutral base), the
expressions, and the blink, each adding its target's delta.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..scene import Mesh
from ..scene.morph import with_targets
from .expressions import ExpressionLayer
from .idle import blink_demo
from .schedule import coarticulated_weights, crossfade_weights
from .tables import DEMO_VISEME, FACE_MESHES
from .track import PhonemeTrack

__all__ = ["face_mesh", "FaceRig", "viseme_targets"]


def face_mesh(meshes: list[Mesh], base: str = "neutral") -> Mesh:
    """The ``base`` mesh of ``meshes`` with every other mesh as a morph target, in file order
    (:func:`kinema.scene.morph.with_targets`: position and normal deltas, vertex counts checked)."""
    by_name = {m.name: m for m in meshes}
    if base not in by_name:
        raise InputError(f"no base mesh {base!r}", found=", ".join(repr(m.name) for m in meshes))
    b = by_name[base]
    return with_targets(b, [m for m in meshes if m is not b], context=f"face mesh {base!r}")


def viseme_targets(target_names: list[str], viseme_mesh: ArrayLike = DEMO_VISEME, mesh_names: tuple[str, ...] = FACE_MESHES) -> NDArray[np.int64]:
    """Per phoneme code, the index in ``target_names`` of the mesh it shows (-1: base or missing)."""
    index = {n.lower(): i for i, n in enumerate(target_names)}
    mesh_ids = np.asarray(viseme_mesh, dtype=np.int64)
    return np.array([index.get(mesh_names[m].lower(), -1) for m in mesh_ids], np.int64)


@dataclass
class FaceRig:
    """Weights for a face's morph targets (``target_names``, e.g. ``mesh.morph_names``).

    ``schedule`` is ``"book"`` (the demo's cross-fade), ``"smooth"`` (the same, smoothstep) or
    ``"coarticulated"`` (:func:`~kinema.face.schedule.coarticulated_weights`). ``lead_ms`` samples
    the track ahead of the sound (the mouth moves before the sound is heard; spec default 50 ms,
    0 reproduces the demo). ``blink`` maps ms -> weight for ``blink_target`` (``None``: no blink).
    Which target each phoneme code shows: ``viseme_names[viseme_mesh[code]]`` (default: the book
    demo's 10 meshes; e.g. ``viseme_mesh=RHUBARB_OF_CODE, viseme_names=tuple(RHUBARB_SHAPES)`` for a
    face whose targets are named after Rhubarb's shapes). Any number of targets; unknown names and
    the base show nothing.
    """

    target_names: list[str]
    track: PhonemeTrack | None = None
    schedule: str = "book"
    lead_ms: float = 0.0
    loop: bool = True
    viseme_mesh: NDArray[np.int32] = field(default_factory=lambda: DEMO_VISEME.copy())
    viseme_names: tuple[str, ...] = FACE_MESHES
    blink: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = blink_demo
    blink_target: str = "blink"
    expressions: ExpressionLayer = field(default_factory=ExpressionLayer)
    attack: float = 80.0
    release: float = 100.0

    def __post_init__(self) -> None:
        if self.schedule not in ("book", "smooth", "coarticulated"):
            raise ValueError(f"schedule must be 'book', 'smooth' or 'coarticulated', got {self.schedule!r}")
        self.visemes = viseme_targets(self.target_names, self.viseme_mesh, self.viseme_names)
        lower = [n.lower() for n in self.target_names]
        self._blink = lower.index(self.blink_target) if self.blink_target in lower else -1

    @property
    def n_targets(self) -> int:
        return len(self.target_names)

    def speech_weights(self, t_ms: ArrayLike) -> NDArray[np.float32]:
        """``(N, T)`` viseme weights alone at sound times ``t_ms`` (lead and looping applied)."""
        t = np.atleast_1d(np.asarray(t_ms, dtype=np.float64)) + self.lead_ms
        if self.track is None or len(self.track) == 0:
            return np.zeros((len(t), self.n_targets), np.float32)
        if self.loop:
            t = self.track.wrap(t)
        if self.schedule == "coarticulated":
            return coarticulated_weights(self.track, self.visemes, self.n_targets, t, attack=self.attack, release=self.release)
        return crossfade_weights(self.track, self.visemes, self.n_targets, t, curve="linear" if self.schedule == "book" else "smoothstep")

    def weights(self, t_ms: ArrayLike, idle_ms: ArrayLike | None = None) -> NDArray[np.float32]:
        """All channels at sound times ``t_ms``; expressions and automated features (blink) run on
        ``idle_ms`` (the wall clock, per the book; defaults to ``t_ms`` as the demo does)."""
        t = np.atleast_1d(np.asarray(t_ms, dtype=np.float64))
        ti = t if idle_ms is None else np.atleast_1d(np.asarray(idle_ms, dtype=np.float64))
        w = self.speech_weights(t)
        w = w + self.expressions.weights(self.target_names, ti)
        if self.blink is not None and self._blink >= 0:
            w[:, self._blink] += self.blink(ti).astype(np.float32)
        return w
