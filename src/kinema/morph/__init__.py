"""Morphing (book chapters 8-10): two-target lerp, key-framed morph sets, N-channel blending.

* :mod:`.blend` -- CPU kernels: :func:`lerp`, :func:`blend_positions`, :func:`blend_normals`.
"""

from __future__ import annotations

from .blend import blend_normals, blend_numpy, blend_positions, lerp, lerp_normals, normalize_rows

__all__ = ["blend_normals", "blend_numpy", "blend_positions", "lerp", "lerp_normals", "normalize_rows"]

from .animator import MorphAnimator  # noqa: E402
from .keys import find_set, segment, set_weights, update  # noqa: E402

__all__ += ["MorphAnimator", "find_set", "segment", "set_weights", "update"]
