"""numba kernels of the particle update: one streaming pass over blocks of the SoA columns that
also lists the expired, then a swap-remove that touches only the holes (the default) or a stable
compaction.

Every kernel is at module level with ``cache=True`` (numba's on-disk cache does not work for
closures). Columns are structure-of-arrays: ``pos, vel (3, C)``, ``color (4, C)`` float32 (the
pool shows them as ``(C, 3)`` / ``(C, 4)`` views), ``size, life (C,)`` float32, ``age (C,)``
float64, ``kind (C,)`` int32.

Why the update is shaped as it is (measured on the 1 M-particle benchmark, see bench/RESULTS.md):
the per-type parameters come in as tuples of scalars, one per type (:meth:`KindTable.step_params`),
and a particle's value is picked by a chain of selects on its type (:func:`_sel`) rather than
loaded from a table by index: a load at an index read from memory makes LLVM give up on
vectorising the loop ("cannot identify array bounds"). Each 512-particle block (its columns stay
in L1) is walked by four short loops -- age and expiry (float64), motion and ground (float32),
ramp parameter (float64 division), colour/size ramp (float32) -- because LLVM's cost model
refuses the one fused loop (mixed float64/float32 lanes and 40 selects); split, every loop
compiles to AVX2 code, about 3x the scalar kernel's rate. Ramps are blended arithmetically
(``new·r + old·(1 − r)`` with ``r`` 0 or 1: exact for finite values), since select-on-store did
not vectorise. The expired of a block are listed from L1 only when the block has any, so the
removal never walks the pool again.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.extending import overload

__all__ = ["motion_kernel", "swap_remove_kernel", "stable_remove_kernel", "steps_kernel", "proximity_kernel"]

#: particles per block: the ~60 B a particle streams times 512 stays in a 32 KiB L1
BLOCK = 512

_njit = numba.njit(cache=True, nogil=True, boundscheck=False)


def _sel(k, p):  # type: ignore[no-untyped-def]  # pragma: no cover - typing stub, see the overload
    """``p[k]`` for a tuple ``p`` of per-type scalars, as selects (vectorisable)."""
    raise NotImplementedError


@overload(_sel)
def _ol_sel(k, p):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    n = p.count
    if n == 1:
        return lambda k, p: p[0]
    if n == 2:
        return lambda k, p: p[1] if k == 1 else p[0]
    if n == 4:
        def sel4(k, p):  # type: ignore[no-untyped-def]
            r = p[1] if k == 1 else p[0]
            r = p[2] if k == 2 else r
            return p[3] if k == 3 else r
        return sel4
    if n == 8:
        def sel8(k, p):  # type: ignore[no-untyped-def]
            r = p[1] if k == 1 else p[0]
            r = p[2] if k == 2 else r
            r = p[3] if k == 3 else r
            r = p[4] if k == 4 else r
            r = p[5] if k == 5 else r
            r = p[6] if k == 6 else r
            return p[7] if k == 7 else r
        return sel8
    return lambda k, p: p[k]          # more than 8 types: a switch (correct, not vectorised)


@_njit
def motion_kernel(pos, vel, color, size, age, life, kind, n, dt, P, dead):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Advance ``n`` live particles by ``dt`` seconds, in place; writes the indices of those that
    reached their life to ``dead`` (ascending) and returns how many.

    ``P`` = :meth:`KindTable.step_params` ``(dt)``: per type ``accel·dt`` (x, y, z),
    ``max(0, 1 − drag·dt)``, ground, restitution, ``1 − friction``, ramp flag, colour start (4),
    colour end − start (4), size start, size end − start. Per particle of type ``k``:
    ``age += dt``; velocity gains ``accel·dt`` and is damped, position moves by the new velocity
    (semi-implicit Euler); below the ground the particle is put on it and bounces with the
    restitution, sliding with the friction; types with a ramp take colour and size at
    ``age / life`` (immortal particles, ``life`` 0, keep theirs).
    """
    h = np.float32(dt)
    zero = np.float32(0.0)
    one = np.float32(1.0)
    ahx, ahy, ahz, dmp, gnd, rst, ffr, crv = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7]
    c0r, c0g, c0b, c0a, dcr, dcg, dcb, dca, sz0, dsz = P[8], P[9], P[10], P[11], P[12], P[13], P[14], P[15], P[16], P[17]
    sc = np.empty(BLOCK, np.float32)      # ramp parameter s of the block's particles
    rf = np.empty(BLOCK, np.float32)      # 1 where the ramp applies, else 0
    nd = 0
    for start in range(0, n, BLOCK):
        end = min(start + BLOCK, n)
        m = end - start
        # block views indexed from 0 (no negative-index wraparound: the loops vectorise)
        X, Y, Z = pos[0, start:end], pos[1, start:end], pos[2, start:end]
        U, V, W = vel[0, start:end], vel[1, start:end], vel[2, start:end]
        R, G, B, A = color[0, start:end], color[1, start:end], color[2, start:end], color[3, start:end]
        S, AG, L, K = size[start:end], age[start:end], life[start:end], kind[start:end]
        expired = 0
        for i in range(m):
            a = AG[i] + dt
            lf = L[i]
            expired += (lf > 0.0) & (a >= lf)
            AG[i] = a
        for i in range(m):
            k = K[i]
            damp = _sel(k, dmp)
            vx = (U[i] + _sel(k, ahx)) * damp
            vy = (V[i] + _sel(k, ahy)) * damp
            vz = (W[i] + _sel(k, ahz)) * damp
            px = X[i] + vx * h
            py = Y[i] + vy * h
            pz = Z[i] + vz * h
            g = _sel(k, gnd)
            below = py < g
            py = g if below else py
            bounce = below & (vy < zero)
            vy = -vy * _sel(k, rst) if bounce else vy
            f = _sel(k, ffr) if bounce else one
            X[i] = px
            Y[i] = py
            Z[i] = pz
            U[i] = vx * f
            V[i] = vy
            W[i] = vz * f
        for i in range(m):
            lf = L[i]
            ramp = (_sel(K[i], crv) != zero) & (lf > zero)
            r = one if ramp else zero
            sc[i] = np.float32(AG[i] / (lf if lf > zero else one)) * r
            rf[i] = r
        for i in range(m):
            k = K[i]
            s = sc[i]
            r = rf[i]
            q = one - r
            R[i] = (_sel(k, c0r) + _sel(k, dcr) * s) * r + R[i] * q
            G[i] = (_sel(k, c0g) + _sel(k, dcg) * s) * r + G[i] * q
            B[i] = (_sel(k, c0b) + _sel(k, dcb) * s) * r + B[i] * q
            A[i] = (_sel(k, c0a) + _sel(k, dca) * s) * r + A[i] * q
            S[i] = (_sel(k, sz0) + _sel(k, dsz) * s) * r + S[i] * q
        if expired:
            for i in range(m):
                if L[i] > 0.0 and AG[i] >= L[i]:
                    dead[nd] = start + i
                    nd += 1
    return nd


@_njit
def proximity_kernel(pos, kind, n, point, radius2, away, near):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The book's ducking rule, batched: particles of type ``away`` or ``near`` become ``near`` when
    their xz distance² to ``point`` is below ``radius2`` and ``away`` otherwise (y is ignored).
    Returns how many are ``near``. ``pos`` is SoA ``(3, C)``."""
    count = 0
    for i in range(n):
        k = kind[i]
        if k != away and k != near:
            continue
        dx = pos[0, i] - point[0]
        dz = pos[2, i] - point[2]
        if dx * dx + dz * dz < radius2:
            kind[i] = near
            count += 1
        else:
            kind[i] = away
    return count


@_njit
def _move(src, dst, pos, vel, color, size, age, life, kind):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    for c in range(3):
        pos[c, dst] = pos[c, src]
        vel[c, dst] = vel[c, src]
    for c in range(4):
        color[c, dst] = color[c, src]
    size[dst] = size[src]
    age[dst] = age[src]
    life[dst] = life[src]
    kind[dst] = kind[src]


@_njit
def swap_remove_kernel(dead, nd, pos, vel, color, size, age, life, kind, n):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Remove the ``nd`` particles listed (ascending) in ``dead``; returns the new count. The last
    live particle moves into each hole (the order is not kept); only the holes and the tail are
    touched. The same arrangement as scanning up and filling each hole from the end."""
    lo = 0
    hi = nd
    while lo < hi:
        last = n - 1
        n -= 1
        if last == dead[hi - 1]:          # the last particle is itself expired: just drop it
            hi -= 1
            continue
        _move(last, dead[lo], pos, vel, color, size, age, life, kind)
        lo += 1
    return n


@_njit
def _close_gaps(col, dead, nd, n):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Shift the runs of ``col`` between the listed holes down over them (order kept)."""
    if nd == 0:
        return n
    j = dead[0]
    for t in range(nd):
        a = dead[t] + 1
        b = dead[t + 1] if t + 1 < nd else n
        m = b - a
        if m > 0:
            dst = col[j:j + m]
            src = col[a:b]
            for i in range(m):
                dst[i] = src[i]
            j += m
    return j


@_njit
def stable_remove_kernel(dead, nd, pos, vel, color, size, age, life, kind, n):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Remove the ``nd`` particles listed (ascending) in ``dead``, keeping the survivors' order;
    returns the new count. Every survivor after the first hole moves, one column at a time (each
    run between two holes is a contiguous copy)."""
    for c in range(3):
        _close_gaps(pos[c], dead, nd, n)
        _close_gaps(vel[c], dead, nd, n)
    for c in range(4):
        _close_gaps(color[c], dead, nd, n)
    _close_gaps(size, dead, nd, n)
    _close_gaps(age, dead, nd, n)
    _close_gaps(life, dead, nd, n)
    return _close_gaps(kind, dead, nd, n)


@_njit
def steps_kernel(steps, stable, pos, vel, color, size, age, life, kind, n, dt, P, dead):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``steps`` steps of :func:`motion_kernel` and, when something expired, the removal of the
    listed (swap-remove, or the stable compaction) without a Python call per step."""
    for _ in range(steps):
        nd = motion_kernel(pos, vel, color, size, age, life, kind, n, dt, P, dead)
        if nd:
            if stable:
                n = stable_remove_kernel(dead, nd, pos, vel, color, size, age, life, kind, n)
            else:
                n = swap_remove_kernel(dead, nd, pos, vel, color, size, age, life, kind, n)
    return n
