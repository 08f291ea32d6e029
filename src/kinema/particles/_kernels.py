"""numba kernels of the particle update: one pass over the pool, compaction in the same pass.

Every kernel is at module level with ``cache=True`` (numba's on-disk cache does not work for
closures). Arrays are the pool's SoA columns (float32, ``kind`` int32); per-type parameters are
small arrays indexed by ``kind`` (see :class:`kinema.particles.kinds.KindTable`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["step_kernel", "proximity_kernel", "compact_kernel"]


@numba.njit(cache=True, fastmath=False, nogil=True)
def step_kernel(
    pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """Advance ``n`` live particles by ``dt`` seconds; returns the new live count.

    Per particle ``i`` of type ``k``: ``age += dt``; a particle whose finite ``life`` is reached is
    removed (the survivors are moved down, in order: a stable compaction); velocity gains
    ``accel[k]·dt`` and loses ``drag[k]`` per second (``v *= max(0, 1 − drag·dt)``), position
    moves by the new velocity (semi-implicit Euler); below ``ground[k]`` (finite) the particle is
    put on the ground and bounces with ``restitution[k]``, sliding with ``friction[k]``; types with
    ``curve[k]`` take colour and size from their start→end ramp at ``age / life``.
    """
    h = np.float32(dt)  # motion in float32 (the columns' type); ages in float64
    j = 0
    for i in range(n):
        a = age[i] + dt
        lf = life[i]
        if lf > 0.0 and a >= lf:
            continue
        k = kind[i]
        damp = np.float32(1.0) - drag[k] * h
        if damp < 0.0:
            damp = np.float32(0.0)
        vx = (vel[i, 0] + accel[k, 0] * h) * damp
        vy = (vel[i, 1] + accel[k, 1] * h) * damp
        vz = (vel[i, 2] + accel[k, 2] * h) * damp
        px = pos[i, 0] + vx * h
        py = pos[i, 1] + vy * h
        pz = pos[i, 2] + vz * h
        g = ground[k]
        if py < g:
            py = g
            if vy < 0.0:
                vy = -vy * restitution[k]
                f = 1.0 - friction[k]
                vx *= f
                vz *= f
        pos[j, 0] = px
        pos[j, 1] = py
        pos[j, 2] = pz
        vel[j, 0] = vx
        vel[j, 1] = vy
        vel[j, 2] = vz
        age[j] = a
        if j != i:
            life[j] = lf
            kind[j] = k
        if curve[k] and lf > 0.0:
            s = np.float32(a / lf)
            for c in range(4):
                color[j, c] = color0[k, c] + (color1[k, c] - color0[k, c]) * s
            size[j] = size0[k] + (size1[k] - size0[k]) * s
        elif j != i:
            for c in range(4):
                color[j, c] = color[i, c]
            size[j] = size[i]
        j += 1
    return j


@numba.njit(cache=True, nogil=True)
def proximity_kernel(pos, kind, n, point, radius2, away, near):  # pragma: no cover - compiled
    """The book's ducking rule, batched: particles of type ``away`` or ``near`` become ``near`` when
    their xz distance² to ``point`` is below ``radius2`` and ``away`` otherwise (y is ignored).
    Returns how many are ``near``."""
    count = 0
    for i in range(n):
        k = kind[i]
        if k != away and k != near:
            continue
        dx = pos[i, 0] - point[0]
        dz = pos[i, 2] - point[2]
        if dx * dx + dz * dz < radius2:
            kind[i] = near
            count += 1
        else:
            kind[i] = away
    return count


@numba.njit(cache=True, nogil=True)
def compact_kernel(keep, pos, vel, color, size, age, life, kind, n):  # pragma: no cover - compiled
    """Remove the particles whose ``keep`` is False (stable); returns the new count."""
    j = 0
    for i in range(n):
        if not keep[i]:
            continue
        if j != i:
            for c in range(3):
                pos[j, c] = pos[i, c]
                vel[j, c] = vel[i, c]
            for c in range(4):
                color[j, c] = color[i, c]
            size[j] = size[i]
            age[j] = age[i]
            life[j] = life[i]
            kind[j] = kind[i]
        j += 1
    return j


@numba.njit(cache=True, nogil=True)
def steps_kernel(
    steps, pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """:func:`step_kernel` ``steps`` times (sub-stepping without a Python call per step)."""
    for _ in range(steps):
        n = step_kernel(pos, vel, color, size, age, life, kind, n, dt, accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1)
    return n
