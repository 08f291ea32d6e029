"""Narrow phase: contact points between boxes, spheres, capsules and planes (numba kernels).

Every routine reports contacts as ``(pa, pb, n)``: ``n`` is the unit direction body A must move
to separate (from B towards A), ``pa`` a point of A inside (or near) B, ``pb`` the matching point
of B's surface, so the penetration is ``(pb - pa) · n`` (positive when overlapping). Contacts up to
``margin`` apart are reported too, so the solver sees them as soon as they close.

Shapes (codes in :mod:`kinema.physics.shapes`): a box is ``dims = half extents``, a sphere
``dims[0] = radius``, a capsule ``dims[0] = radius, dims[1] = half length`` of its segment along the
body's local Y axis.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._vec import LEAF, add, cross, dot, norm, qrot, qrot_inv, scale, sub, unit

_J = dict(cache=True, nogil=True, error_model="numpy")

BOX, SPHERE, CAPSULE = 0, 1, 2
MAX_PAIR_CONTACTS = 8


@njit(**LEAF)
def _put(out, k, pa, pb, n):
    out[k, 0] = pa[0]
    out[k, 1] = pa[1]
    out[k, 2] = pa[2]
    out[k, 3] = pb[0]
    out[k, 4] = pb[1]
    out[k, 5] = pb[2]
    out[k, 6] = n[0]
    out[k, 7] = n[1]
    out[k, 8] = n[2]
    return k + 1


@njit(**LEAF)
def closest_on_segment(p0, p1, c):
    d = sub(p1, p0)
    dd = dot(d, d)
    if dd < 1e-300:
        return p0, 0.0
    t = dot(sub(c, p0), d) / dd
    t = min(1.0, max(0.0, t))
    return add(p0, scale(d, t)), t


@njit(**LEAF)
def closest_segments(p1, q1, p2, q2):
    """Closest points of segments ``p1q1`` and ``p2q2`` (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1 = sub(q1, p1)
    d2 = sub(q2, p2)
    r = sub(p1, p2)
    a = dot(d1, d1)
    e = dot(d2, d2)
    f = dot(d2, r)
    eps = 1e-300
    if a <= eps and e <= eps:
        return p1, p2
    if a <= eps:
        s = 0.0
        t = min(1.0, max(0.0, f / e))
    else:
        c = dot(d1, r)
        if e <= eps:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        else:
            b = dot(d1, d2)
            denom = a * e - b * b
            s = min(1.0, max(0.0, (b * f - c * e) / denom)) if denom > 1e-14 * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (b - c) / a))
    return add(p1, scale(d1, s)), add(p2, scale(d2, t))


@njit(**LEAF)
def capsule_ends(x, q, dims):
    ax = qrot(q, (0.0, dims[1], 0.0))
    return sub(x, ax), add(x, ax)


@njit(**LEAF)
def sphere_sphere(ca, ra, cb, rb, margin, out, k):
    d = sub(ca, cb)
    n, dist = unit(d)
    if dist < 1e-12:
        n = (0.0, 1.0, 0.0)
    if ra + rb - dist < -margin:
        return k
    return _put(out, k, sub(ca, scale(n, ra)), add(cb, scale(n, rb)), n)


@njit(**LEAF)
def sphere_box(c, r, xb, qb, hb, margin, out, k):
    """Sphere (A) against box (B)."""
    p = qrot_inv(qb, sub(c, xb))
    cl = (min(hb[0], max(-hb[0], p[0])), min(hb[1], max(-hb[1], p[1])), min(hb[2], max(-hb[2], p[2])))
    dl = sub(p, cl)
    dist = norm(dl)
    if dist < 1e-12:
        # centre inside the box: leave through the nearest face
        best = 0
        gap = hb[0] - abs(p[0])
        for i in range(1, 3):
            g = hb[i] - abs(p[i])
            if g < gap:
                gap = g
                best = i
        s = 1.0 if p[best] >= 0.0 else -1.0
        nl = (s if best == 0 else 0.0, s if best == 1 else 0.0, s if best == 2 else 0.0)
        face = (p[0] if best != 0 else s * hb[0], p[1] if best != 1 else s * hb[1], p[2] if best != 2 else s * hb[2])
        n = qrot(qb, nl)
        pb = add(xb, qrot(qb, face))
        return _put(out, k, sub(c, scale(n, r)), pb, n)
    if dist > r + margin:
        return k
    n = qrot(qb, (dl[0] / dist, dl[1] / dist, dl[2] / dist))
    pb = add(xb, qrot(qb, cl))
    return _put(out, k, sub(c, scale(n, r)), pb, n)


@njit(**LEAF)
def _flip(out, k0, k1):
    for k in range(k0, k1):
        for j in range(3):
            t = out[k, j]
            out[k, j] = out[k, 3 + j]
            out[k, 3 + j] = t
            out[k, 6 + j] = -out[k, 6 + j]


@njit(**LEAF)
def capsule_sphere(xa, qa, da, c, r, margin, out, k):
    p0, p1 = capsule_ends(xa, qa, da)
    s, _ = closest_on_segment(p0, p1, c)
    return sphere_sphere(s, da[0], c, r, margin, out, k)


@njit(**LEAF)
def capsule_capsule(xa, qa, da, xb, qb, db, margin, out, k):
    a0, a1 = capsule_ends(xa, qa, da)
    b0, b1 = capsule_ends(xb, qb, db)
    ua, la = unit(sub(a1, a0))
    ub, lb = unit(sub(b1, b0))
    if la > 1e-9 and lb > 1e-9 and abs(dot(ua, ub)) > 0.98:
        # nearly parallel: support at the ends so a capsule can lie on another
        k0 = k
        s, _ = closest_on_segment(b0, b1, a0)
        k = sphere_sphere(a0, da[0], s, db[0], margin, out, k)
        s, _ = closest_on_segment(b0, b1, a1)
        k = sphere_sphere(a1, da[0], s, db[0], margin, out, k)
        s, _ = closest_on_segment(a0, a1, b0)
        k = sphere_sphere(s, da[0], b0, db[0], margin, out, k)
        s, _ = closest_on_segment(a0, a1, b1)
        k = sphere_sphere(s, da[0], b1, db[0], margin, out, k)
        if k > k0:
            return k
    s, t = closest_segments(a0, a1, b0, b1)
    return sphere_sphere(s, da[0], t, db[0], margin, out, k)


@njit(**LEAF)
def capsule_box(xa, qa, da, xb, qb, hb, margin, out, k):
    a0, a1 = capsule_ends(xa, qa, da)
    r = da[0]
    k = sphere_box(a0, r, xb, qb, hb, margin, out, k)
    k = sphere_box(a1, r, xb, qb, hb, margin, out, k)
    # the segment's point closest to the box, when it lies between the ends
    t = 0.5
    d = sub(a1, a0)
    dd = dot(d, d)
    if dd < 1e-300:
        return k
    for _ in range(4):
        p = add(a0, scale(d, t))
        pl = qrot_inv(qb, sub(p, xb))
        cl = (min(hb[0], max(-hb[0], pl[0])), min(hb[1], max(-hb[1], pl[1])), min(hb[2], max(-hb[2], pl[2])))
        cw = add(xb, qrot(qb, cl))
        t = min(1.0, max(0.0, dot(sub(cw, a0), d) / dd))
    if 0.05 < t < 0.95:
        k = sphere_box(add(a0, scale(d, t)), r, xb, qb, hb, margin, out, k)
    return k


@njit(**LEAF)
def _clip(poly, n_in, tmp, axis, offset, sign):
    """Keep the part of polygon ``poly[:n_in]`` with ``sign * (p · axis) <= offset``; result in ``poly``."""
    n_out = 0
    for i in range(n_in):
        j = (i + 1) % n_in
        pi = (poly[i, 0], poly[i, 1], poly[i, 2])
        pj = (poly[j, 0], poly[j, 1], poly[j, 2])
        di = sign * dot(pi, axis) - offset
        dj = sign * dot(pj, axis) - offset
        if di <= 0.0:
            tmp[n_out, 0] = pi[0]
            tmp[n_out, 1] = pi[1]
            tmp[n_out, 2] = pi[2]
            n_out += 1
        if (di <= 0.0) != (dj <= 0.0):
            t = di / (di - dj)
            tmp[n_out, 0] = pi[0] + (pj[0] - pi[0]) * t
            tmp[n_out, 1] = pi[1] + (pj[1] - pi[1]) * t
            tmp[n_out, 2] = pi[2] + (pj[2] - pi[2]) * t
            n_out += 1
    for i in range(n_out):
        poly[i, 0] = tmp[i, 0]
        poly[i, 1] = tmp[i, 1]
        poly[i, 2] = tmp[i, 2]
    return n_out


@njit(**LEAF)
def _axes(q):
    return qrot(q, (1.0, 0.0, 0.0)), qrot(q, (0.0, 1.0, 0.0)), qrot(q, (0.0, 0.0, 1.0))


@njit(**LEAF)
def _face_contacts(xr, qr, hr, i, nr, xi, qi, hi, margin, poly, tmp, pts, npts):
    """Clip the incident box's face against reference face ``i`` (outward normal ``nr``).

    Writes ``(p_ref, p_inc, depth)`` rows into ``pts``; returns the new count.
    """
    ar = _axes(qr)
    ai = _axes(qi)
    # incident face: the face of the other box most anti-parallel to nr
    best = 0
    bd = dot(ai[0], nr)
    for j in range(1, 3):
        d = dot(ai[j], nr)
        if abs(d) > abs(bd):
            bd = d
            best = j
    s = -1.0 if bd > 0.0 else 1.0
    ninc = scale(ai[best], s)
    c = add(xi, scale(ninc, hi[best]))
    j1 = (best + 1) % 3
    j2 = (best + 2) % 3
    u = scale(ai[j1], hi[j1])
    w = scale(ai[j2], hi[j2])
    v0 = add(c, add(u, w))
    v1 = add(c, sub(u, w))
    v2 = sub(c, add(u, w))
    v3 = sub(c, sub(u, w))
    for j in range(3):
        poly[0, j] = v0[j]
        poly[1, j] = v1[j]
        poly[2, j] = v2[j]
        poly[3, j] = v3[j]
    m = 4
    k1 = (i + 1) % 3
    k2 = (i + 2) % 3
    cr = add(xr, scale(nr, hr[i]))
    for kk, sg in ((k1, 1.0), (k1, -1.0), (k2, 1.0), (k2, -1.0)):
        ax = ar[kk]
        off = hr[kk] + sg * dot(xr, ax)
        m = _clip(poly, m, tmp, ax, off, sg)
        if m == 0:
            return npts
    ref_off = dot(cr, nr)
    for j in range(m):
        p = (poly[j, 0], poly[j, 1], poly[j, 2])
        depth = ref_off - dot(p, nr)
        if depth > -margin and npts < pts.shape[0]:
            pr = add(p, scale(nr, depth))
            for t in range(3):
                pts[npts, t] = pr[t]
                pts[npts, 3 + t] = p[t]
            pts[npts, 6] = depth
            npts += 1
    return npts


@njit(**LEAF)
def _reduce4(pts, m):
    """Keep at most four of ``m`` clipped points: the deepest and three that span the patch."""
    if m <= 4:
        return m
    best = 0
    for j in range(1, m):
        if pts[j, 6] > pts[best, 6]:
            best = j
    far = -1.0
    b1 = best
    for j in range(m):
        d = (pts[j, 3] - pts[best, 3]) ** 2 + (pts[j, 4] - pts[best, 4]) ** 2 + (pts[j, 5] - pts[best, 5]) ** 2
        if d > far:
            far = d
            b1 = j
    p0 = (pts[best, 3], pts[best, 4], pts[best, 5])
    p1 = (pts[b1, 3], pts[b1, 4], pts[b1, 5])
    e = sub(p1, p0)
    ref = (0.0, 0.0, 0.0)
    amax = -1.0
    b2 = best
    for j in range(m):
        pj = (pts[j, 3], pts[j, 4], pts[j, 5])
        cr = cross(e, sub(pj, p0))
        a = norm(cr)
        if a > amax:
            amax = a
            b2 = j
            ref = cr
    amin = 0.0
    b3 = best
    for j in range(m):
        pj = (pts[j, 3], pts[j, 4], pts[j, 5])
        a = dot(cross(e, sub(pj, p0)), ref)
        if a < amin:
            amin = a
            b3 = j
    # the kept rows, distinct, in that order, moved to the front (held as tuples: no allocation)
    r0, r1, r2, r3 = _row7(pts, best), _row7(pts, b1), _row7(pts, b2), _row7(pts, b3)
    _put7(pts, 0, r0)
    n = 1
    if b1 != best:
        _put7(pts, n, r1)
        n += 1
    if b2 != best and b2 != b1:
        _put7(pts, n, r2)
        n += 1
    if b3 != best and b3 != b1 and b3 != b2:
        _put7(pts, n, r3)
        n += 1
    return n


@njit(**LEAF)
def _row7(pts, j):
    return (pts[j, 0], pts[j, 1], pts[j, 2], pts[j, 3], pts[j, 4], pts[j, 5], pts[j, 6])


@njit(**LEAF)
def _put7(pts, j, r):
    for t in range(7):
        pts[j, t] = r[t]


@njit(**LEAF)
def _absdots(a, B):
    return (abs(dot(a, B[0])) + 1e-9, abs(dot(a, B[1])) + 1e-9, abs(dot(a, B[2])) + 1e-9)


@njit(**LEAF)
def box_box(xa, qa, ha, xb, qb, hb, margin, out, k, poly, tmp, pts):
    """Separating-axis test of two boxes and a contact manifold of up to four points."""
    A = _axes(qa)
    B = _axes(qb)
    T = sub(xb, xa)
    C = (_absdots(A[0], B), _absdots(A[1], B), _absdots(A[2], B))  # |A_i · B_j| (no allocation)
    best_face = -1e300
    face_code = 0
    for i in range(3):
        rb = hb[0] * C[i][0] + hb[1] * C[i][1] + hb[2] * C[i][2]
        sep = abs(dot(T, A[i])) - (ha[i] + rb)
        if sep > margin:
            return k
        if sep > best_face:
            best_face = sep
            face_code = i
    for j in range(3):
        ra = ha[0] * C[0][j] + ha[1] * C[1][j] + ha[2] * C[2][j]
        sep = abs(dot(T, B[j])) - (ra + hb[j])
        if sep > margin:
            return k
        if sep > best_face:
            best_face = sep
            face_code = 3 + j
    best_edge = -1e300
    ei = 0
    ej = 0
    eL = (0.0, 0.0, 0.0)
    for i in range(3):
        for j in range(3):
            L, ln = unit(cross(A[i], B[j]))
            if ln < 1e-6:
                continue
            ra = ha[0] * abs(dot(A[0], L)) + ha[1] * abs(dot(A[1], L)) + ha[2] * abs(dot(A[2], L))
            rb = hb[0] * abs(dot(B[0], L)) + hb[1] * abs(dot(B[1], L)) + hb[2] * abs(dot(B[2], L))
            sep = abs(dot(T, L)) - (ra + rb)
            if sep > margin:
                return k
            if sep > best_edge:
                best_edge = sep
                ei = i
                ej = j
                eL = L
    hmax = max(max(ha[0], ha[1]), max(ha[2], max(hb[0], max(hb[1], hb[2]))))
    if best_edge > 0.95 * best_face + 1e-3 * hmax and best_edge > best_face:
        L = eL
        if dot(T, L) < 0.0:
            L = scale(L, -1.0)
        ca = xa
        for m in range(3):
            if m != ei:
                ca = add(ca, scale(A[m], ha[m] if dot(A[m], L) > 0.0 else -ha[m]))
        cb = xb
        for m in range(3):
            if m != ej:
                cb = add(cb, scale(B[m], -hb[m] if dot(B[m], L) > 0.0 else hb[m]))
        pa, pb = closest_segments(sub(ca, scale(A[ei], ha[ei])), add(ca, scale(A[ei], ha[ei])),
                                  sub(cb, scale(B[ej], hb[ej])), add(cb, scale(B[ej], hb[ej])))
        return _put(out, k, pa, pb, scale(L, -1.0))
    if face_code < 3:
        i = face_code
        nr = A[i] if dot(T, A[i]) >= 0.0 else scale(A[i], -1.0)
        m = _face_contacts(xa, qa, ha, i, nr, xb, qb, hb, margin, poly, tmp, pts, 0)
        m = _reduce4(pts, m)
        n = scale(nr, -1.0)
        for j in range(m):
            k = _put(out, k, (pts[j, 0], pts[j, 1], pts[j, 2]), (pts[j, 3], pts[j, 4], pts[j, 5]), n)
        return k
    i = face_code - 3
    nr = B[i] if dot(T, B[i]) <= 0.0 else scale(B[i], -1.0)
    m = _face_contacts(xb, qb, hb, i, nr, xa, qa, ha, margin, poly, tmp, pts, 0)
    m = _reduce4(pts, m)
    for j in range(m):
        k = _put(out, k, (pts[j, 3], pts[j, 4], pts[j, 5]), (pts[j, 0], pts[j, 1], pts[j, 2]), nr)
    return k


@njit(**LEAF)
def collide(ta, xa, qa, da, tb, xb, qb, db, margin, out, k, poly, tmp, pts):
    """Contacts of shape A against shape B appended to ``out`` from row ``k``; returns the new count."""
    k0 = k
    if ta == SPHERE and tb == SPHERE:
        return sphere_sphere(xa, da[0], xb, db[0], margin, out, k)
    if ta == SPHERE and tb == BOX:
        return sphere_box(xa, da[0], xb, qb, db, margin, out, k)
    if ta == BOX and tb == SPHERE:
        k = sphere_box(xb, db[0], xa, qa, da, margin, out, k)
        _flip(out, k0, k)
        return k
    if ta == CAPSULE and tb == SPHERE:
        return capsule_sphere(xa, qa, da, xb, db[0], margin, out, k)
    if ta == SPHERE and tb == CAPSULE:
        k = capsule_sphere(xb, qb, db, xa, da[0], margin, out, k)
        _flip(out, k0, k)
        return k
    if ta == CAPSULE and tb == CAPSULE:
        return capsule_capsule(xa, qa, da, xb, qb, db, margin, out, k)
    if ta == CAPSULE and tb == BOX:
        return capsule_box(xa, qa, da, xb, qb, db, margin, out, k)
    if ta == BOX and tb == CAPSULE:
        k = capsule_box(xb, qb, db, xa, qa, da, margin, out, k)
        _flip(out, k0, k)
        return k
    if ta == BOX and tb == BOX:
        return box_box(xa, qa, da, xb, qb, db, margin, out, k, poly, tmp, pts)
    return k


@njit(**LEAF)
def collide_plane(ta, x, q, d, plane, margin, out, k):
    """Contacts of a shape against the half-space ``n · p + d >= 0`` (``plane = (n, d)``)."""
    n = (plane[0], plane[1], plane[2])
    off = plane[3]
    if ta == BOX:
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                for sz in (-1.0, 1.0):
                    p = add(x, qrot(q, (sx * d[0], sy * d[1], sz * d[2])))
                    dist = dot(n, p) + off
                    if dist < margin:
                        k = _put(out, k, p, sub(p, scale(n, dist)), n)
        return k
    if ta == SPHERE:
        dist = dot(n, x) + off - d[0]
        if dist < margin:
            p = sub(x, scale(n, d[0]))
            k = _put(out, k, p, sub(p, scale(n, dist)), n)
        return k
    if ta == CAPSULE:
        p0, p1 = capsule_ends(x, q, d)
        for c in (p0, p1):
            dist = dot(n, c) + off - d[0]
            if dist < margin:
                p = sub(c, scale(n, d[0]))
                k = _put(out, k, p, sub(p, scale(n, dist)), n)
        return k
    return k
