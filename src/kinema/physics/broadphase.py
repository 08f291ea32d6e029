"""Broad phase: candidate body pairs from bounding spheres, found once per step (sort and sweep).

Each body's bounding sphere is grown by how far it can move in the step, so the narrow phase in
every substep sees every pair that can touch. Pairs listed in ``excluded`` (sorted keys
``a * n + b`` with ``a < b``: jointed neighbours, for instance) are skipped, and so are pairs of
two bodies that cannot move.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._vec import LEAF

_J = dict(cache=True, nogil=True, error_model="numpy")


@njit(**LEAF)
def _excluded(excluded, key):
    lo = 0
    hi = excluded.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if excluded[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo < excluded.shape[0] and excluded[lo] == key


@njit(**_J)
def sweep_pairs(x, radius, inv_mass, group, self_collision, excluded, out):
    """Pairs ``(a, b)``, ``a < b``, whose spheres ``(x, radius)`` overlap. Returns the count.

    Bodies of the same ``group`` (>= 0) only pair when ``self_collision`` is true.
    ``out`` is ``(capacity, 2)`` int32; when it is too small the count returned is larger than
    the capacity (the caller grows it and calls again).
    """
    n = x.shape[0]
    lo = np.empty(n)
    for i in range(n):
        lo[i] = x[i, 0] - radius[i]
    order = np.argsort(lo, kind="mergesort")
    # the sweep reads the bodies in sorted order from contiguous copies (no gather per test)
    sx = np.empty((n, 4))
    slo = np.empty(n)
    for ii in range(n):
        a = order[ii]
        sx[ii, 0] = x[a, 0]
        sx[ii, 1] = x[a, 1]
        sx[ii, 2] = x[a, 2]
        sx[ii, 3] = radius[a]
        slo[ii] = lo[a]
    count = 0
    cap = out.shape[0]
    for ii in range(n):
        a = order[ii]
        hi_a = sx[ii, 0] + sx[ii, 3]
        static_a = inv_mass[a] == 0.0
        ga = group[a] if not self_collision else -1
        for jj in range(ii + 1, n):
            if slo[jj] > hi_a:
                break
            dx = sx[ii, 0] - sx[jj, 0]
            dy = sx[ii, 1] - sx[jj, 1]
            dz = sx[ii, 2] - sx[jj, 2]
            rr = sx[ii, 3] + sx[jj, 3]
            if dx * dx + dy * dy + dz * dz > rr * rr:
                continue
            b = order[jj]
            if static_a and inv_mass[b] == 0.0:
                continue
            if ga >= 0 and ga == group[b]:
                continue
            i, j = (a, b) if a < b else (b, a)
            if excluded.shape[0] and _excluded(excluded, np.int64(i) * n + j):
                continue
            if count < cap:
                out[count, 0] = i
                out[count, 1] = j
            count += 1
    return count
