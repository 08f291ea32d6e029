"""Skeletal animation runtime (book chapters 4-6): skeletons, clips, blending, playback, skinning.

* :mod:`.skeleton` -- joints as arrays, local-to-model for one or many characters;
* :mod:`.sampling` -- animation sets as SoA clips, the book's key search and interpolation;
* :mod:`.blending` -- book difference blending, normalised blending, additive layers, masks;
* :mod:`.mixer` -- actions and a mixer: loop modes, time scale, fades, cross-fades, events;
* :mod:`.skinning` -- bone palettes, LBS (numba + NumPy), dual-quaternion skinning;
* :mod:`.crowd` -- many characters sampled, blended and skinned in one numba call;
* :mod:`.animator` -- :class:`SceneAnimator`, the scene-level entry point.
"""

from __future__ import annotations

from .animator import Pose, SceneAnimator
from .blending import Layer, apply_update, blend_additive, blend_book, blend_normalized
from .mixer import Action, Event, Mixer
from .sampling import LOOP_MODES, Clip, bound_ticks, loop_mode
from .skeleton import Skeleton
from .skinning import SkinBinding, dqs, lbs, lbs_numpy, normal_palette

__all__ = [
    "Action",
    "Clip",
    "Event",
    "Mixer",
    "LOOP_MODES",
    "Layer",
    "Pose",
    "SceneAnimator",
    "Skeleton",
    "SkinBinding",
    "apply_update",
    "blend_additive",
    "blend_book",
    "blend_normalized",
    "bound_ticks",
    "dqs",
    "lbs",
    "lbs_numpy",
    "loop_mode",
    "normal_palette",
]
