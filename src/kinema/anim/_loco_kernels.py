"""numba kernel of :class:`~kinema.anim.locomotion.CompiledLocomotion`: blend space + root motion + foot IK.

One call poses every character (``prange`` over characters, so both cores work): per clip with a
weight, the marker-warped phase, key search and interpolation of scale/rotation/translation keys,
root motion removed from the root track; normalised blending exactly as
:func:`~kinema.anim.blending.blend_normalized`; local-to-model; then the feet placed on a height
field as :func:`~kinema.anim.ik.place_feet` does (pelvis drop, two-bone IK per leg). The NumPy
path (``BlendSpace.pose`` + ``place_feet``) is the reference the tests compare it with.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._kernels import _compose, _search
from ._kernels import _matmul4 as _mul

_LERP = 0.001  # D3DX slerp falls back to lerp below this 1 - |cos|


@njit(cache=True, inline="always")
def _keys(shared, sk1, sk2, ss, times, off, n, t):
    """The clip's shared key search (offsets relative to a track's first key) or the track's own
    (the crowd kernels' key search: the last key at or before ``t``, clamped)."""
    if shared:
        return off + sk1, off + sk2, ss
    return _search(times, off, off + n, t)


@njit(cache=True, inline="always")
def _slerp(a, b, s, normalize, out):
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    sign = 1.0
    if d < 0.0:
        sign, d = -1.0, -d
    if 1.0 - d <= _LERP:
        w1, w2 = 1.0 - s, s
    else:
        th = np.arccos(min(d, 1.0))
        st = np.sin(th)
        w1, w2 = np.sin((1.0 - s) * th) / st, np.sin(s * th) / st
    w2 *= sign
    for i in range(4):
        out[i] = w1 * a[i] + w2 * b[i]
    if normalize:
        n = np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
        if n > 0.0:
            for i in range(4):
                out[i] /= n


@njit(cache=True, inline="always")
def _inv_affine(m, out):
    a, b, c = m[0, 0], m[0, 1], m[0, 2]
    d, e, f = m[1, 0], m[1, 1], m[1, 2]
    g, h, i = m[2, 0], m[2, 1], m[2, 2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    inv = 1.0 / det
    out[0, 0], out[0, 1], out[0, 2] = (e * i - f * h) * inv, (c * h - b * i) * inv, (b * f - c * e) * inv
    out[1, 0], out[1, 1], out[1, 2] = (f * g - d * i) * inv, (a * i - c * g) * inv, (c * d - a * f) * inv
    out[2, 0], out[2, 1], out[2, 2] = (d * h - e * g) * inv, (b * g - a * h) * inv, (a * e - b * d) * inv
    for k in range(3):
        out[3, k] = -(m[3, 0] * out[0, k] + m[3, 1] * out[1, k] + m[3, 2] * out[2, k])
        out[k, 3] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _models(local, parents, model, start):
    tmp = np.empty((4, 4))
    for j in range(start, len(parents)):
        p = parents[j]
        if p < 0:
            model[j] = local[j]
        else:
            _mul(local[j], model[p], tmp)
            model[j] = tmp


@njit(cache=True, inline="always")
def _unit3(v):
    n = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n > 1e-300:
        return v / n
    return v


@njit(cache=True, inline="always")
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True, inline="always")
def _perp(v):
    a = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return _unit3(_cross(v, a))


@njit(cache=True)
def _axis_angle(k, th, R):
    c, s = np.cos(th), np.sin(th)
    kx, ky, kz = k[0], k[1], k[2]
    # transpose of Rodrigues' column matrix: v @ R rotates v
    R[0, 0], R[0, 1], R[0, 2] = c + (1 - c) * kx * kx, s * kz + (1 - c) * kx * ky, -s * ky + (1 - c) * kx * kz
    R[1, 0], R[1, 1], R[1, 2] = -s * kz + (1 - c) * ky * kx, c + (1 - c) * ky * ky, s * kx + (1 - c) * ky * kz
    R[2, 0], R[2, 1], R[2, 2] = s * ky + (1 - c) * kz * kx, -s * kx + (1 - c) * kz * ky, c + (1 - c) * kz * kz


@njit(cache=True)
def _between(a, b, R):
    a = _unit3(a)
    b = _unit3(b)
    ax = _cross(a, b)
    s = np.sqrt(ax[0] ** 2 + ax[1] ** 2 + ax[2] ** 2)
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    ang = np.arctan2(s, c)
    if s > 1e-12:
        ax = ax / s
    else:
        ax = _perp(a)
    _axis_angle(ax, ang, R)


@njit(cache=True)
def _frame(x, n, F):
    ex = _unit3(x)
    d = n[0] * ex[0] + n[1] * ex[1] + n[2] * ex[2]
    nz = n - d * ex
    if np.sqrt(nz[0] ** 2 + nz[1] ** 2 + nz[2] ** 2) > 1e-12:
        ez = _unit3(nz)
    else:
        ez = _perp(ex)
    ey = _cross(ez, ex)
    F[0], F[1], F[2] = ex, ey, ez


@njit(cache=True)
def _rotate_joint(local, model, parents, sub_end, j, R):
    m = model[j].copy()
    r = m[:3, :3].copy()
    for a in range(3):
        for b in range(3):
            m[a, b] = r[a, 0] * R[0, b] + r[a, 1] * R[1, b] + r[a, 2] * R[2, b]
    p = parents[j]
    if p >= 0:
        inv = np.empty((4, 4))
        _inv_affine(model[p], inv)
        tmp = np.empty((4, 4))
        _mul(m, inv, tmp)
        local[j] = tmp
    else:
        local[j] = m
    model[j] = m
    tmp = np.empty((4, 4))
    for c in range(j + 1, sub_end[j]):
        _mul(local[c], model[parents[c]], tmp)
        model[c] = tmp


@njit(cache=True)
def _two_bone(local, model, parents, sub_end, r, mj, e, target, pole, soft):
    a = model[r, 3, :3].copy()
    b = model[mj, 3, :3].copy()
    c = model[e, 3, :3].copy()
    l1 = np.sqrt(np.sum((b - a) ** 2))
    l2 = np.sqrt(np.sum((c - b) ** 2))
    at = target - a
    d = np.sqrt(np.sum(at * at))
    u = at / d if d > 1e-12 else _unit3(c - a)
    lmax, lmin = l1 + l2, abs(l1 - l2)
    de = d
    if soft > 0.0:
        da = lmax * (1.0 - soft)
        sw = lmax - da
        if d > da:
            de = da + sw * (1.0 - np.exp(-(d - da) / max(sw, 1e-12)))
    de = min(max(de, lmin), lmax)
    v = pole - a
    v = v - np.sum(v * u) * u
    if np.sqrt(np.sum(v * v)) <= 1e-9:
        cur = b - a
        cur = cur - np.sum(cur * u) * u
        v = cur if np.sqrt(np.sum(cur * cur)) > 1e-9 else _perp(u)
    v = _unit3(v)
    ca = min(max((l1 * l1 + de * de - l2 * l2) / max(2.0 * l1 * de, 1e-12), -1.0), 1.0)
    sa = np.sqrt(1.0 - ca * ca)
    mid_new = a + l1 * ca * u + l1 * sa * v
    end_new = a + de * u
    n_old = _cross(b - a, c - a)
    n_new = _cross(mid_new - a, end_new - a)
    if np.sqrt(np.sum(n_old * n_old)) < 1e-9 * max(l1 * l1, 1e-12):
        n_old = n_new
    F0 = np.empty((3, 3))
    F1 = np.empty((3, 3))
    _frame(b - a, n_old, F0)
    _frame(mid_new - a, n_new, F1)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = F0[0, i] * F1[0, j] + F0[1, i] * F1[1, j] + F0[2, i] * F1[2, j]  # F0ᵀ·F1
    _rotate_joint(local, model, parents, sub_end, r, R)
    b2 = model[mj, 3, :3].copy()
    c2 = model[e, 3, :3].copy()
    R2 = np.empty((3, 3))
    _between(c2 - b2, end_new - b2, R2)
    _rotate_joint(local, model, parents, sub_end, mj, R2)


@njit(cache=True)
def _height(hf, x0, z0, cell, x, z):
    """Bilinear height-field lookup (clamped at the edges)."""
    nz, nx = hf.shape
    fx = min(max((x - x0) / cell, 0.0), nx - 1.000001)
    fz = min(max((z - z0) / cell, 0.0), nz - 1.000001)
    ix, iz = int(fx), int(fz)
    sx, sz = fx - ix, fz - iz
    h0 = hf[iz, ix] * (1 - sx) + hf[iz, ix + 1] * sx
    h1 = hf[iz + 1, ix] * (1 - sx) + hf[iz + 1, ix + 1] * sx
    return h0 * (1 - sz) + h1 * sz


@njit(cache=True, parallel=True)
def loco_kernel(
    phase, weights, threshold,
    clip_t0, clip_t1, clip_length, markers, n_markers, shared_times, shared_off, shared_n,
    track_joint, rot_off, rot_n, rot_times, rot_vals, pos_off, pos_n, pos_times, pos_vals, scl_off, scl_n, scl_times, scl_vals,
    root_joint, rm_times, rm_dx, rm_dz, rm_period,
    rest, rest_s, rest_q, rest_t, parents, sub_end, normalize,
    world, legs, forward, pelvis, hf, hf_x0, hf_z0, hf_cell, soft, do_ik,
    out_local, out_model,
):
    N = phase.shape[0]
    C = weights.shape[1]
    F = parents.shape[0]
    for n in prange(N):
        acc = np.zeros((F, 11))
        count = np.zeros(F, np.int64)
        last_s = np.zeros((F, 3))
        last_q = np.zeros((F, 4))
        last_t = np.zeros((F, 3))
        q = np.empty(4)
        s3 = np.empty(3)
        t3 = np.empty(3)
        for c in range(C):
            w = weights[n, c]
            if w <= threshold:
                continue
            # marker-warped clip phase
            ph = phase[n] % 1.0
            K = n_markers[c]
            if K > 0:
                x = ph * K
                k = min(int(np.floor(x)), K - 1)
                m0 = markers[c, k]
                m1 = markers[c, k + 1] if k + 1 < K else markers[c, 0] + 1.0
                psi = (m0 + (x - k) * (m1 - m0)) % 1.0
            else:
                psi = ph
            tick = psi * clip_length[c]
            # clips whose every channel has the same key times search once
            shared = shared_n[c] > 0
            sk1, sk2, ss = 0, 0, 0.0
            if shared:
                sk1, sk2, ss = _search(shared_times, shared_off[c], shared_off[c] + shared_n[c], tick)
                sk1 -= shared_off[c]
                sk2 -= shared_off[c]
            for a in range(clip_t0[c], clip_t1[c]):
                j = track_joint[a]
                s3[0], s3[1], s3[2] = 1.0, 1.0, 1.0
                q[0], q[1], q[2], q[3] = 0.0, 0.0, 0.0, 1.0
                t3[0], t3[1], t3[2] = 0.0, 0.0, 0.0
                if scl_n[a] > 0:
                    k1, k2, s = _keys(shared, sk1, sk2, ss, scl_times, scl_off[a], scl_n[a], tick)
                    for i in range(3):
                        s3[i] = scl_vals[k1, i] + s * (scl_vals[k2, i] - scl_vals[k1, i])
                if rot_n[a] > 0:
                    k1, k2, s = _keys(shared, sk1, sk2, ss, rot_times, rot_off[a], rot_n[a], tick)
                    _slerp(rot_vals[k1], rot_vals[k2], s, normalize, q)
                if pos_n[a] > 0:
                    k1, k2, s = _keys(shared, sk1, sk2, ss, pos_times, pos_off[a], pos_n[a], tick)
                    for i in range(3):
                        t3[i] = pos_vals[k1, i] + s * (pos_vals[k2, i] - pos_vals[k1, i])
                if j == root_joint and rm_times.shape[1] > 0:
                    tau = psi * rm_period[c]
                    t3[0] -= np.interp(tau, rm_times[c], rm_dx[c])
                    t3[2] -= np.interp(tau, rm_times[c], rm_dz[c])
                rq = rest_q[j]
                sign = 1.0 if q[0] * rq[0] + q[1] * rq[1] + q[2] * rq[2] + q[3] * rq[3] >= 0.0 else -1.0
                for i in range(3):
                    acc[j, i] += w * s3[i]
                    acc[j, 7 + i] += w * t3[i]
                for i in range(4):
                    acc[j, 3 + i] += w * sign * q[i]
                acc[j, 10] += w
                count[j] += 1
                last_s[j] = s3
                last_q[j] = q
                last_t[j] = t3
        local = out_local[n]
        model = out_model[n]
        m4 = np.empty((4, 4))
        for j in range(F):
            W = acc[j, 10]
            if W <= 0.0:
                local[j] = rest[j]
            elif count[j] == 1 and W >= 1.0:
                _compose(last_s[j], last_q[j], last_t[j], m4)
                local[j] = m4
            else:
                fill = max(1.0 - W, 0.0)
                norm = max(W, 1.0)
                for i in range(3):
                    s3[i] = (acc[j, i] + fill * rest_s[j, i]) / norm
                    t3[i] = (acc[j, 7 + i] + fill * rest_t[j, i]) / norm
                for i in range(4):
                    q[i] = acc[j, 3 + i] + fill * rest_q[j, i]
                qn = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
                for i in range(4):
                    q[i] /= qn
                _compose(s3, q, t3, m4)
                local[j] = m4
        _models(local, parents, model, 0)
        if not do_ik:
            continue
        # ---- feet on the height field (place_feet) ----
        Wm = world[n]
        L = legs.shape[0]
        aw = np.empty((L, 3))
        h = np.empty(L)
        for i in range(L):
            p = model[legs[i, 2], 3, :3]
            for k in range(3):
                aw[i, k] = p[0] * Wm[0, k] + p[1] * Wm[1, k] + p[2] * Wm[2, k] + Wm[3, k]
            h[i] = _height(hf, hf_x0, hf_z0, hf_cell, aw[i, 0], aw[i, 2])
        Winv = np.empty((4, 4))
        _inv_affine(Wm, Winv)
        if pelvis >= 0:
            drop = h.min()
            m = model[pelvis].copy()
            for k in range(3):
                m[3, k] += drop * Winv[1, k]
            pp = parents[pelvis]
            if pp >= 0:
                inv = np.empty((4, 4))
                _inv_affine(model[pp], inv)
                _mul(m, inv, m4)
                local[pelvis] = m4
            else:
                local[pelvis] = m
            _models(local, parents, model, 0)
        for i in range(L):
            tw = aw[i].copy()
            tw[1] += h[i]
            tm = np.empty(3)
            for k in range(3):
                tm[k] = (tw[0] - Wm[3, 0]) * Winv[0, k] + (tw[1] - Wm[3, 1]) * Winv[1, k] + (tw[2] - Wm[3, 2]) * Winv[2, k]
            pole = model[legs[i, 1], 3, :3] + forward[i]
            _two_bone(local, model, parents, sub_end, legs[i, 0], legs[i, 1], legs[i, 2], tm, pole, soft)
