"""numba kernels of the particle update: a stable one-pass update-and-compact, or (the default)
an in-place update followed, only when something expired, by a swap-remove that touches the holes.

Every kernel is at module level with ``cache=True`` (numba's on-disk cache does not work for
closures). Arrays are the pool's SoA columns (float32, ``kind`` int32); per-type parameters are
small arrays indexed by ``kind`` (see :class:`kinema.particles.kinds.KindTable`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["step_kernel", "motion_kernel", "swap_remove_kernel", "steps_kernel", "proximity_kernel", "compact_kernel"]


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
        # Ground contact, branch-free too (resting particles hit it every step).
        g = ground[k]
        below = py < g
        py = g if below else py
        bounce = below & (vy < 0.0)
        vy = -vy * restitution[k] if bounce else vy
        f = np.float32(1.0) - friction[k] if bounce else np.float32(1.0)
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
        # Colour and size without a branch on the type (types are mixed at random in a pool, and
        # a mispredicted branch per particle costs more than the bytes): ramp types take their
        # ramp at age / life, the others keep their own values.
        ramp = curve[k] & (lf > 0.0)
        s = np.float32(a / lf) if ramp else np.float32(0.0)
        for c in range(4):
            rc = color0[k, c] + (color1[k, c] - color0[k, c]) * s
            color[j, c] = rc if ramp else color[i, c]
        rs = size0[k] + (size1[k] - size0[k]) * s
        size[j] = rs if ramp else size[i]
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
def motion_kernel(
    pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """The motion half of :func:`step_kernel`, in place (a loop LLVM can vectorise: no branch,
    no moving index); returns how many particles have reached their life."""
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
def swap_remove_kernel(pos, vel, color, size, age, life, kind, n):  # pragma: no cover - compiled
    """Remove the particles whose life is reached by moving the last live one into each hole
    (touches only the holes: the order of the survivors is not kept). Returns the new count."""
    i = 0
    while i < n:
        lf = life[i]
        if lf > 0.0 and age[i] >= lf:
            n -= 1
            if i != n:
                for c in range(3):
                    pos[i, c] = pos[n, c]
                    vel[i, c] = vel[n, c]
                for c in range(4):
                    color[i, c] = color[n, c]
                size[i] = size[n]
                age[i] = age[n]
                life[i] = life[n]
                kind[i] = kind[n]
            continue  # the particle moved into slot i may have expired too
        i += 1
    return n


@numba.njit(cache=True, nogil=True)
def steps_kernel(
    steps, stable, pos, vel, color, size, age, life, kind, n, dt,
    accel, drag, ground, restitution, friction, curve, color0, color1, size0, size1,
):  # pragma: no cover - compiled
    """``steps`` steps without a Python call per step: :func:`step_kernel` when ``stable``, else
    :func:`motion_kernel` then :func:`swap_remove_kernel` (only when something expired)."""
    for _ in range(steps):
        if stable:
            n = step_kernel(pos, vel, color, size, age, life, kind, n, dt, accel, drag, ground, restitution, friction,
                            curve, color0, color1, size0, size1)
        else:
            dead = motion_kernel(pos, vel, color, size, age, life, kind, n, dt, accel, drag, ground, restitution, friction,
                                 curve, color0, color1, size0, size1)
            if dead:
                n = swap_remove_kernel(pos, vel, color, size, age, life, kind, n)
    return n
