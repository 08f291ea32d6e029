"""The XPBD rigid-body step (Müller et al. 2020, "Detailed Rigid Body Simulation with XPBD") in numba.

One call advances every body of every doll by ``dt`` in ``substeps`` substeps. Each substep:

1. **predict**: damping (exact exponential), gravity and user forces (symplectic Euler), and the
   torque-free rotation by a symplectic splitting of the free rigid body (Dullweber, Leimkuhler,
   McLachlan 1997): three exact rotations about the body's principal axes, so world angular
   momentum is conserved to round-off and energy stays bounded, also for thin, fast-spinning limbs;
2. **narrow phase** on the predicted poses (planes, static spheres and boxes, body pairs found by
   the broad phase for this step);
3. ``iterations`` Gauss-Seidel passes over joints (angular drive, swing and twist limits, ball
   joint) and contacts (non-penetration and static friction), all positional and solved together,
   then ``contact_passes`` more over the contacts alone (ground contacts last in every pass);
4. **velocities** from the corrections: ``v = (x - x_prev) / h`` and ``ω = ω_pred + 2 log(q q_pred⁻¹) / h``
   (the free rotation keeps its exact velocity; only what the constraints changed is differenced);
5. ``vel_iterations`` passes of the contact velocity solve: restitution (target ``-e vₙ`` of the
   pre-substep approach speed, none below ``2|g|h``; each body's contacts with static geometry
   solved together as a block), Coulomb dynamic friction bounded by the contact's normal
   impulse, and no net pulling impulse (contacts never stick).

Array layout (all float64 unless said): ``x (N,3)``, ``q (N,4)`` xyzw, ``v, w (N,3)`` world linear and
angular velocity, ``inv_m (N,)``, ``inv_i (N,3)`` body-space principal inverse inertia, ``shape (N,)``
int32, ``dims (N,3)``, ``mat (N,2)`` restitution and friction, ``force, torque (N,3)`` held over the
step. Joint and contact columns are named by the ``J_*`` and ``C_*`` constants below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._vec import (
    LEAF,
    add, cross, dot, inv_inertia_mul, norm, qconj, qexp_axis, qlog, qmul, qnormalize,
    qadd_rotvec, qrot, qrot_inv, scale, sub, unit,
)
from . import jointtree
from .broadphase import sweep_pairs
from ._atomic import fetch_add
from .islands import build_islands
from .narrowphase import MAX_PAIR_CONTACTS, SPHERE, collide, collide_plane

_J = dict(cache=True, nogil=True, error_model="numpy")

# joint float columns
J_LA, J_LB = 0, 3            # anchors in body A / body B space (world point when the body is -1)
J_COMPLIANCE = 6             # ball joint compliance (m/N), 0 = rigid
J_SWING = 7                  # swing limit (rad) between the twist axes; >= pi: none
J_TWIST_MIN, J_TWIST_MAX = 8, 9
J_AXIS_A, J_AXIS_B = 10, 13  # twist axes in body space
J_PERP_A, J_PERP_B = 16, 19  # reference axes perpendicular to them (for twist)
J_DRIVE_Q = 22               # target orientation of B relative to A (xyzw)
J_DRIVE_COMPLIANCE = 26      # < 0: no drive
J_LIMIT_COMPLIANCE = 27
J_COLS = 28

# contact float columns
C_N, C_RA, C_RB = 0, 3, 6
C_E, C_MU, C_LN, C_LT, C_VN0, C_JN, C_JT = 9, 10, 11, 12, 13, 14, 15
C_RAW, C_RBW, C_WN = 18, 21, 24  # world lever arms and normal mass, set for the velocity passes
C_KEEP = 25                      # overlap left in this substep: the old overlap less max_push
C_BLOCK = 26                     # 1: its normal impulse is solved in its body's block
C_COLS = 27
MAX_BLOCK = 8                    # static contacts per body solved together

# scratch columns per body
S_XP, S_QP, S_VP, S_WP, S_QPRED, S_IW = 0, 3, 7, 10, 13, 17
S_COLS = 26


@njit(**LEAF)
def _v3(a, i):
    return (a[i, 0], a[i, 1], a[i, 2])


@njit(**LEAF)
def _v3o(a, i, o):
    return (a[i, o], a[i, o + 1], a[i, o + 2])


@njit(**LEAF)
def _q4(a, i):
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3])


@njit(**LEAF)
def _set3(a, i, v):
    a[i, 0] = v[0]
    a[i, 1] = v[1]
    a[i, 2] = v[2]


@njit(**LEAF)
def _set4(a, i, v):
    a[i, 0] = v[0]
    a[i, 1] = v[1]
    a[i, 2] = v[2]
    a[i, 3] = v[3]


@njit(**LEAF)
def _free_rotation(q, w, inv_i, h):
    """Exact-splitting step of the torque-free rigid body: returns ``(q, w)`` after ``h``."""
    wb = qrot_inv(q, w)
    lb0 = wb[0] / inv_i[0]
    lb1 = wb[1] / inv_i[1]
    lb2 = wb[2] / inv_i[2]
    for axis, frac in ((0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)):
        if axis == 0:
            ang = lb0 * inv_i[0] * h * frac
        elif axis == 1:
            ang = lb1 * inv_i[1] * h * frac
        else:
            ang = lb2 * inv_i[2] * h * frac
        if ang == 0.0:
            continue
        q = qmul(q, qexp_axis(axis, ang))
        c = math.cos(ang)
        s = math.sin(ang)
        # body-space momentum turns by -ang about the axis (world momentum is unchanged)
        if axis == 0:
            lb1, lb2 = c * lb1 + s * lb2, -s * lb1 + c * lb2
        elif axis == 1:
            lb2, lb0 = c * lb2 + s * lb0, -s * lb2 + c * lb0
        else:
            lb0, lb1 = c * lb0 + s * lb1, -s * lb0 + c * lb1
    q = qnormalize(q)
    w = qrot(q, (lb0 * inv_i[0], lb1 * inv_i[1], lb2 * inv_i[2]))
    return q, w


@njit(**LEAF)
def _predict(x, q, v, w, inv_m, inv_i, force, torque, gravity, h, lin_damp, ang_damp, scratch, bl):
    dl = math.exp(-lin_damp * h)
    da = math.exp(-ang_damp * h)
    for ii in range(bl.shape[0]):
        i = bl[ii]
        for j in range(3):
            scratch[i, S_XP + j] = x[i, j]
            scratch[i, S_VP + j] = v[i, j]
            scratch[i, S_WP + j] = w[i, j]
        for j in range(4):
            scratch[i, S_QP + j] = q[i, j]
        im = inv_m[i]
        if im == 0.0:
            for j in range(4):
                scratch[i, S_QPRED + j] = q[i, j]
            continue
        for j in range(3):
            v[i, j] = v[i, j] * dl + h * (gravity[j] + force[i, j] * im)
            x[i, j] += h * v[i, j]
        qi = _q4(q, i)
        ii = _v3(inv_i, i)
        wi = scale(_v3(w, i), da)
        tq = _v3(torque, i)
        if tq[0] != 0.0 or tq[1] != 0.0 or tq[2] != 0.0:
            wi = add(wi, scale(inv_inertia_mul(qi, ii, tq), h))
        qn, wn = _free_rotation(qi, wi, ii, h)
        _set4(q, i, qn)
        _set3(w, i, wn)
        for j in range(4):
            scratch[i, S_QPRED + j] = qn[j]
    return 0


@njit(**LEAF)
def _emit(ci, cf, k, a, b, pa, pb, n, x, q, v, w, scratch, e, mu, max_push):
    if k >= ci.shape[0]:
        return k + 1
    ci[k, 0] = a
    ci[k, 1] = b
    qa = _q4(q, a)
    xa = _v3(x, a)
    ra_w = sub(pa, xa)
    ra = qrot_inv(qa, ra_w)
    va = add(_v3o(scratch, a, S_VP), cross(_v3o(scratch, a, S_WP), ra_w))
    if b >= 0:
        qb = _q4(q, b)
        xb = _v3(x, b)
        rb_w = sub(pb, xb)
        rb = qrot_inv(qb, rb_w)
        vb = add(_v3o(scratch, b, S_VP), cross(_v3o(scratch, b, S_WP), rb_w))
    else:
        rb = pb
        vb = (0.0, 0.0, 0.0)
    # how deep the same two material points overlapped when the substep began
    pa0 = add(_v3o(scratch, a, S_XP), qrot(_q4o(scratch, a, S_QP), ra))
    pb0 = add(_v3o(scratch, b, S_XP), qrot(_q4o(scratch, b, S_QP), rb)) if b >= 0 else pb
    cf[k, C_KEEP] = max(dot(sub(pb0, pa0), n) - max_push, 0.0)
    for j in range(3):
        cf[k, C_N + j] = n[j]
        cf[k, C_RA + j] = ra[j]
        cf[k, C_RB + j] = rb[j]
        cf[k, C_JT + j] = 0.0
    cf[k, C_E] = e
    cf[k, C_MU] = mu
    cf[k, C_LN] = 0.0
    cf[k, C_LT] = 0.0
    cf[k, C_JN] = 0.0
    cf[k, C_VN0] = dot(n, sub(va, vb))
    return k + 1


@njit(**LEAF)
def _reach(v, w, bound, i, h):
    """How far any point of body ``i`` can move in a substep (speculative contact margin)."""
    return h * (math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2) + bound[i] * math.sqrt(w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2))


@njit(**LEAF)
def _contacts(x, q, v, w, inv_m, shape, dims, bound, mat, planes, plane_mat, spheres, sphere_mat,
              boxes, box_mat, pairs, npairs, margin, max_push, h, ci, cf, scratch, buf, poly, tmp, pts, bl):
    k = 0
    ident = (0.0, 0.0, 0.0, 1.0)
    for ii in range(bl.shape[0]):
        i = bl[ii]
        if inv_m[i] == 0.0:
            continue
        xi = _v3(x, i)
        qi = _q4(q, i)
        di = _v3(dims, i)
        marg = margin + _reach(v, w, bound, i, h)
        for s in range(spheres.shape[0]):
            c0 = (spheres[s, 0], spheres[s, 1], spheres[s, 2])
            rr = bound[i] + spheres[s, 3] + marg
            d = sub(xi, c0)
            if dot(d, d) > rr * rr:
                continue
            m = collide(shape[i], xi, qi, di, SPHERE, c0, ident, (spheres[s, 3], 0.0, 0.0), marg, buf, 0, poly, tmp, pts)
            e = 0.5 * (mat[i, 0] + sphere_mat[s, 0])
            mu = 0.5 * (mat[i, 1] + sphere_mat[s, 1])
            for c in range(m):
                k = _emit(ci, cf, k, i, -1, _v3o(buf, c, 0), _v3o(buf, c, 3), _v3o(buf, c, 6), x, q, v, w, scratch, e, mu, max_push)
        for s in range(boxes.shape[0]):
            xb = (boxes[s, 0], boxes[s, 1], boxes[s, 2])
            qb = (boxes[s, 3], boxes[s, 4], boxes[s, 5], boxes[s, 6])
            hb = (boxes[s, 7], boxes[s, 8], boxes[s, 9])
            rr = bound[i] + norm(hb) + marg
            d = sub(xi, xb)
            if dot(d, d) > rr * rr:
                continue
            m = collide(shape[i], xi, qi, di, 0, xb, qb, hb, marg, buf, 0, poly, tmp, pts)
            e = 0.5 * (mat[i, 0] + box_mat[s, 0])
            mu = 0.5 * (mat[i, 1] + box_mat[s, 1])
            for c in range(m):
                k = _emit(ci, cf, k, i, -1, _v3o(buf, c, 0), _v3o(buf, c, 3), _v3o(buf, c, 6), x, q, v, w, scratch, e, mu, max_push)
    for pp in range(npairs):
        a = pairs[pp, 0]
        b = pairs[pp, 1]
        pmarg = margin + _reach(v, w, bound, a, h) + _reach(v, w, bound, b, h)
        xa = _v3(x, a)
        xb = _v3(x, b)
        rr = bound[a] + bound[b] + pmarg
        d = sub(xa, xb)
        if dot(d, d) > rr * rr:
            continue
        m = collide(shape[a], xa, _q4(q, a), _v3(dims, a), shape[b], xb, _q4(q, b), _v3(dims, b), pmarg, buf, 0, poly, tmp, pts)
        e = 0.5 * (mat[a, 0] + mat[b, 0])
        mu = 0.5 * (mat[a, 1] + mat[b, 1])
        for c in range(m):
            k = _emit(ci, cf, k, a, b, _v3o(buf, c, 0), _v3o(buf, c, 3), _v3o(buf, c, 6), x, q, v, w, scratch, e, mu, max_push)
    # planes last: Gauss-Seidel ends every pass on them, so the ground wins where a limb is
    # wedged between it and an obstacle
    for ii in range(bl.shape[0]):
        i = bl[ii]
        if inv_m[i] == 0.0:
            continue
        xi = _v3(x, i)
        qi = _q4(q, i)
        di = _v3(dims, i)
        marg = margin + _reach(v, w, bound, i, h)
        for p in range(planes.shape[0]):
            if planes[p, 0] * xi[0] + planes[p, 1] * xi[1] + planes[p, 2] * xi[2] + planes[p, 3] - bound[i] > marg:
                continue
            m = collide_plane(shape[i], xi, qi, di, planes[p], marg, buf, 0)
            e = 0.5 * (mat[i, 0] + plane_mat[p, 0])
            mu = 0.5 * (mat[i, 1] + plane_mat[p, 1])
            for c in range(m):
                k = _emit(ci, cf, k, i, -1, _v3o(buf, c, 0), _v3o(buf, c, 3), _v3o(buf, c, 6), x, q, v, w, scratch, e, mu, max_push)
    return k


@njit(**LEAF)
def _pos_w(inv_m, inv_i, q, i, r, n):
    """Generalised inverse mass of body ``i`` at world lever arm ``r`` along ``n`` (0 for -1)."""
    if i < 0:
        return 0.0
    rn = cross(r, n)
    return inv_m[i] + dot(rn, inv_inertia_mul(_q4(q, i), _v3(inv_i, i), rn))


@njit(**LEAF)
def _ang_w(inv_i, q, i, n):
    if i < 0:
        return 0.0
    return dot(n, inv_inertia_mul(_q4(q, i), _v3(inv_i, i), n))


@njit(**LEAF)
def _apply_pos(x, q, inv_m, inv_i, i, r, p):
    """Positional impulse ``p`` at world lever arm ``r`` on body ``i``."""
    if i < 0 or inv_m[i] == 0.0:
        return
    im = inv_m[i]
    x[i, 0] += p[0] * im
    x[i, 1] += p[1] * im
    x[i, 2] += p[2] * im
    qi = _q4(q, i)
    _set4(q, i, qadd_rotvec(qi, inv_inertia_mul(qi, _v3(inv_i, i), cross(r, p))))


@njit(**LEAF)
def _apply_rot(q, inv_m, inv_i, i, p):
    """Angular positional impulse ``p`` on body ``i``."""
    if i < 0 or inv_m[i] == 0.0:
        return
    qi = _q4(q, i)
    _set4(q, i, qadd_rotvec(qi, inv_inertia_mul(qi, _v3(inv_i, i), p)))


@njit(**LEAF)
def _angular_constraint(q, inv_m, inv_i, a, b, axis, angle, compliance, lam, h):
    """Reduce the rotation of ``a`` relative to ``b`` by ``angle`` about ``axis``; returns Δλ."""
    wa = _ang_w(inv_i, q, a, axis)
    wb = _ang_w(inv_i, q, b, axis)
    at = compliance / (h * h)
    den = wa + wb + at
    if den <= 0.0:
        return 0.0
    dl = (angle - at * lam) / den
    _apply_rot(q, inv_m, inv_i, a, scale(axis, dl))
    _apply_rot(q, inv_m, inv_i, b, scale(axis, -dl))
    return dl


@njit(**LEAF)
def _body_pose(x, q, i, local):
    if i < 0:
        return local, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    qi = _q4(q, i)
    r = qrot(qi, local)
    return add(_v3(x, i), r), qi, r


@njit(**LEAF)
def _solve_joints(x, q, inv_m, inv_i, ji, jf, jl, h, jdirect, jlist):
    """One Gauss-Seidel pass over the joints ``jlist``: angular parts, and the ball part of those
    not in the direct tree solve (``jdirect[j] == 0``)."""
    for jj in range(jlist.shape[0]):
        j = jlist[jj]
        a = ji[j, 0]
        b = ji[j, 1]
        qa = _q4(q, a) if a >= 0 else (0.0, 0.0, 0.0, 1.0)
        qb = _q4(q, b) if b >= 0 else (0.0, 0.0, 0.0, 1.0)
        # soft drive toward a target relative orientation
        if jf[j, J_DRIVE_COMPLIANCE] >= 0.0:
            target = qmul(qa, (jf[j, J_DRIVE_Q], jf[j, J_DRIVE_Q + 1], jf[j, J_DRIVE_Q + 2], jf[j, J_DRIVE_Q + 3]))
            err = qlog(qmul(target, qconj(qb)))  # rotation taking b to its target
            axis, ang = unit(err)
            if ang > 1e-12:
                jl[j, 1] += _angular_constraint(q, inv_m, inv_i, a, b, scale(axis, -1.0), ang, jf[j, J_DRIVE_COMPLIANCE], jl[j, 1], h)
                qa = _q4(q, a) if a >= 0 else qa
                qb = _q4(q, b) if b >= 0 else qb
        lc = jf[j, J_LIMIT_COMPLIANCE]
        swing = jf[j, J_SWING]
        if swing < math.pi:
            aw = qrot(qa, (jf[j, J_AXIS_A], jf[j, J_AXIS_A + 1], jf[j, J_AXIS_A + 2]))
            bw = qrot(qb, (jf[j, J_AXIS_B], jf[j, J_AXIS_B + 1], jf[j, J_AXIS_B + 2]))
            cr = cross(aw, bw)
            axis, s = unit(cr)
            ang = math.atan2(s, dot(aw, bw))
            if ang > swing and s > 1e-12:
                jl[j, 2] += _angular_constraint(q, inv_m, inv_i, a, b, axis, ang - swing, lc, 0.0, h)
                qa = _q4(q, a) if a >= 0 else qa
                qb = _q4(q, b) if b >= 0 else qb
        tmin = jf[j, J_TWIST_MIN]
        tmax = jf[j, J_TWIST_MAX]
        if tmin > -math.pi or tmax < math.pi:
            aw = qrot(qa, (jf[j, J_AXIS_A], jf[j, J_AXIS_A + 1], jf[j, J_AXIS_A + 2]))
            bw = qrot(qb, (jf[j, J_AXIS_B], jf[j, J_AXIS_B + 1], jf[j, J_AXIS_B + 2]))
            nm, ln = unit(add(aw, bw))
            if ln > 1e-6:
                pa = qrot(qa, (jf[j, J_PERP_A], jf[j, J_PERP_A + 1], jf[j, J_PERP_A + 2]))
                pb = qrot(qb, (jf[j, J_PERP_B], jf[j, J_PERP_B + 1], jf[j, J_PERP_B + 2]))
                p1, l1 = unit(sub(pa, scale(nm, dot(pa, nm))))
                p2, l2 = unit(sub(pb, scale(nm, dot(pb, nm))))
                if l1 > 1e-9 and l2 > 1e-9:
                    phi = math.atan2(dot(cross(p1, p2), nm), dot(p1, p2))
                    if phi > tmax:
                        jl[j, 3] += _angular_constraint(q, inv_m, inv_i, a, b, nm, phi - tmax, lc, 0.0, h)
                    elif phi < tmin:
                        jl[j, 3] += _angular_constraint(q, inv_m, inv_i, a, b, scale(nm, -1.0), tmin - phi, lc, 0.0, h)
        # ball joint: the two anchors coincide
        if jdirect[j]:
            continue
        pa, qa, ra = _body_pose(x, q, a, (jf[j, J_LA], jf[j, J_LA + 1], jf[j, J_LA + 2]))
        pb, qb, rb = _body_pose(x, q, b, (jf[j, J_LB], jf[j, J_LB + 1], jf[j, J_LB + 2]))
        d = sub(pb, pa)
        n, c = unit(d)
        if c > 1e-14:
            wa = _pos_w(inv_m, inv_i, q, a, ra, n)
            wb = _pos_w(inv_m, inv_i, q, b, rb, n)
            at = jf[j, J_COMPLIANCE] / (h * h)
            den = wa + wb + at
            if den > 0.0:
                dl = (c - at * jl[j, 0]) / den
                jl[j, 0] += dl
                p = scale(n, dl)
                _apply_pos(x, q, inv_m, inv_i, a, ra, p)
                _apply_pos(x, q, inv_m, inv_i, b, rb, scale(p, -1.0))


@njit(**LEAF)
def _contact_points(x, q, ci, cf, k):
    a = ci[k, 0]
    b = ci[k, 1]
    qa = _q4(q, a)
    ra = qrot(qa, _v3o(cf, k, C_RA))
    pa = add(_v3(x, a), ra)
    if b >= 0:
        rb = qrot(_q4(q, b), _v3o(cf, k, C_RB))
        pb = add(_v3(x, b), rb)
    else:
        pb = _v3o(cf, k, C_RB)
        rb = (0.0, 0.0, 0.0)
    return a, b, pa, ra, pb, rb


@njit(**LEAF)
def _lever_w(inv_m, inv_i, q, i, r, n):
    """``(w, I_w⁻¹ (r × n))`` of body ``i`` at world lever arm ``r`` along ``n``: its generalised
    inverse mass and the rotation a unit positional impulse gives it (zeros for -1 / static)."""
    if i < 0 or inv_m[i] == 0.0:
        return 0.0, (0.0, 0.0, 0.0)
    rn = cross(r, n)
    t = inv_inertia_mul(_q4(q, i), _v3(inv_i, i), rn)
    return inv_m[i] + dot(rn, t), t


@njit(**LEAF)
def _push(x, q, inv_m, i, n, dl, rot):
    """Apply the positional impulse ``dl n`` to body ``i`` whose rotation per unit impulse is ``rot``
    (from :func:`_lever_w`): the same update as :func:`_apply_pos`, without recomputing ``I_w⁻¹``."""
    if i < 0 or inv_m[i] == 0.0:
        return
    im = inv_m[i] * dl
    x[i, 0] += n[0] * im
    x[i, 1] += n[1] * im
    x[i, 2] += n[2] * im
    _set4(q, i, qadd_rotvec(_q4(q, i), scale(rot, dl)))


@njit(**LEAF)
def _solve_contacts(x, q, inv_m, inv_i, ci, cf, nc, scratch, h):
    """Non-penetration and static friction. New overlap is removed whole; overlap the two points
    already had when the substep began (bodies created inside each other) only by ``max_push``
    per substep, so it is pushed out at a bounded speed instead of launching the bodies."""
    for k in range(nc):
        a, b, pa, ra, pb, rb = _contact_points(x, q, ci, cf, k)
        n = _v3o(cf, k, C_N)
        d = dot(sub(pb, pa), n) - cf[k, C_KEEP]
        if d <= 0.0:
            continue
        wa, ta = _lever_w(inv_m, inv_i, q, a, ra, n)
        wb, tb = _lever_w(inv_m, inv_i, q, b, rb, n)
        den = wa + wb
        if den <= 0.0:
            continue
        dl = d / den
        cf[k, C_LN] += dl
        _push(x, q, inv_m, a, n, dl, ta)
        _push(x, q, inv_m, b, n, -dl, tb)
        # static friction: undo the tangential slip of the contact points in this substep
        mu = cf[k, C_MU]
        if mu <= 0.0:
            continue
        a, b, pa, ra, pb, rb = _contact_points(x, q, ci, cf, k)
        pa0 = add(_v3o(scratch, a, S_XP), qrot(_q4o(scratch, a, S_QP), _v3o(cf, k, C_RA)))
        if b >= 0:
            pb0 = add(_v3o(scratch, b, S_XP), qrot(_q4o(scratch, b, S_QP), _v3o(cf, k, C_RB)))
        else:
            pb0 = pb
        dp = sub(sub(pa, pa0), sub(pb, pb0))
        dpt = sub(dp, scale(n, dot(dp, n)))
        t, lt = unit(dpt)
        if lt < 1e-14:
            continue
        wa, ta = _lever_w(inv_m, inv_i, q, a, ra, t)
        wb, tb = _lever_w(inv_m, inv_i, q, b, rb, t)
        dlt = lt / (wa + wb)
        if cf[k, C_LT] + dlt <= mu * cf[k, C_LN]:
            cf[k, C_LT] += dlt
            _push(x, q, inv_m, a, t, -dlt, ta)
            _push(x, q, inv_m, b, t, dlt, tb)


@njit(**LEAF)
def _q4o(a, i, o):
    return (a[i, o], a[i, o + 1], a[i, o + 2], a[i, o + 3])


@njit(**LEAF)
def _update_velocities(x, q, v, w, inv_m, scratch, h, bl):
    for ii in range(bl.shape[0]):
        i = bl[ii]
        if inv_m[i] == 0.0:
            continue
        for j in range(3):
            v[i, j] = (x[i, j] - scratch[i, S_XP + j]) / h
        dq = qmul(_q4(q, i), qconj(_q4o(scratch, i, S_QPRED)))
        r = qlog(dq)
        w[i, 0] += r[0] / h
        w[i, 1] += r[1] / h
        w[i, 2] += r[2] / h


@njit(**LEAF)
def _vel_point(v, w, i, r):
    if i < 0:
        return (0.0, 0.0, 0.0)
    return add(_v3(v, i), cross(_v3(w, i), r))


@njit(**LEAF)
def _iw_mul(scratch, i, v):
    o = S_IW
    return (
        scratch[i, o] * v[0] + scratch[i, o + 1] * v[1] + scratch[i, o + 2] * v[2],
        scratch[i, o + 3] * v[0] + scratch[i, o + 4] * v[1] + scratch[i, o + 5] * v[2],
        scratch[i, o + 6] * v[0] + scratch[i, o + 7] * v[1] + scratch[i, o + 8] * v[2],
    )


@njit(**LEAF)
def _prepare_velocities(x, q, inv_m, inv_i, ci, cf, nc, scratch, bl):
    """World inverse inertia per body and world lever arms and normal mass per contact, for the
    velocity passes (poses no longer change in them)."""
    for ii in range(bl.shape[0]):
        i = bl[ii]
        qi = _q4(q, i)
        ii = _v3(inv_i, i)
        for c in range(3):
            e = (1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0, 1.0 if c == 2 else 0.0)
            col = inv_inertia_mul(qi, ii, e)
            scratch[i, S_IW + c] = col[0]
            scratch[i, S_IW + 3 + c] = col[1]
            scratch[i, S_IW + 6 + c] = col[2]
    for k in range(nc):
        if cf[k, C_LN] <= 0.0:
            cf[k, C_WN] = 0.0
            continue
        a, b, pa, ra, pb, rb = _contact_points(x, q, ci, cf, k)
        n = _v3o(cf, k, C_N)
        ran = cross(ra, n)
        wn = inv_m[a] + dot(ran, _iw_mul(scratch, a, ran))
        if b >= 0:
            rbn = cross(rb, n)
            wn += inv_m[b] + dot(rbn, _iw_mul(scratch, b, rbn))
        for c in range(3):
            cf[k, C_RAW + c] = ra[c]
            cf[k, C_RBW + c] = rb[c]
        cf[k, C_WN] = wn


@njit(**LEAF)
def _vel_impulse(v, w, inv_m, scratch, i, r, p):
    if i < 0:
        return
    im = inv_m[i]
    if im == 0.0:
        return
    v[i, 0] += p[0] * im
    v[i, 1] += p[1] * im
    v[i, 2] += p[2] * im
    dw = _iw_mul(scratch, i, cross(r, p))
    w[i, 0] += dw[0]
    w[i, 1] += dw[1]
    w[i, 2] += dw[2]


@njit(**_J)
def _static_blocks(ci, cf, nc, bl, local):
    """Per dynamic body of the list ``bl``, its active contacts with static geometry: ``(start
    (len(bl)+1), contact list)`` indexed by the body's place in ``bl`` (``local[body]``).

    Bodies with more than ``MAX_BLOCK`` of them stay with the plain Gauss-Seidel pass."""
    n_bodies = bl.shape[0]
    start = np.zeros(n_bodies + 1, np.int64)
    for k in range(nc):
        cf[k, C_BLOCK] = 0.0
        if ci[k, 1] < 0 and cf[k, C_WN] > 0.0:
            start[local[ci[k, 0]] + 1] += 1
    for i in range(n_bodies):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    lst = np.empty(max(start[n_bodies], 1), np.int64)
    for k in range(nc):
        if ci[k, 1] < 0 and cf[k, C_WN] > 0.0:
            a = local[ci[k, 0]]
            lst[fill[a]] = k
            fill[a] += 1
    for i in range(n_bodies):
        if 0 < start[i + 1] - start[i] <= MAX_BLOCK:
            for j in range(start[i], start[i + 1]):
                cf[lst[j], C_BLOCK] = 1.0
    return start, lst


@njit(**LEAF)
def _block_rows(cf, scratch, bk, lst, s0, m, i, im):
    """Rows ``s0:s0+m`` of ``bk`` for body ``i``'s block: ``r × n`` (0:3), ``I_w⁻¹ (r × n)`` (3:6)
    and the block's Delassus matrix row (6:6+m). Poses do not change in the velocity passes, so
    :func:`_solve_blocks` builds them in the first pass and reuses them after."""
    for j in range(m):
        k = lst[s0 + j]
        c = cross(_v3o(cf, k, C_RAW), _v3o(cf, k, C_N))
        t = _iw_mul(scratch, i, c)
        for d in range(3):
            bk[s0 + j, d] = c[d]
            bk[s0 + j, 3 + d] = t[d]
    for j in range(m):
        kj = lst[s0 + j]
        for l in range(m):
            kl = lst[s0 + l]
            bk[s0 + j, 6 + l] = im * (cf[kj, C_N] * cf[kl, C_N] + cf[kj, C_N + 1] * cf[kl, C_N + 1] + cf[kj, C_N + 2] * cf[kl, C_N + 2]) \
                + bk[s0 + j, 0] * bk[s0 + l, 3] + bk[s0 + j, 1] * bk[s0 + l, 4] + bk[s0 + j, 2] * bk[s0 + l, 5]


@njit(**LEAF)
def _solve_blocks(v, w, inv_m, cf, scratch, bk, build, start, lst, h, v_rest, rhs, lo, p, bl):
    """Normal impulses of each body's static contacts solved together (projected Gauss-Seidel on
    the small Delassus matrix, in ``bk``: built first when ``build``, see :func:`_block_rows`,
    until converged): a box landing flat rebounds with exactly ``e`` and no spin, which one sweep
    over the contacts in turn cannot give. Returns the largest change."""
    change = 0.0
    for li in range(start.shape[0] - 1):
        m = start[li + 1] - start[li]
        if m == 0 or m > MAX_BLOCK:
            continue
        i = bl[li]
        im = inv_m[i]
        s0 = start[li]
        if build:
            _block_rows(cf, scratch, bk, lst, s0, m, i, im)
        for j in range(m):
            k = lst[s0 + j]
            n = _v3o(cf, k, C_N)
            r = _v3o(cf, k, C_RAW)
            vn = dot(n, _vel_point(v, w, i, r))
            vn0 = cf[k, C_VN0]
            e = cf[k, C_E] if -vn0 > v_rest else 0.0
            rhs[j] = max(-e * vn0, 0.0) - vn
            lo[j] = -cf[k, C_LN] / h - cf[k, C_JN]
            p[j] = 0.0
        for it in range(60):
            delta = 0.0
            for j in range(m):
                res = rhs[j]
                for l in range(m):
                    res -= bk[s0 + j, 6 + l] * p[l]
                ajj = bk[s0 + j, 6 + j]
                new = max(p[j] + res / ajj, lo[j])
                delta = max(delta, abs(new - p[j]) * ajj)
                p[j] = new
            if delta < 1e-7:
                break
        dv0 = 0.0
        dv1 = 0.0
        dv2 = 0.0
        dw0 = 0.0
        dw1 = 0.0
        dw2 = 0.0
        for j in range(m):
            k = lst[s0 + j]
            cf[k, C_JN] += p[j]
            change = max(change, abs(p[j]) * bk[s0 + j, 6 + j])
            dv0 += p[j] * cf[k, C_N]
            dv1 += p[j] * cf[k, C_N + 1]
            dv2 += p[j] * cf[k, C_N + 2]
            dw0 += p[j] * bk[s0 + j, 3]
            dw1 += p[j] * bk[s0 + j, 4]
            dw2 += p[j] * bk[s0 + j, 5]
        v[i, 0] += dv0 * im
        v[i, 1] += dv1 * im
        v[i, 2] += dv2 * im
        w[i, 0] += dw0
        w[i, 1] += dw1
        w[i, 2] += dw2
    return change


@njit(**LEAF)
def _solve_velocities(v, w, inv_m, ci, cf, nc, scratch, h, v_rest):
    """One Gauss-Seidel pass of restitution and dynamic friction (normal impulses of contacts in
    a block are left to :func:`_solve_blocks`); returns the largest velocity change it made (m/s)."""
    change = 0.0
    for k in range(nc):
        wn = cf[k, C_WN]
        if wn <= 0.0:
            continue
        lam = cf[k, C_LN]
        a = ci[k, 0]
        b = ci[k, 1]
        ra = _v3o(cf, k, C_RAW)
        rb = _v3o(cf, k, C_RBW)
        n = _v3o(cf, k, C_N)
        vrel = _vel_point(v, w, a, ra)
        if b >= 0:
            vrel = sub(vrel, _vel_point(v, w, b, rb))
        if cf[k, C_BLOCK] > 0.0:
            jn = 0.0
        else:
            jn = _normal_part(v, w, inv_m, cf, scratch, k, a, b, ra, rb, n, vrel, wn, lam, h, v_rest)
        if jn != 0.0:
            change = max(change, abs(jn) * wn)
            vrel = add(vrel, scale(n, jn * wn))
        mu = cf[k, C_MU]
        if mu <= 0.0:
            continue
        vt = sub(vrel, scale(n, dot(n, vrel)))
        t, lvt = unit(vt)
        acc_t = _v3o(cf, k, C_JT)
        limit = mu * max(lam / h + cf[k, C_JN], 0.0)
        if lvt < 1e-9 and dot(acc_t, acc_t) <= limit * limit:
            continue
        wt = 1.0
        if lvt > 1e-14:
            rat = cross(ra, t)
            wt = inv_m[a] + dot(rat, _iw_mul(scratch, a, rat))
            if b >= 0:
                rbt = cross(rb, t)
                wt += inv_m[b] + dot(rbt, _iw_mul(scratch, b, rbt))
            want = add(acc_t, scale(t, -lvt / wt))
        else:
            want = acc_t
        lw = norm(want)
        if lw > limit:
            want = scale(want, limit / lw)
        dj = sub(want, acc_t)
        change = max(change, norm(dj) * wt)
        cf[k, C_JT] = want[0]
        cf[k, C_JT + 1] = want[1]
        cf[k, C_JT + 2] = want[2]
        _vel_impulse(v, w, inv_m, scratch, a, ra, dj)
        _vel_impulse(v, w, inv_m, scratch, b, rb, scale(dj, -1.0))
    return change


@njit(**LEAF)
def _normal_part(v, w, inv_m, cf, scratch, k, a, b, ra, rb, n, vrel, wn, lam, h, v_rest):
    """Restitution / non-penetration impulse of one contact (applied); returns it."""
    vn = dot(n, vrel)
    vn0 = cf[k, C_VN0]
    e = cf[k, C_E] if -vn0 > v_rest else 0.0
    target = max(-e * vn0, 0.0)
    jn = (target - vn) / wn
    acc = cf[k, C_JN]
    floor = -lam / h  # the position pass's impulse may be undone, never turned into a pull
    new = max(acc + jn, floor)
    jn = new - acc
    cf[k, C_JN] = new
    if jn != 0.0:
        p = scale(n, jn)
        _vel_impulse(v, w, inv_m, scratch, a, ra, p)
        _vel_impulse(v, w, inv_m, scratch, b, rb, scale(p, -1.0))
    return jn


@njit(**LEAF)
def _trees_factor(x, q, inv_m, inv_i, jf, nodes, tree_start, tl, tw, mscale, scaled):
    """Factor the trees ``tl`` into ``tw`` (with ``scaled``: the masses scaled by ``mscale``)."""
    for t in range(tl.shape[0]):
        jointtree.factor(x, q, inv_m, inv_i, jf, nodes, tree_start[tl[t]], tree_start[tl[t] + 1], tw, mscale, scaled)


@njit(**LEAF)
def _flag_grounded(x, q, ci, cf, nc, mscale, value):
    """``mscale[body] = value`` for every body pushed by a contact with static geometry in this
    substep (resting or landing on the ground)."""
    for k in range(nc):
        if ci[k, 1] < 0 and cf[k, C_LN] > 0.0:
            mscale[ci[k, 0]] = value


@njit(**LEAF)
def _trees_positions(x, q, ji, jf, nodes, tree_start, tl, tw):
    for t in range(tl.shape[0]):
        jointtree.solve_positions(x, q, ji, jf, nodes, tree_start[tl[t]], tree_start[tl[t] + 1], tw)


@njit(**LEAF)
def _trees_velocities(x, q, v, w, inv_m, ji, jf, nodes, tree_start, tl, tw):
    for t in range(tl.shape[0]):
        jointtree.solve_velocities(x, q, v, w, inv_m, ji, jf, nodes, tree_start[tl[t]], tree_start[tl[t] + 1], tw)


@njit(**_J)
def step_island(x, q, v, w, inv_m, inv_i, shape, dims, bound, mat, force, torque,
                planes, plane_mat, spheres, sphere_mat, boxes, box_mat, pairs, npairs,
                ji, jf, gravity, dt, substeps, iterations, vel_iterations, lin_damp, ang_damp, margin,
                depenetration_speed, contact_passes, ci, cf, scratch, jl, stats,
                jdirect, nodes, tree_start, tw, mscale, ground_scale, bl, jlist, tl, local):
    """Advance the bodies ``bl`` of one island by ``dt``: its candidate ``pairs``, joints ``jlist``
    and joint trees ``tl``, its own part of the contact buffers ``ci, cf``. ``stats`` gets (max
    contacts in a substep, contacts wanted)."""
    h = dt / substeps
    g = math.sqrt(gravity[0] ** 2 + gravity[1] ** 2 + gravity[2] ** 2)
    v_rest = 2.0 * g * h
    brhs = np.empty(MAX_BLOCK)
    blo = np.empty(MAX_BLOCK)
    bp = np.empty(MAX_BLOCK)
    buf = np.empty((MAX_PAIR_CONTACTS, 9))
    poly = np.empty((16, 3))
    tmp = np.empty((16, 3))
    pts = np.empty((16, 7))
    max_push = depenetration_speed * h + 2.0 * g * h * h
    nn = tl.shape[0]
    for s in range(substeps):
        _predict(x, q, v, w, inv_m, inv_i, force, torque, gravity, h, lin_damp, ang_damp, scratch, bl)
        want = _contacts(x, q, v, w, inv_m, shape, dims, bound, mat, planes, plane_mat, spheres, sphere_mat,
                         boxes, box_mat, pairs, npairs, margin, max_push, h, ci, cf, scratch, buf, poly, tmp, pts, bl)
        nc = min(want, ci.shape[0])
        if want > stats[1]:
            stats[1] = want
        if nc > stats[0]:
            stats[0] = nc
        for jj in range(jlist.shape[0]):
            for c in range(4):
                jl[jlist[jj], c] = 0.0
        if nn:
            # one factorisation for the iterations' joint passes, at the predicted poses (reusing
            # the previous substep's velocity-pass factorisation instead saves one but let limbs
            # twice as deep into the ground at 1/120 s substeps: measured, not used)
            _trees_factor(x, q, inv_m, inv_i, jf, nodes, tree_start, tl, tw, mscale, False)
        for it in range(iterations):
            _solve_joints(x, q, inv_m, inv_i, ji, jf, jl, h, jdirect, jlist)
            if nn:
                _trees_positions(x, q, ji, jf, nodes, tree_start, tl, tw)
            _solve_contacts(x, q, inv_m, inv_i, ci, cf, nc, scratch, h)
        # extra sweeps over the contacts alone: corners of one box fixed in turn push each
        # other back in; a few more passes let them agree
        for it in range(contact_passes):
            _solve_contacts(x, q, inv_m, inv_i, ci, cf, nc, scratch, h)
        if nn:
            # the joints have the last word; the residual is closed mostly by the bodies free to
            # move: those resting on static geometry count ``ground_scale`` times heavier here
            _flag_grounded(x, q, ci, cf, nc, mscale, ground_scale)
            _trees_factor(x, q, inv_m, inv_i, jf, nodes, tree_start, tl, tw, mscale, True)
            _flag_grounded(x, q, ci, cf, nc, mscale, 1.0)
            _trees_positions(x, q, ji, jf, nodes, tree_start, tl, tw)
        _update_velocities(x, q, v, w, inv_m, scratch, h, bl)
        if vel_iterations > 0:
            _prepare_velocities(x, q, inv_m, inv_i, ci, cf, nc, scratch, bl)
            start, lst = _static_blocks(ci, cf, nc, bl, local)
            bk = np.empty((max(lst.shape[0], 1), 6 + MAX_BLOCK))
            if nn:  # the velocity projection uses the physical masses, at the final poses
                _trees_factor(x, q, inv_m, inv_i, jf, nodes, tree_start, tl, tw, mscale, False)
        for it in range(vel_iterations):
            # stop early once a pass changes no contact velocity by more than 0.01 mm/s
            ch = _solve_blocks(v, w, inv_m, cf, scratch, bk, it == 0, start, lst, h, v_rest, brhs, blo, bp, bl)
            ch = max(ch, _solve_velocities(v, w, inv_m, ci, cf, nc, scratch, h, v_rest))
            if nn:
                # the joints' velocity constraints, last: contacts' impulses must not open them
                _trees_velocities(x, q, v, w, inv_m, ji, jf, nodes, tree_start, tl, tw)
            if ch < 1e-5:
                break
    return 0


@njit(**_J)
def _island(st, isl, s):
    """Step island ``s``. ``st``: the step's arrays and settings, ``isl``: the islands (both packed
    by :func:`run`)."""
    (x, q, v, w, inv_m, inv_i, shape, dims, bound, mat, force, torque, planes, plane_mat, spheres, sphere_mat,
     boxes, box_mat, ji, jf, gravity, dt, substeps, iterations, vel_iterations, lin_damp, ang_damp, margin,
     depenetration_speed, contact_passes, ci, cf, scratch, jl, isl_stats, jdirect, nodes, tree_start, tw,
     mscale, ground_scale, local) = st
    bstart, bodies, pstart, ipairs, jstart, joints, tstart, trees, cstart, order = isl
    bl = bodies[bstart[s]:bstart[s + 1]]
    for ii in range(bl.shape[0]):
        local[bl[ii]] = ii
    pr = ipairs[pstart[s]:pstart[s + 1]]
    step_island(x, q, v, w, inv_m, inv_i, shape, dims, bound, mat, force, torque,
                planes, plane_mat, spheres, sphere_mat, boxes, box_mat, pr, pr.shape[0],
                ji, jf, gravity, dt, substeps, iterations, vel_iterations, lin_damp, ang_damp, margin,
                depenetration_speed, contact_passes, ci[cstart[s]:cstart[s + 1]], cf[cstart[s]:cstart[s + 1]],
                scratch, jl, isl_stats[s], jdirect, nodes, tree_start, tw, mscale, ground_scale,
                bl, joints[jstart[s]:jstart[s + 1]], trees[tstart[s]:tstart[s + 1]], local)


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _step_islands(st, isl, n_workers):
    """Every island (largest first, ``isl[9]``), on ``n_workers`` threads that take
    the next island from a shared counter as they finish one: no thread waits for a fixed share
    while the other is slow or descheduled (the order of the islands cannot change the result)."""
    order = isl[9]
    m = order.shape[0]
    counter = np.zeros(1, np.int64)
    for wk in prange(n_workers):
        while True:
            t = fetch_add(counter, 0, 1)
            if t >= m:
                break
            _island(st, isl, order[t])
    return 0


@njit(**_J)
def _step_islands_serial(st, isl):
    """Every island, one after another (no thread pool)."""
    order = isl[9]
    for t in range(order.shape[0]):
        _island(st, isl, order[t])
    return 0


@njit(**_J)
def run(nsteps, x, q, v, w, inv_m, inv_i, shape, dims, bound, mat, force, torque, group, self_collision, excluded,
        planes, plane_mat, spheres, sphere_mat, boxes, box_mat, pairs, radius,
        ji, jf, gravity, dt, substeps, iterations, vel_iterations, lin_damp, ang_damp, margin,
        depenetration_speed, contact_passes, ci, cf, scratch, jl, stats,
        jdirect, nodes, tree_start, tw, mscale, ground_scale, local, n_workers):
    """``nsteps`` steps, each with its own broad phase and islands (solved on ``n_workers``
    threads). Returns the steps done: fewer when the pair or contact buffers must grow first
    (``stats[2]`` = pairs wanted, ``stats[3]`` = contacts bound); the caller grows them and calls
    again for the rest."""
    n = x.shape[0]
    g = math.sqrt(gravity[0] ** 2 + gravity[1] ** 2 + gravity[2] ** 2)
    per_body = 8 * planes.shape[0] + 4 * spheres.shape[0] + 8 * boxes.shape[0]
    for it in range(nsteps):
        for i in range(n):
            sp = math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
            wsp = math.sqrt(w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2)
            radius[i] = bound[i] * (1.0 + wsp * dt) + sp * dt + 0.5 * g * dt * dt + 2.0 * margin
        npairs = sweep_pairs(x, radius, inv_m, group, self_collision, excluded, pairs)
        need = per_body * n + MAX_PAIR_CONTACTS * npairs
        if npairs > pairs.shape[0] or need > ci.shape[0]:
            stats[2] = npairs
            stats[3] = need
            return it
        bstart, bodies, pstart, ipairs, jstart, joints, tstart, trees, cstart, order = build_islands(
            inv_m, ji, pairs, npairs, nodes, tree_start, per_body, MAX_PAIR_CONTACTS)
        m = bstart.shape[0] - 1
        isl_stats = np.zeros((m, 2), np.int64)
        st = (x, q, v, w, inv_m, inv_i, shape, dims, bound, mat, force, torque, planes, plane_mat, spheres, sphere_mat,
              boxes, box_mat, ji, jf, gravity, dt, substeps, iterations, vel_iterations, lin_damp, ang_damp, margin,
              depenetration_speed, contact_passes, ci, cf, scratch, jl, isl_stats, jdirect, nodes, tree_start, tw,
              mscale, ground_scale, local)
        isl = (bstart, bodies, pstart, ipairs, jstart, joints, tstart, trees, cstart, order)
        if n_workers > 1 and m > 1:
            _step_islands(st, isl, n_workers)
        else:
            _step_islands_serial(st, isl)
        tot = 0
        for s in range(m):
            tot += isl_stats[s, 0]
            if isl_stats[s, 1] > cstart[s + 1] - cstart[s]:
                stats[1] = max(stats[1], isl_stats[s, 1])
        stats[0] = max(stats[0], tot)
        stats[4] = npairs
    return nsteps
