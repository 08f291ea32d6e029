"""Direct solve of the ball joints along each doll's tree (Baraff 1996, "Linear-time dynamics using
Lagrange multipliers"), at the position level (XPBD corrections) and the velocity level.

The rigid ball joints of a world form a forest: bodies and joints are the nodes, each joint is
linked to its two bodies. For one tree the system of all its point constraints at once,

    [ M   Gᵀ ] [ δz ]   [  0 ]
    [ G   0  ] [ λ  ] = [ -C ],      G_b = [I  -[r_b]×],  G_a = -[I  -[r_a]×],

(``δz = (δx, δθ)`` per body, ``C = p_b - p_a`` per joint, ``M`` the world mass and inertia) is
sparse with the tree's own pattern; eliminating children before parents creates no fill-in, so
the exact solution costs O(bodies) small 3×3 / 6×6 blocks: one Newton step of the projection of
the whole chain, where Gauss-Seidel moves one joint at a time and converges slowly along it. The
same factorisation projects velocities (``C`` replaced by the relative anchor velocity ``G v``).

Joints outside the forest -- compliant ones, a second one closing a loop, a second world anchor
in one tree -- stay in the Gauss-Seidel pass of :mod:`.xpbd`; so do every joint's angular parts
(limits and drives). A static body (inverse mass 0) counts as the world.

``nodes (Nn, 4) int32`` rows are ``kind`` (0 body, 1 joint), ``index``, ``parent`` (row, -1 for a
root) and ``side`` (which end of the joint in the node-parent link the body is: 0 = ``a``, 1 = ``b``),
stored tree after tree, children before parents; ``tree_start (T+1,)`` delimits the trees.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ._vec import LEAF, qadd_rotvec, qrot

_J = dict(cache=True, nogil=True, error_model="numpy")

BODY, JOINT = 0, 1
# workspace columns per node: D (then D⁻¹), L = D⁻¹ H(node, parent), the solve vector
W_D, W_L, W_X = 0, 36, 54
W_COLS = 60

__all__ = ["build_forest", "factor", "solve_positions", "solve_velocities", "W_COLS"]


def build_forest(joint_bodies: NDArray[np.int32], direct_ok: NDArray[np.bool_], inv_mass: NDArray[np.float64]
                 ) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.int8]]:
    """The joint forest: ``(nodes, tree_start, direct)`` where ``direct (J,)`` marks the joints it
    solves (the others stay in Gauss-Seidel). ``direct_ok`` marks the candidates (rigid ball joints)."""
    nj = len(joint_bodies)
    nb = len(inv_mass)
    direct = np.zeros(nj, np.int8)
    adj: list[list[int]] = [[] for _ in range(nb)]
    world_joints: list[int] = []
    for j in range(nj):
        if not direct_ok[j]:
            continue
        a, b = int(joint_bodies[j, 0]), int(joint_bodies[j, 1])
        da = a >= 0 and inv_mass[a] > 0
        db = b >= 0 and inv_mass[b] > 0
        if da and db:
            adj[a].append(j)
            adj[b].append(j)
        elif da or db:
            world_joints.append(j)
            adj[a if da else b].append(j)
    seen_body = np.zeros(nb, bool)
    used = np.zeros(nj, bool)
    rows: list[tuple[int, int, int, int]] = []
    starts = [0]

    def other(j: int, body: int) -> tuple[int, int]:
        a, b = int(joint_bodies[j, 0]), int(joint_bodies[j, 1])
        return (b, 1) if body == a else (a, 0)  # the far body and its side

    def grow(order: list[tuple[int, int, int, int]], first: int) -> None:
        # breadth first from order[first:]: parents before children; reversed at the end
        k = first
        while k < len(order):
            kind, idx, _, _ = order[k]
            if kind == BODY:
                for j in adj[idx]:
                    if used[j]:
                        continue
                    far, _ = other(j, idx)
                    a = int(joint_bodies[j, 0])
                    side_here = 0 if idx == a else 1
                    dyn_far = far >= 0 and inv_mass[far] > 0
                    if dyn_far and seen_body[far]:
                        continue  # closes a loop: Gauss-Seidel
                    if not dyn_far:
                        continue  # a second world anchor in this tree: Gauss-Seidel
                    used[j] = True
                    seen_body[far] = True
                    order.append((JOINT, j, k, side_here))
            else:
                far, side = other(idx, order[order[k][2]][1])
                order.append((BODY, far, k, side))
            k += 1

    def emit(order: list[tuple[int, int, int, int]]) -> None:
        n = len(order)
        base = len(rows)
        for kind, idx, parent, side in reversed(order):
            rows.append((kind, idx, -1 if parent < 0 else base + n - 1 - parent, side))
        starts.append(len(rows))

    for j in world_joints:  # trees hanging from the world: the anchor joint is the root
        a, b = int(joint_bodies[j, 0]), int(joint_bodies[j, 1])
        body = a if (a >= 0 and inv_mass[a] > 0) else b
        if seen_body[body]:
            continue
        used[j] = True
        seen_body[body] = True
        order = [(JOINT, j, -1, 0), (BODY, body, 0, 0 if body == a else 1)]
        grow(order, 1)
        emit(order)
    for body in range(nb):
        if seen_body[body] or not adj[body]:
            continue
        seen_body[body] = True
        order = [(BODY, body, -1, 0)]
        grow(order, 0)
        if len(order) > 1:
            emit(order)
    for kind, idx, _, _ in rows:
        if kind == JOINT:
            direct[idx] = 1
    nodes = np.array(rows, np.int32).reshape(-1, 4)
    return nodes, np.array(starts, np.int64), direct


@njit(**LEAF)
def _lever(x, q, jf, j, body, side):
    o = 3 * side  # J_LA = 0, J_LB = 3
    return qrot((q[body, 0], q[body, 1], q[body, 2], q[body, 3]), (jf[j, o], jf[j, o + 1], jf[j, o + 2]))


@njit(**LEAF)
def _g_block(x, q, jf, j, body, side, g):
    """``g (3, 6)`` = the joint's Jacobian for that body: ± [I  -[r]×]."""
    r = _lever(x, q, jf, j, body, side)
    s = 1.0 if side == 1 else -1.0
    for a in range(3):
        for c in range(6):
            g[a, c] = 0.0
        g[a, a] = s
    g[0, 4] = s * r[2]
    g[0, 5] = -s * r[1]
    g[1, 3] = -s * r[2]
    g[1, 5] = s * r[0]
    g[2, 3] = s * r[1]
    g[2, 4] = -s * r[0]


@njit(**LEAF)
def _cholesky6(tw, k):
    """Cholesky factor (lower, in place) of the SPD 6×6 block at ``tw[k, W_D:]``; the diagonal
    keeps the factor's reciprocals (the solves multiply instead of dividing)."""
    for c in range(6):
        s = tw[k, W_D + c * 6 + c]
        for t in range(c):
            s -= tw[k, W_D + c * 6 + t] ** 2
        inv = 1.0 / np.sqrt(s)
        tw[k, W_D + c * 6 + c] = inv
        for r in range(c + 1, 6):
            s = tw[k, W_D + r * 6 + c]
            for t in range(c):
                s -= tw[k, W_D + r * 6 + t] * tw[k, W_D + c * 6 + t]
            tw[k, W_D + r * 6 + c] = s * inv


@njit(**LEAF)
def _chol_solve6(tw, k, y0, y1, y2, y3, y4, y5):
    """``D⁻¹ y`` with the Cholesky factor of node ``k`` (a 6-tuple)."""
    o = W_D
    z0 = y0 * tw[k, o + 0]
    z1 = (y1 - tw[k, o + 6] * z0) * tw[k, o + 7]
    z2 = (y2 - tw[k, o + 12] * z0 - tw[k, o + 13] * z1) * tw[k, o + 14]
    z3 = (y3 - tw[k, o + 18] * z0 - tw[k, o + 19] * z1 - tw[k, o + 20] * z2) * tw[k, o + 21]
    z4 = (y4 - tw[k, o + 24] * z0 - tw[k, o + 25] * z1 - tw[k, o + 26] * z2 - tw[k, o + 27] * z3) * tw[k, o + 28]
    z5 = (y5 - tw[k, o + 30] * z0 - tw[k, o + 31] * z1 - tw[k, o + 32] * z2 - tw[k, o + 33] * z3
          - tw[k, o + 34] * z4) * tw[k, o + 35]
    z5 = z5 * tw[k, o + 35]
    z4 = (z4 - tw[k, o + 34] * z5) * tw[k, o + 28]
    z3 = (z3 - tw[k, o + 27] * z4 - tw[k, o + 33] * z5) * tw[k, o + 21]
    z2 = (z2 - tw[k, o + 20] * z3 - tw[k, o + 26] * z4 - tw[k, o + 32] * z5) * tw[k, o + 14]
    z1 = (z1 - tw[k, o + 13] * z2 - tw[k, o + 19] * z3 - tw[k, o + 25] * z4 - tw[k, o + 31] * z5) * tw[k, o + 7]
    z0 = (z0 - tw[k, o + 6] * z1 - tw[k, o + 12] * z2 - tw[k, o + 18] * z3 - tw[k, o + 24] * z4 - tw[k, o + 30] * z5) * tw[k, o + 0]
    return z0, z1, z2, z3, z4, z5


@njit(**LEAF)
def _invert3(tw, k):
    """Invert the symmetric 3×3 block at ``tw[k, W_D:]`` in place (adjugate)."""
    a, b, c = tw[k, W_D + 0], tw[k, W_D + 1], tw[k, W_D + 2]
    d, e, f = tw[k, W_D + 4], tw[k, W_D + 5], tw[k, W_D + 8]
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    inv = 1.0 / (a * c00 + b * c01 + c * c02)
    c11 = a * f - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    tw[k, W_D + 0] = c00 * inv
    tw[k, W_D + 1] = tw[k, W_D + 3] = c01 * inv
    tw[k, W_D + 2] = tw[k, W_D + 6] = c02 * inv
    tw[k, W_D + 4] = c11 * inv
    tw[k, W_D + 5] = tw[k, W_D + 7] = c12 * inv
    tw[k, W_D + 8] = c22 * inv


@njit(**LEAF)
def factor(x, q, inv_m, inv_i, jf, nodes, lo, hi, tw, mscale, scaled):
    """Factor the trees in node rows ``[lo, hi)`` at the current poses (into ``tw``).

    With ``scaled``, ``mscale (N,)`` multiplies each body's mass and inertia (else: the physical ones).
    Body nodes keep the Cholesky factor of their 6×6 block, joint nodes the inverse of their 3×3
    block; ``L = D⁻¹ H(node, parent)`` uses the structure ``G = s [I  R]``, ``R = -[r]×``."""
    for k in range(lo, hi):
        if nodes[k, 0] == BODY:
            i = nodes[k, 1]
            for c in range(36):
                tw[k, W_D + c] = 0.0
            ms = mscale[i] if scaled else 1.0
            mm = ms / inv_m[i]
            tw[k, W_D + 0] = mm
            tw[k, W_D + 7] = mm
            tw[k, W_D + 14] = mm
            qi = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
            # I_w = R diag(I) Rᵀ from the body axes R e_c (zero where the inverse inertia is)
            c0 = qrot(qi, (1.0, 0.0, 0.0))
            c1 = qrot(qi, (0.0, 1.0, 0.0))
            c2 = qrot(qi, (0.0, 0.0, 1.0))
            i0 = ms / inv_i[i, 0] if inv_i[i, 0] > 0.0 else 0.0
            i1 = ms / inv_i[i, 1] if inv_i[i, 1] > 0.0 else 0.0
            i2 = ms / inv_i[i, 2] if inv_i[i, 2] > 0.0 else 0.0
            for r in range(3):
                for c in range(r, 3):
                    e = c0[r] * i0 * c0[c] + c1[r] * i1 * c1[c] + c2[r] * i2 * c2[c]
                    tw[k, W_D + (3 + r) * 6 + 3 + c] = e
                    tw[k, W_D + (3 + c) * 6 + 3 + r] = e
        else:
            for c in range(9):
                tw[k, W_D + c] = 0.0
    for k in range(lo, hi):
        p = nodes[k, 2]
        if nodes[k, 0] == BODY:
            _cholesky6(tw, k)
            if p < 0:
                continue
            j = nodes[p, 1]
            side = nodes[k, 3]
            r = _lever(x, q, jf, j, nodes[k, 1], side)
            sg = 1.0 if side == 1 else -1.0
            # column c of Gᵀ = s (e_c; -R e_c) with -R e_c = r × e_c; L (6×3) = D⁻¹ Gᵀ
            for c in range(3):
                e0 = sg if c == 0 else 0.0
                e1 = sg if c == 1 else 0.0
                e2 = sg if c == 2 else 0.0
                y = _chol_solve6(tw, k, e0, e1, e2, r[1] * e2 - r[2] * e1, r[2] * e0 - r[0] * e2, r[0] * e1 - r[1] * e0)
                for t in range(6):
                    tw[k, W_L + t * 3 + c] = y[t]
            # D_p -= G L = s (L_top + R L_bot),  R v = -r × v = v × r
            for c in range(3):
                l0, l1, l2 = tw[k, W_L + 0 * 3 + c], tw[k, W_L + 1 * 3 + c], tw[k, W_L + 2 * 3 + c]
                b0, b1, b2 = tw[k, W_L + 3 * 3 + c], tw[k, W_L + 4 * 3 + c], tw[k, W_L + 5 * 3 + c]
                g0 = l0 + (b1 * r[2] - b2 * r[1])
                g1 = l1 + (b2 * r[0] - b0 * r[2])
                g2 = l2 + (b0 * r[1] - b1 * r[0])
                tw[p, W_D + 0 * 3 + c] -= sg * g0
                tw[p, W_D + 1 * 3 + c] -= sg * g1
                tw[p, W_D + 2 * 3 + c] -= sg * g2
        else:
            _invert3(tw, k)
            if p < 0:
                continue
            side = nodes[k, 3]
            r = _lever(x, q, jf, nodes[k, 1], nodes[p, 1], side)
            sg = 1.0 if side == 1 else -1.0
            # L (3×6) = s [Dinv, Dinv R]; with R = -[r]×, row t of Dinv R is r × (row t of Dinv)
            for t in range(3):
                d0, d1, d2 = tw[k, W_D + t * 3 + 0], tw[k, W_D + t * 3 + 1], tw[k, W_D + t * 3 + 2]
                # R = [[0, r2, -r1], [-r2, 0, r0], [r1, -r0, 0]]
                e0 = -d1 * r[2] + d2 * r[1]
                e1 = d0 * r[2] - d2 * r[0]
                e2 = -d0 * r[1] + d1 * r[0]
                tw[k, W_L + t * 6 + 0] = sg * d0
                tw[k, W_L + t * 6 + 1] = sg * d1
                tw[k, W_L + t * 6 + 2] = sg * d2
                tw[k, W_L + t * 6 + 3] = sg * e0
                tw[k, W_L + t * 6 + 4] = sg * e1
                tw[k, W_L + t * 6 + 5] = sg * e2
            # D_p -= Gᵀ L = [I; Rᵀ] s L:  top rows = s L, bottom rows = Rᵀ (s L),  Rᵀ = [r]x
            for c in range(6):
                u0 = sg * tw[k, W_L + 0 * 6 + c]
                u1 = sg * tw[k, W_L + 1 * 6 + c]
                u2 = sg * tw[k, W_L + 2 * 6 + c]
                tw[p, W_D + 0 * 6 + c] -= u0
                tw[p, W_D + 1 * 6 + c] -= u1
                tw[p, W_D + 2 * 6 + c] -= u2
                # [r]x u = r × u
                tw[p, W_D + 3 * 6 + c] -= r[1] * u2 - r[2] * u1
                tw[p, W_D + 4 * 6 + c] -= r[2] * u0 - r[0] * u2
                tw[p, W_D + 5 * 6 + c] -= r[0] * u1 - r[1] * u0


@njit(**LEAF)
def _solve(nodes, lo, hi, tw):
    """Solve with the factored trees; the right-hand side is in ``tw[:, W_X:]`` (solution there)."""
    for k in range(lo, hi):  # children to parents
        p = nodes[k, 2]
        if p < 0:
            continue
        if nodes[k, 0] == BODY:  # L (6×3)
            for c in range(3):
                s = 0.0
                for r in range(6):
                    s += tw[k, W_L + r * 3 + c] * tw[k, W_X + r]
                tw[p, W_X + c] -= s
        else:  # L (3×6)
            for c in range(6):
                tw[p, W_X + c] -= (tw[k, W_L + c] * tw[k, W_X] + tw[k, W_L + 6 + c] * tw[k, W_X + 1]
                                   + tw[k, W_L + 12 + c] * tw[k, W_X + 2])
    for k in range(lo, hi):
        o = W_D
        if nodes[k, 0] == JOINT:
            y0 = tw[k, W_X + 0]
            y1 = tw[k, W_X + 1]
            y2 = tw[k, W_X + 2]
            tw[k, W_X + 0] = tw[k, o] * y0 + tw[k, o + 1] * y1 + tw[k, o + 2] * y2
            tw[k, W_X + 1] = tw[k, o + 3] * y0 + tw[k, o + 4] * y1 + tw[k, o + 5] * y2
            tw[k, W_X + 2] = tw[k, o + 6] * y0 + tw[k, o + 7] * y1 + tw[k, o + 8] * y2
        else:
            z = _chol_solve6(tw, k, tw[k, W_X], tw[k, W_X + 1], tw[k, W_X + 2], tw[k, W_X + 3], tw[k, W_X + 4], tw[k, W_X + 5])
            for r in range(6):
                tw[k, W_X + r] = z[r]
    for k in range(hi - 1, lo - 1, -1):  # parents to children
        p = nodes[k, 2]
        if p < 0:
            continue
        if nodes[k, 0] == BODY:
            x0 = tw[p, W_X]
            x1 = tw[p, W_X + 1]
            x2 = tw[p, W_X + 2]
            for r in range(6):
                tw[k, W_X + r] -= tw[k, W_L + r * 3] * x0 + tw[k, W_L + r * 3 + 1] * x1 + tw[k, W_L + r * 3 + 2] * x2
        else:
            for r in range(3):
                s = 0.0
                for c in range(6):
                    s += tw[k, W_L + r * 6 + c] * tw[p, W_X + c]
                tw[k, W_X + r] -= s


@njit(**LEAF)
def _anchor(x, q, jf, j, body, side):
    o = 3 * side
    if body < 0:
        return (jf[j, o], jf[j, o + 1], jf[j, o + 2])
    r = _lever(x, q, jf, j, body, side)
    return (x[body, 0] + r[0], x[body, 1] + r[1], x[body, 2] + r[2])


@njit(**LEAF)
def _rhs(tw, k, pa, pb):
    """Row ``k``'s right-hand side ``-(pb - pa)`` (the rest of the row zero); returns ``|pb - pa|²``."""
    for c in range(3, 6):
        tw[k, W_X + c] = 0.0
    c0 = pb[0] - pa[0]
    c1 = pb[1] - pa[1]
    c2 = pb[2] - pa[2]
    tw[k, W_X + 0] = -c0
    tw[k, W_X + 1] = -c1
    tw[k, W_X + 2] = -c2
    return c0 * c0 + c1 * c1 + c2 * c2


@njit(**LEAF)
def solve_positions(x, q, ji, jf, nodes, lo, hi, tw):
    """One direct position correction of every joint of the trees in rows ``[lo, hi)`` (factored
    at these poses or nearly): a Newton step of the whole chain. Returns the largest gap before it (m)."""
    worst = 0.0
    for k in range(lo, hi):
        j = nodes[k, 1]
        if nodes[k, 0] == BODY:
            _rhs(tw, k, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        else:
            worst = max(worst, _rhs(tw, k, _anchor(x, q, jf, j, ji[j, 0], 0), _anchor(x, q, jf, j, ji[j, 1], 1)))
    _solve(nodes, lo, hi, tw)
    for k in range(lo, hi):
        if nodes[k, 0] == BODY:
            i = nodes[k, 1]
            x[i, 0] += tw[k, W_X + 0]
            x[i, 1] += tw[k, W_X + 1]
            x[i, 2] += tw[k, W_X + 2]
            qn = qadd_rotvec((q[i, 0], q[i, 1], q[i, 2], q[i, 3]), (tw[k, W_X + 3], tw[k, W_X + 4], tw[k, W_X + 5]))
            q[i, 0] = qn[0]
            q[i, 1] = qn[1]
            q[i, 2] = qn[2]
            q[i, 3] = qn[3]
    return np.sqrt(worst)


@njit(**LEAF)
def _point_velocity(x, q, v, w, jf, j, body, side):
    if body < 0:
        return (0.0, 0.0, 0.0)
    r = _lever(x, q, jf, j, body, side)
    return (v[body, 0] + w[body, 1] * r[2] - w[body, 2] * r[1],
            v[body, 1] + w[body, 2] * r[0] - w[body, 0] * r[2],
            v[body, 2] + w[body, 0] * r[1] - w[body, 1] * r[0])


@njit(**LEAF)
def solve_velocities(x, q, v, w, inv_m, ji, jf, nodes, lo, hi, tw):
    """Project the velocities so no joint of the trees in ``[lo, hi)`` opens (factored at these
    poses): the least kinetic-energy change that zeroes every relative anchor velocity. Returns
    the largest relative anchor speed before it (m/s)."""
    worst = 0.0
    for k in range(lo, hi):
        for c in range(6):
            tw[k, W_X + c] = 0.0
        if nodes[k, 0] == JOINT:
            j = nodes[k, 1]
            a = ji[j, 0]
            b = ji[j, 1]
            va = _point_velocity(x, q, v, w, jf, j, a, 0) if a >= 0 and inv_m[a] > 0.0 else (0.0, 0.0, 0.0)
            vb = _point_velocity(x, q, v, w, jf, j, b, 1) if b >= 0 and inv_m[b] > 0.0 else (0.0, 0.0, 0.0)
            worst = max(worst, _rhs(tw, k, va, vb))
    _solve(nodes, lo, hi, tw)
    for k in range(lo, hi):
        if nodes[k, 0] == BODY:
            i = nodes[k, 1]
            for c in range(3):
                v[i, c] += tw[k, W_X + c]
                w[i, c] += tw[k, W_X + 3 + c]
    return np.sqrt(worst)
