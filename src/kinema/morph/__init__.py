"""Morphing (book chapters 8-10): two-target lerp, key-framed morph sets, N-channel blending.

* :mod:`.blend` -- CPU kernels (numba): :func:`lerp`, :func:`blend_positions`, :func:`blend_normals`;
* :mod:`.keys` -- key search, segment scalar and looping of morph sets, as morph weights;
* :mod:`.animator` -- :class:`MorphAnimator`, a scene's morph sets evaluated into weights and vertices.

Targets are scene data (``Mesh.morph_deltas``, :mod:`kinema.scene.morph`); the GPU path is
:mod:`kinema.render.morph`. Morphing comes before skinning.
"""

from __future__ import annotations

from .animator import MorphAnimator
from .blend import blend_normals, blend_numpy, blend_positions, lerp, lerp_normals, normalize_rows
from .keys import find_set, segment, set_weights, update

__all__ = [
    "MorphAnimator",
    "blend_normals",
    "blend_numpy",
    "blend_positions",
    "find_set",
    "lerp",
    "lerp_normals",
    "normalize_rows",
    "segment",
    "set_weights",
    "update",
]
