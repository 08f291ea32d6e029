"""numba kernels for cloth and soft bodies: the book's mass-spring steps and kinema's XPBD step.

Array layout (float64 unless said): ``x, v, x0 (N, 3)`` positions, velocities, original positions;
``mass, inv_mass (N,)`` (0 = pinned); ``springs (S, 2)`` int32; ``rest, ks, kd, compliance (S,)``;
``faces (F, 3)`` int32. Colliders: ``planes (P, 4)`` ``(n, d)`` with ``n·p + d >= 0`` outside,
``spheres (Q, 4)`` ``(centre, r)``, ``boxes (B, 10)`` ``(centre, quaternion xyzw, half extents)``,
``capsules (C, 7)`` ``(a, b, r)`` (segment end points and radius).

The ``book_*`` kernels follow spec ch12-14 §2.4–2.11 statement by statement (row-vector matrices,
``p' = [p 1]·M`` with a w-divide); :func:`xpbd_step` is kinema's solver (see :mod:`.cloth`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_J = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_J)
def _face_cross(x, a, b, c):
    """``(x[b] − x[a]) × (x[c] − x[a])``: the face normal times twice its area."""
    e1x, e1y, e1z = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
    e2x, e2y, e2z = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
    return e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x


# -- the book's mass-spring model ---------------------------------------------------------------
@njit(**_J)
def _transform_coord(M, p, out, i):
    x, y, z = p[i, 0], p[i, 1], p[i, 2]
    w = x * M[0, 3] + y * M[1, 3] + z * M[2, 3] + M[3, 3]
    if w == 0.0:
        w = 1.0
    out[i, 0] = (x * M[0, 0] + y * M[1, 0] + z * M[2, 0] + M[3, 0]) / w
    out[i, 1] = (x * M[0, 1] + y * M[1, 1] + z * M[2, 1] + M[3, 1]) / w
    out[i, 2] = (x * M[0, 2] + y * M[1, 2] + z * M[2, 2] + M[3, 2]) / w


@njit(**_J)
def book_set_forces(x, v, x0, mass, force, springs, rest, ks, kd, faces, linear_damping, gravity, use_gravity,
                    wind, use_wind, M, use_M, transform_all):
    """``cClothMesh::SetForces`` (spec §2.4): clear forces, place points, gravity, damping, wind, springs."""
    n = x.shape[0]
    for i in range(n):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
        if use_M and (transform_all or mass[i] == 0.0):
            _transform_coord(M, x0, x, i)
        if mass[i] != 0.0:
            if use_gravity:
                for k in range(3):
                    force[i, k] += gravity[k] * mass[i]
            for k in range(3):
                force[i, k] += v[i, k] * linear_damping
    if use_wind:
        for f in range(faces.shape[0]):
            a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
            nx, ny, nz = _face_cross(x, a, b, c)
            ln = math.sqrt(nx * nx + ny * ny + nz * nz)
            if ln == 0.0:  # a zero-area face has no normal (the book divides by zero): no wind on it
                continue
            nx, ny, nz = nx / ln, ny / ln, nz / ln
            s = nx * wind[0] + ny * wind[1] + nz * wind[2]
            for p in (a, b, c):
                force[p, 0] += nx * s
                force[p, 1] += ny * s
                force[p, 2] += nz * s
    for s in range(springs.shape[0]):
        p1, p2 = springs[s, 0], springs[s, 1]
        dx, dy, dz = x[p2, 0] - x[p1, 0], x[p2, 1] - x[p1, 1], x[p2, 2] - x[p1, 2]
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        if L == 0.0:  # coincident ends: no direction (the book divides by zero)
            continue
        vrel = ((v[p2, 0] - v[p1, 0]) * dx + (v[p2, 1] - v[p1, 1]) * dy + (v[p2, 2] - v[p1, 2]) * dz) / L
        scalar = ks[s] * (L - rest[s]) + kd[s] * vrel
        fx, fy, fz = dx / L * scalar, dy / L * scalar, dz / L * scalar  # the book's order of operations
        if mass[p1] != 0.0:
            force[p1, 0] += fx
            force[p1, 1] += fy
            force[p1, 2] += fz
        if mass[p2] != 0.0:
            force[p2, 0] -= fx
            force[p2, 1] -= fy
            force[p2, 2] -= fz


@njit(**_J)
def book_process_forces(x, v, force, mass, inv_mass, dt):
    """``ProcessForces`` (spec §2.5): ``v += dt F/m`` then ``x += dt v`` (semi-implicit Euler)."""
    for i in range(x.shape[0]):
        if mass[i] != 0.0:
            for k in range(3):
                v[i, k] += dt * inv_mass[i] * force[i, k]
                x[i, k] += dt * v[i, k]


@njit(**_J)
def book_collisions(x, v, mass, spheres, planes, offset):
    """``ProcessCollisions`` (spec §2.9): spheres moved by ``offset`` (M's translation only); planes
    already transformed by the caller. A point exactly at a sphere's centre is pushed along +Y."""
    for i in range(x.shape[0]):
        if mass[i] == 0.0:
            continue
        for s in range(spheres.shape[0]):
            dx = spheres[s, 0] + offset[0] - x[i, 0]
            dy = spheres[s, 1] + offset[1] - x[i, 1]
            dz = spheres[s, 2] + offset[2] - x[i, 2]
            r = spheres[s, 3]
            l2 = dx * dx + dy * dy + dz * dz
            if l2 <= r * r:
                L = math.sqrt(l2)
                if L == 0.0:
                    dx, dy, dz, L = 0.0, -1.0, 0.0, 1.0
                    diff = r
                else:
                    diff = r - L
                dx, dy, dz = dx / L, dy / L, dz / L
                x[i, 0] -= dx * diff
                x[i, 1] -= dy * diff
                x[i, 2] -= dz * diff
                v[i, 0] -= dx * diff
                v[i, 1] -= dy * diff
                v[i, 2] -= dz * diff
        for p in range(planes.shape[0]):
            dist = x[i, 0] * planes[p, 0] + x[i, 1] * planes[p, 1] + x[i, 2] * planes[p, 2] + planes[p, 3]
            if dist < 0.0:
                for k in range(3):
                    x[i, k] += planes[p, k] * -dist
                    v[i, k] += planes[p, k] * -dist


@njit(**_J)
def book_revert(x, v, mass, target, stiffness):
    """``cSoftbodyMesh::Revert`` (spec §2.11): ``s = (target - x) k; v += s; x += s`` (not scaled by dt)."""
    for i in range(x.shape[0]):
        if mass[i] != 0.0:
            for k in range(3):
                s = (target[i, k] - x[i, k]) * stiffness
                v[i, k] += s
                x[i, k] += s


# -- normals --------------------------------------------------------------------------------------
@njit(**_J)
def vertex_normals(x, faces, out):
    """Area-weighted vertex normals (the sum of the faces' cross products, normalised) into ``out``."""
    out[:] = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        nx, ny, nz = _face_cross(x, a, b, c)
        for p in (a, b, c):
            out[p, 0] += nx
            out[p, 1] += ny
            out[p, 2] += nz
    for i in range(out.shape[0]):
        ln = math.sqrt(out[i, 0] ** 2 + out[i, 1] ** 2 + out[i, 2] ** 2)
        if ln > 0.0:
            out[i, 0] /= ln
            out[i, 1] /= ln
            out[i, 2] /= ln
        else:
            out[i, 1] = 1.0


# -- kinema's XPBD step ---------------------------------------------------------------------------
@njit(**_J)
def _qrot(q, o, vx, vy, vz, inverse):
    """Rotate ``v`` by the quaternion stored at ``q[o:o+4]`` (xyzw); ``inverse`` uses its conjugate."""
    qx, qy, qz, qw = q[o], q[o + 1], q[o + 2], q[o + 3]
    if inverse:
        qx, qy, qz = -qx, -qy, -qz
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz), vz + qw * tz + (qx * ty - qy * tx))


@njit(**_J)
def _push(p, i, xs, nx, ny, nz, depth, mu_s, mu_k):
    """Move point ``i`` out along ``n`` by ``depth`` and apply positional friction to its substep
    motion ``p - xs`` tangent to ``n`` (static: cancelled below ``mu_s·depth``; else cut by ``mu_k·depth``)."""
    p[i, 0] += nx * depth
    p[i, 1] += ny * depth
    p[i, 2] += nz * depth
    dx, dy, dz = p[i, 0] - xs[i, 0], p[i, 1] - xs[i, 1], p[i, 2] - xs[i, 2]
    dn = dx * nx + dy * ny + dz * nz
    tx, ty, tz = dx - dn * nx, dy - dn * ny, dz - dn * nz
    tl = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tl == 0.0:
        return
    if tl < mu_s * depth:
        f = 1.0
    else:
        f = min(mu_k * depth / tl, 1.0)
    p[i, 0] -= tx * f
    p[i, 1] -= ty * f
    p[i, 2] -= tz * f


@njit(**_J)
def _ball_push(p, i, xs, cx, cy, cz, r, mu_s, mu_k):
    """Push point ``i`` out of the ball of radius ``r`` at ``c`` (a point at the centre goes along +Y);
    returns 1 on contact."""
    dx, dy, dz = p[i, 0] - cx, p[i, 1] - cy, p[i, 2] - cz
    l2 = dx * dx + dy * dy + dz * dz
    if l2 >= r * r:
        return 0
    L = math.sqrt(l2)
    if L == 0.0:
        _push(p, i, xs, 0.0, 1.0, 0.0, r, mu_s, mu_k)
    else:
        _push(p, i, xs, dx / L, dy / L, dz / L, r - L, mu_s, mu_k)
    return 1


@njit(**_J)
def collide_points(p, xs, inv_mass, planes, spheres, boxes, capsules, thickness, mu_s, mu_k):
    """Keep every free point at least ``thickness`` outside every collider; returns the contact count."""
    contacts = 0
    for i in range(p.shape[0]):
        if inv_mass[i] == 0.0:
            continue
        for k in range(planes.shape[0]):
            d = p[i, 0] * planes[k, 0] + p[i, 1] * planes[k, 1] + p[i, 2] * planes[k, 2] + planes[k, 3] - thickness
            if d < 0.0:
                _push(p, i, xs, planes[k, 0], planes[k, 1], planes[k, 2], -d, mu_s, mu_k)
                contacts += 1
        for k in range(spheres.shape[0]):
            contacts += _ball_push(p, i, xs, spheres[k, 0], spheres[k, 1], spheres[k, 2], spheres[k, 3] + thickness, mu_s, mu_k)
        for k in range(capsules.shape[0]):
            ax, ay, az = capsules[k, 0], capsules[k, 1], capsules[k, 2]
            bx, by, bz = capsules[k, 3] - ax, capsules[k, 4] - ay, capsules[k, 5] - az
            bb = bx * bx + by * by + bz * bz
            t = 0.0
            if bb > 0.0:
                t = min(max(((p[i, 0] - ax) * bx + (p[i, 1] - ay) * by + (p[i, 2] - az) * bz) / bb, 0.0), 1.0)
            contacts += _ball_push(p, i, xs, ax + t * bx, ay + t * by, az + t * bz, capsules[k, 6] + thickness, mu_s, mu_k)
        for k in range(boxes.shape[0]):
            lx, ly, lz = _qrot(boxes[k], 3, p[i, 0] - boxes[k, 0], p[i, 1] - boxes[k, 1], p[i, 2] - boxes[k, 2], True)
            hx, hy, hz = boxes[k, 7], boxes[k, 8], boxes[k, 9]
            cx, cy, cz = min(max(lx, -hx), hx), min(max(ly, -hy), hy), min(max(lz, -hz), hz)
            dx, dy, dz = lx - cx, ly - cy, lz - cz
            l2 = dx * dx + dy * dy + dz * dz
            if l2 > 0.0:  # outside the box: like a sphere around the closest point
                if l2 >= thickness * thickness:
                    continue
                L = math.sqrt(l2)
                nx, ny, nz = dx / L, dy / L, dz / L
                depth = thickness - L
            else:  # inside: out through the nearest face
                ex, ey, ez = hx - abs(lx), hy - abs(ly), hz - abs(lz)
                nx, ny, nz = 0.0, 0.0, 0.0
                if ex <= ey and ex <= ez:
                    nx = 1.0 if lx >= 0 else -1.0
                    depth = ex + thickness
                elif ey <= ez:
                    ny = 1.0 if ly >= 0 else -1.0
                    depth = ey + thickness
                else:
                    nz = 1.0 if lz >= 0 else -1.0
                    depth = ez + thickness
            wx, wy, wz = _qrot(boxes[k], 3, nx, ny, nz, False)
            _push(p, i, xs, wx, wy, wz, depth, mu_s, mu_k)
            contacts += 1
    return contacts


@njit(**_J)
def _hash(ix, iy, iz, size):
    h = (ix * 92837111) ^ (iy * 689287499) ^ (iz * 283923481)
    return abs(h) % size


@njit(**_J)
def self_collide(p, inv_mass, x0, spacing, cell_start, cell_entries):
    """Push apart points closer than ``spacing`` that were farther than that at rest (a spatial hash of
    cell size ``spacing``; Müller's "ten minute physics" scheme). Returns the number of pairs fixed."""
    n = p.shape[0]
    size = cell_start.shape[0] - 1
    inv = 1.0 / spacing
    cell_start[:] = 0
    for i in range(n):
        h = _hash(int(math.floor(p[i, 0] * inv)), int(math.floor(p[i, 1] * inv)), int(math.floor(p[i, 2] * inv)), size)
        cell_start[h] += 1
    acc = 0
    for c in range(size):
        acc += cell_start[c]
        cell_start[c] = acc
    cell_start[size] = acc
    for i in range(n):
        h = _hash(int(math.floor(p[i, 0] * inv)), int(math.floor(p[i, 1] * inv)), int(math.floor(p[i, 2] * inv)), size)
        cell_start[h] -= 1
        cell_entries[cell_start[h]] = i
    fixed = 0
    s2 = spacing * spacing
    for i in range(n):
        cx, cy, cz = int(math.floor(p[i, 0] * inv)), int(math.floor(p[i, 1] * inv)), int(math.floor(p[i, 2] * inv))
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    h = _hash(cx + ox, cy + oy, cz + oz, size)
                    for e in range(cell_start[h], cell_start[h + 1]):
                        j = cell_entries[e]
                        if j <= i:
                            continue
                        dx, dy, dz = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1], p[j, 2] - p[i, 2]
                        d2 = dx * dx + dy * dy + dz * dz
                        if d2 >= s2 or d2 == 0.0:
                            continue
                        rx, ry, rz = x0[j, 0] - x0[i, 0], x0[j, 1] - x0[i, 1], x0[j, 2] - x0[i, 2]
                        r2 = rx * rx + ry * ry + rz * rz
                        if r2 < s2:  # neighbours at rest: their springs keep them apart
                            continue
                        w = inv_mass[i] + inv_mass[j]
                        if w == 0.0:
                            continue
                        d = math.sqrt(d2)
                        corr = (spacing - d) / d / w
                        for k in range(3):
                            dk = (p[j, k] - p[i, k]) * corr
                            p[i, k] -= dk * inv_mass[i]
                            p[j, k] += dk * inv_mass[j]
                        fixed += 1
    return fixed


@njit(**_J)
def _wind_accel(p, v, inv_mass, faces, wind, drag, acc):
    """Aerodynamic force per vertex / mass: for each face ``f = drag·A·n (n·(wind − v_face))``, a third to each corner."""
    acc[:] = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        nx, ny, nz = _face_cross(p, a, b, c)
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        if ln == 0.0:
            continue
        area = 0.5 * ln
        nx, ny, nz = nx / ln, ny / ln, nz / ln
        rx = wind[0] - (v[a, 0] + v[b, 0] + v[c, 0]) / 3.0
        ry = wind[1] - (v[a, 1] + v[b, 1] + v[c, 1]) / 3.0
        rz = wind[2] - (v[a, 2] + v[b, 2] + v[c, 2]) / 3.0
        s = drag * area * (nx * rx + ny * ry + nz * rz) / 3.0
        for q in (a, b, c):
            acc[q, 0] += nx * s * inv_mass[q]
            acc[q, 1] += ny * s * inv_mass[q]
            acc[q, 2] += nz * s * inv_mass[q]


@njit(**_J)
def xpbd_step(x, v, inv_mass, pin_from, pin_to, springs, rest, compliance, faces, gravity, damping, wind, drag,
              planes, spheres, boxes, capsules, thickness, mu_s, mu_k, target_from, target_to, shape_compliance,
              self_spacing, x0, dt, substeps, iterations, p, xs, acc, lam, cell_start, cell_entries, nsteps=1):
    """One step of ``dt`` in ``substeps`` XPBD substeps (Macklin et al. 2016, "small steps" 2019).

    Per substep ``h``: wind and gravity, exact exponential damping, prediction ``p = x + h v``;
    pinned points (``inv_mass = 0``) go to ``lerp(pin_from, pin_to, s)``; ``iterations`` Gauss-Seidel
    passes over the distance constraints (compliance ``α``: ``Δλ = −(C + α̃λ)/(w₁ + w₂ + α̃)``, ``α̃ = α/h²``)
    and, when ``shape_compliance >= 0``, zero-length springs to ``lerp(target_from, target_to, s)``
    (soft bodies); collisions with thickness and friction; optional self-collision; ``v = (p − x)/h``.
    ``nsteps`` repeats the whole step (pins and targets held at ``*_to`` after the first). Returns the
    contacts of the last substep.
    """
    n = x.shape[0]
    h = dt / substeps
    decay = math.exp(-damping * h)
    use_wind = drag != 0.0 and faces.shape[0] > 0
    contacts = 0
    for it_sub in range(substeps * nsteps):
        sub = it_sub % substeps
        s1 = (sub + 1.0) / substeps if it_sub < substeps else 1.0
        if use_wind:
            _wind_accel(x, v, inv_mass, faces, wind, drag, acc)
        for i in range(n):
            for k in range(3):
                xs[i, k] = x[i, k]
            if inv_mass[i] == 0.0:
                for k in range(3):
                    p[i, k] = pin_from[i, k] + s1 * (pin_to[i, k] - pin_from[i, k])
            else:
                for k in range(3):
                    vk = v[i, k] + h * gravity[k]
                    if use_wind:
                        vk += h * acc[i, k]
                    v[i, k] = vk * decay
                    p[i, k] = x[i, k] + h * v[i, k]
        lam[:] = 0.0
        h2 = h * h
        inv_h2 = 1.0 / h2
        for it in range(iterations):
            for s in range(springs.shape[0]):
                a, b = springs[s, 0], springs[s, 1]
                wa, wb = inv_mass[a], inv_mass[b]
                w = wa + wb
                if w == 0.0:
                    continue
                dx, dy, dz = p[a, 0] - p[b, 0], p[a, 1] - p[b, 1], p[a, 2] - p[b, 2]
                L = math.sqrt(dx * dx + dy * dy + dz * dz)
                if L == 0.0:
                    continue
                at = compliance[s] * inv_h2
                dl = -(L - rest[s] + at * lam[s]) / (w + at)
                lam[s] += dl
                f = dl / L
                dx, dy, dz = dx * f, dy * f, dz * f
                p[a, 0] += wa * dx
                p[a, 1] += wa * dy
                p[a, 2] += wa * dz
                p[b, 0] -= wb * dx
                p[b, 1] -= wb * dy
                p[b, 2] -= wb * dz
        if shape_compliance >= 0.0:
            at = shape_compliance / h2
            for i in range(n):
                w = inv_mass[i]
                if w == 0.0:
                    continue
                f = w / (w + at)
                for k in range(3):
                    tk = target_from[i, k] + s1 * (target_to[i, k] - target_from[i, k])
                    p[i, k] += f * (tk - p[i, k])
        if self_spacing > 0.0:
            self_collide(p, inv_mass, x0, self_spacing, cell_start, cell_entries)
        contacts = collide_points(p, xs, inv_mass, planes, spheres, boxes, capsules, thickness, mu_s, mu_k)
        for i in range(n):
            for k in range(3):
                v[i, k] = (p[i, k] - xs[i, k]) / h
                x[i, k] = p[i, k]
    return contacts


@njit(**_J)
def greedy_colors(springs, n):
    """A colour per spring such that no two springs of one colour share a point (greedy, at most 64)."""
    used = np.zeros(n, np.uint64)
    col = np.zeros(springs.shape[0], np.int64)
    for s in range(springs.shape[0]):
        a, b = springs[s, 0], springs[s, 1]
        m = used[a] | used[b]
        c = 0
        while c < 63 and (m >> np.uint64(c)) & np.uint64(1):
            c += 1
        col[s] = c
        used[a] |= np.uint64(1) << np.uint64(c)
        used[b] |= np.uint64(1) << np.uint64(c)
    return col


@njit(**_J)
def elastic_energy(x, springs, rest, stiffness):
    """``Σ ½ k (L − L₀)²`` over the springs."""
    e = 0.0
    for s in range(springs.shape[0]):
        a, b = springs[s, 0], springs[s, 1]
        L = math.sqrt((x[a, 0] - x[b, 0]) ** 2 + (x[a, 1] - x[b, 1]) ** 2 + (x[a, 2] - x[b, 2]) ** 2)
        e += 0.5 * stiffness[s] * (L - rest[s]) ** 2
    return e
