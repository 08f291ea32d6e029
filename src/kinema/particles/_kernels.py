"""numba kernels of the particle update: an in-place update, then, only when something expired,
a swap-remove that touches the holes (the default) or a stable compaction.

Every kernel is at module level with ``cache=True`` (numba's on-disk cache does not work for
closures). Arrays are the pool's SoA columns (float32, ``kind`` int32); per-type parameters are
small arrays indexed by ``kind`` (see :class:`kinema.particles.kinds.KindTable`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["motion_kernel", "remove_kernel", "steps_kernel", "proximity_kernel"]


@numba.njit(cache=True, nogil=True)
def motion_kernel(
    pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """Advance ``n`` live particles by ``dt`` seconds, in place; returns how many have reached
    their life (:func:`remove_kernel` removes them).

    Per particle ``i`` of type ``k``: ``age += dt``; velocity gains ``accel[k]·dt`` and loses
    ``drag[k]`` per second (``v *= max(0, 1 − drag·dt)``), position moves by the new velocity
    (semi-implicit Euler); below ``ground[k]`` the particle is put on the ground and bounces with
    ``restitution[k]``, sliding with ``friction[k]``; types with ``curve[k]`` take colour and size
    from their start→end ramp at ``age / life``. Ground contact and ramps are selects, not
    branches: the types are mixed at random in a pool, and a mispredicted branch per particle
    costs more than the particle's bytes.
    """
    h = np.float32(dt)
    dead = 0
    for i in range(n):
        k = kind[i]
        a = age[i] + dt
        lf = life[i]
        dead += (lf > 0.0) & (a >= lf)
        damp = max(np.float32(0.0), np.float32(1.0) - drag[k] * h)
        vx = (vel[i, 0] + accel[k, 0] * h) * damp
        vy = (vel[i, 1] + accel[k, 1] * h) * damp
        vz = (vel[i, 2] + accel[k, 2] * h) * damp
        px = pos[i, 0] + vx * h
        py = pos[i, 1] + vy * h
        pz = pos[i, 2] + vz * h
        g = ground[k]
        below = py < g
        py = g if below else py
        bounce = below & (vy < 0.0)
        vy = -vy * restitution[k] if bounce else vy
        f = np.float32(1.0) - friction[k] if bounce else np.float32(1.0)
        pos[i, 0] = px
        pos[i, 1] = py
        pos[i, 2] = pz
        vel[i, 0] = vx * f
        vel[i, 1] = vy
        vel[i, 2] = vz * f
        age[i] = a
        ramp = curve[k] & (lf > 0.0)
        s = np.float32(a / lf) if ramp else np.float32(0.0)
        for c in range(4):
            rc = color0[k, c] + (color1[k, c] - color0[k, c]) * s
            color[i, c] = rc if ramp else color[i, c]
        rs = size0[k] + (size1[k] - size0[k]) * s
        size[i] = rs if ramp else size[i]
    return dead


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
def remove_kernel(keep, use_keep, swap, pos, vel, color, size, age, life, kind, n):  # pragma: no cover - compiled
    """Remove particles; returns the new count. The removed are those whose ``keep`` is False
    (``use_keep``) or whose finite life is reached. ``swap``: the last particle moves into each
    hole (only the holes are touched, the order is not kept); else the survivors move down in
    order (a stable compaction: every survivor after the first hole moves)."""
    i = 0
    j = 0
    while i < n:
        gone = (not keep[i]) if use_keep else (life[i] > 0.0 and age[i] >= life[i])
        if swap:
            if not gone:
                i += 1
                continue
            n -= 1
            src, dst = n, i          # slot i is checked again: the particle moved into it may be gone too
        else:
            i += 1
            if gone:
                continue
            src, dst = i - 1, j
            j += 1
        if src != dst:
            for c in range(3):
                pos[dst, c] = pos[src, c]
                vel[dst, c] = vel[src, c]
            for c in range(4):
                color[dst, c] = color[src, c]
            size[dst] = size[src]
            age[dst] = age[src]
            life[dst] = life[src]
            kind[dst] = kind[src]
            if use_keep:
                keep[dst] = keep[src]
    return n if swap else j


@numba.njit(cache=True, nogil=True)
def steps_kernel(
    steps, stable, pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """``steps`` steps of :func:`motion_kernel` and, when something expired, the removal (stable
    compaction or swap-remove) without a Python call per step."""
    no_mask = np.zeros(0, np.bool_)
    for _ in range(steps):
        if motion_kernel(pos, vel, color, size, age, life, kind, n, dt, accel, drag, ground, restitution, friction,
                         curve, color0, color1, size0, size1):
            n = remove_kernel(no_mask, False, not stable, pos, vel, color, size, age, life, kind, n)
    return n
