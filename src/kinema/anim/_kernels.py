"""numba code: the SIMD skinning intrinsic (LLVM vector IR) and the kernels that inline it.

Plain numba loops keep the 12 blended matrix entries in scalars and run at ~90 M vertices/s; LLVM
does not turn them into SIMD. Here each palette entry is 16 contiguous floats (a row-vector 4x4:
rows 0-2 the linear part, row 3 the translation), so blending ``K`` influences is ``K`` vector
loads and fused multiply-adds on ``<16 x float>``, and the transform is three 4-wide
multiply-adds. On AVX-512 that is one instruction per influence.

:func:`blend_transform_point` / :func:`blend_transform_vector` are called from ``@njit`` code
(and inlined there)::

    blend_transform_point(P, p_off, idx, w, i_off, K, src, s_off, dst, d_off)

``dst[d_off:d_off+3] = [x y z 1] · Σ_k w[i_off+k] · P[p_off + 16·idx[i_off+k] :][:16]`` (``[x y z 0]``
for the vector form)
with ``(x, y, z) = src[s_off:s_off+3]``. All arrays are 1-D and contiguous; ``P``, ``w``, ``src``
and ``dst`` share one float type (float32 or float64); ``idx`` is any integer type.

The kernels live here, at module level, so numba's on-disk cache (``cache=True``) works -- it
does not for closures -- and so editing the intrinsic invalidates the kernels' cache too (numba
keys a cache on the defining file). :func:`lbs_kernel` is used by :mod:`.skinning`,
:func:`crowd_kernel` by :mod:`.crowd`.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["blend_transform_point", "blend_transform_vector", "blend_transform_normal", "lbs_kernel", "crowd_kernel"]

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


def _splat(builder: ir.IRBuilder, x: ir.Value, n: int) -> ir.Value:
    vt = ir.VectorType(x.type, n)
    u = builder.insert_element(ir.Constant(vt, ir.Undefined), x, ir.Constant(_I32, 0))
    return builder.shuffle_vector(u, ir.Constant(vt, ir.Undefined), ir.Constant(ir.VectorType(_I32, n), [0] * n))


def _quarter(builder: ir.IRBuilder, v: ir.Value, start: int) -> ir.Value:
    return builder.shuffle_vector(v, ir.Constant(v.type, ir.Undefined), ir.Constant(ir.VectorType(_I32, 4), list(range(start, start + 4))))


_FAST = ("fast",)
#: Influence counts up to this get straight-line code.
UNROLL = 8


def _typecheck(P, idx, w, src, dst) -> bool:  # type: ignore[no-untyped-def]
    if not all(isinstance(a, types.Array) for a in (P, idx, w, src, dst)):
        return False
    if not (P.dtype == w.dtype == src.dtype == dst.dtype) or P.dtype not in (types.float32, types.float64):
        return False
    return isinstance(idx.dtype, types.Integer)


def _accumulate(builder, kk, ioff, term, v16):  # type: ignore[no-untyped-def]
    """Σ term(ioff + k) for k < kk: a predictable switch to straight-line code for kk <= UNROLL, else a loop."""
    # K = 1..UNROLL: straight-line code (a predictable switch per vertex); otherwise a loop.
    accp = cgutils.alloca_once_value(builder, ir.Constant(v16, [0.0] * 16))
    done = builder.append_basic_block("acc.done")
    loop_bb = builder.append_basic_block("acc.loop")
    sw = builder.switch(kk, loop_bb)
    incoming = []
    for n in range(1, UNROLL + 1):
        bb = builder.append_basic_block(f"acc.k{n}")
        sw.add_case(ir.Constant(_I64, n), bb)
        builder.position_at_end(bb)
        acc = term(ioff)
        for k in range(1, n):
            acc = builder.fadd(acc, term(builder.add(ioff, ir.Constant(_I64, k))), flags=_FAST)
        incoming.append((acc, builder.block))
        builder.branch(done)
    builder.position_at_end(loop_bb)
    builder.store(ir.Constant(v16, [0.0] * 16), accp)
    with cgutils.for_range(builder, kk) as loop:
        j = builder.add(ioff, loop.index)
        builder.store(builder.fadd(builder.load(accp), term(j), flags=_FAST), accp)
    incoming.append((builder.load(accp), builder.block))
    builder.branch(done)
    builder.position_at_end(done)
    acc = builder.phi(v16)
    for val, blk in incoming:
        acc.add_incoming(val, blk)
    return acc


def _make(use_t: bool, normalize: bool = False, wide: bool = False, fixed_k: int = 0):  # type: ignore[no-untyped-def]
    @intrinsic
    def kernel(typingctx, P, p_off, idx, w, i_off, K, src, s_off, dst, d_off):  # type: ignore[no-untyped-def]
        if not _typecheck(P, idx, w, src, dst):
            return None
        return types.void(P, p_off, idx, w, i_off, K, src, s_off, dst, d_off), _codegen(use_t, idx.dtype.signed, normalize, wide, fixed_k)

    return kernel


def _codegen(use_t: bool, signed: bool, normalize: bool = False, wide: bool = False, fixed_k: int = 0):  # type: ignore[no-untyped-def]
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        Pa, poff, ia, wa, ioff, kk, sa, soff, da, doff = args
        at = signature.args

        def data(i: int, v: ir.Value) -> ir.Value:
            return context.make_array(at[i])(context, builder, v).data

        Pd, idd, wd, sd, dd = data(0, Pa), data(2, ia), data(3, wa), data(6, sa), data(8, da)

        def as64(i: int, v: ir.Value) -> ir.Value:
            return context.cast(builder, v, at[i], types.int64)

        poff, ioff, kk, soff, doff = as64(1, poff), as64(4, ioff), as64(5, kk), as64(7, soff), as64(9, doff)
        ft = Pd.type.pointee
        v16 = ir.VectorType(ft, 16)
        align = 8 if ft.intrinsic_name == "f64" else 4

        def term(j: ir.Value) -> ir.Value:
            raw = builder.load(builder.gep(idd, [j]))
            if raw.type.width == 64:
                b = raw
            else:
                b = builder.sext(raw, _I64) if signed else builder.zext(raw, _I64)
            wk = builder.load(builder.gep(wd, [j]))
            row_ptr = builder.gep(Pd, [builder.add(poff, builder.mul(b, ir.Constant(_I64, 16)))])
            row = builder.load(builder.bitcast(row_ptr, v16.as_pointer()), align=align)
            return builder.fmul(_splat(builder, wk, 16), row, flags=_FAST)

        if fixed_k:  # K known when compiling: straight-line code, no dispatch
            acc = term(ioff)
            for k in range(1, fixed_k):
                acc = builder.fadd(acc, term(builder.add(ioff, ir.Constant(_I64, k))), flags=_FAST)
        else:
            acc = _accumulate(builder, kk, ioff, term, v16)
        x = builder.load(builder.gep(sd, [soff]))
        y = builder.load(builder.gep(sd, [builder.add(soff, ir.Constant(_I64, 1))]))
        z = builder.load(builder.gep(sd, [builder.add(soff, ir.Constant(_I64, 2))]))
        r = builder.fmul(_splat(builder, x, 4), _quarter(builder, acc, 0), flags=_FAST)
        r = builder.fadd(r, builder.fmul(_splat(builder, y, 4), _quarter(builder, acc, 4), flags=_FAST), flags=_FAST)
        r = builder.fadd(r, builder.fmul(_splat(builder, z, 4), _quarter(builder, acc, 8), flags=_FAST), flags=_FAST)
        if use_t:
            r = builder.fadd(r, _quarter(builder, acc, 12), flags=_FAST)
        if normalize:
            comps = [builder.extract_element(r, ir.Constant(_I32, c)) for c in range(3)]
            sq = [builder.fmul(c, c, flags=_FAST) for c in comps]
            d = builder.fadd(builder.fadd(sq[0], sq[1], flags=_FAST), sq[2], flags=_FAST)
            # 1 / sqrt(d); zero vectors stay zero (d clamped, so no division by zero).
            dsafe = builder.select(builder.fcmp_ordered(">", d, ir.Constant(ft, 1e-30)), d, ir.Constant(ft, 1.0))
            sqrt = builder.module.declare_intrinsic("llvm.sqrt", [ft])
            inv = builder.fdiv(ir.Constant(ft, 1.0), builder.call(sqrt, [dsafe], fastmath=_FAST), flags=_FAST)
            r = builder.fmul(r, _splat(builder, inv, 4), flags=_FAST)
        if wide:  # one 4-wide store; its 4th lane is overwritten by the next vertex's x
            v4 = ir.VectorType(ft, 4)
            builder.store(r, builder.bitcast(builder.gep(dd, [doff]), v4.as_pointer()), align=align)
        else:
            for c in range(3):
                builder.store(builder.extract_element(r, ir.Constant(_I32, c)), builder.gep(dd, [builder.add(doff, ir.Constant(_I64, c))]))
        return context.get_dummy_value()

    return codegen


#: Points: ``[x y z 1] · ΣwP`` (palette rows 0-3).
blend_transform_point = _make(True)
#: Directions: ``[x y z 0] · ΣwP`` (rows 0-2; used with the inverse-transpose palette for normals).
blend_transform_vector = _make(False)
#: Like :data:`blend_transform_vector`, then scaled to unit length (zero vectors stay zero).
blend_transform_normal = _make(False, normalize=True)
#: Wide-store forms: write 4 floats (``dst[d_off + 3]`` gets garbage). Only for a vertex that is
#: followed by another one written afterwards, never for the last 3 floats of ``dst``.
blend_transform_point_w = _make(True, wide=True)
blend_transform_normal_w = _make(False, normalize=True, wide=True)
#: Wide-store forms for a fixed influence count (the ``K`` argument is ignored).
_point_w1, _point_w2, _point_w3, _point_w4 = (_make(True, wide=True, fixed_k=k) for k in (1, 2, 3, 4))
_normal_w1, _normal_w2, _normal_w3, _normal_w4 = (_make(False, normalize=True, wide=True, fixed_k=k) for k in (1, 2, 3, 4))


_njit = numba.njit(cache=True, boundscheck=False, nogil=True)


@_njit
def _skin_one(P, NP, po, idx, w, K, src_p, src_n, dst_p, dst_n, do, n_verts, do_normals):  # type: ignore[no-untyped-def]
    """Skin ``n_verts`` vertices with the palette at ``P[po:]`` into ``dst[do:]`` (one fused pass).

    Influence counts 1-4 run code compiled for that count; others go through the generic form.
    All but the last vertex use the wide (4-float) stores.
    """
    last = n_verts - 1
    if do_normals:
        if K == 1:
            for v in range(last):
                _point_w1(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
                _normal_w1(NP, po, idx, w, v * K, K, src_n, 3 * v, dst_n, do + 3 * v)
        elif K == 2:
            for v in range(last):
                _point_w2(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
                _normal_w2(NP, po, idx, w, v * K, K, src_n, 3 * v, dst_n, do + 3 * v)
        elif K == 3:
            for v in range(last):
                _point_w3(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
                _normal_w3(NP, po, idx, w, v * K, K, src_n, 3 * v, dst_n, do + 3 * v)
        elif K == 4:
            for v in range(last):
                _point_w4(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
                _normal_w4(NP, po, idx, w, v * K, K, src_n, 3 * v, dst_n, do + 3 * v)
        else:
            for v in range(last):
                blend_transform_point_w(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
                blend_transform_normal_w(NP, po, idx, w, v * K, K, src_n, 3 * v, dst_n, do + 3 * v)
        if last >= 0:
            blend_transform_point(P, po, idx, w, last * K, K, src_p, 3 * last, dst_p, do + 3 * last)
            blend_transform_normal(NP, po, idx, w, last * K, K, src_n, 3 * last, dst_n, do + 3 * last)
    else:
        if K == 1:
            for v in range(last):
                _point_w1(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
        elif K == 2:
            for v in range(last):
                _point_w2(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
        elif K == 3:
            for v in range(last):
                _point_w3(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
        elif K == 4:
            for v in range(last):
                _point_w4(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
        else:
            for v in range(last):
                blend_transform_point_w(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
        if last >= 0:
            blend_transform_point(P, po, idx, w, last * K, K, src_p, 3 * last, dst_p, do + 3 * last)


@_njit
def lbs_kernel(P, NP, idx, w, K, src_p, src_n, dst_p, dst_n, n_chars, n_verts, n_pal, do_normals):  # type: ignore[no-untyped-def]
    for c in range(n_chars):
        _skin_one(P, NP, c * n_pal * 16, idx, w, K, src_p, src_n, dst_p, dst_n, c * n_verts * 3, n_verts, do_normals)


# ----------------------------------------------------------------------------------- crowd kernel

@_njit
def _search(times, lo, hi, t):  # type: ignore[no-untyped-def]
    # last key in [lo, hi) with time <= t (lo if none), the next one, and s in [0, 1]
    a = lo
    b = hi - 1
    if t <= times[a]:
        k1 = a
    elif t >= times[b]:
        k1 = b
    else:
        while b - a > 1:
            m = (a + b) // 2
            if times[m] <= t:
                a = m
            else:
                b = m
        k1 = a
    k2 = k1 + 1 if k1 + 1 < hi else k1
    dt = times[k2] - times[k1]
    if dt == 0.0:
        dt = 1.0
    s = (t - times[k1]) / dt
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    return k1, k2, s

@_njit
def _slerp(qs, k1, k2, s, out):  # type: ignore[no-untyped-def]
    d = qs[k1, 0] * qs[k2, 0] + qs[k1, 1] * qs[k2, 1] + qs[k1, 2] * qs[k2, 2] + qs[k1, 3] * qs[k2, 3]
    sign = 1.0
    if d < 0.0:
        sign = -1.0
        d = -d
    if 1.0 - d > 0.001:
        th = np.arccos(min(d, 1.0))
        st = np.sin(th)
        w1 = np.sin((1.0 - s) * th) / st
        w2 = np.sin(s * th) / st
    else:
        w1 = 1.0 - s
        w2 = s
    w2 *= sign
    n = 0.0
    for i in range(4):
        out[i] = w1 * qs[k1, i] + w2 * qs[k2, i]
        n += out[i] * out[i]
    n = np.sqrt(n)
    if n > 0:
        for i in range(4):
            out[i] /= n

@_njit
def _compose(s, q, t, m):  # type: ignore[no-untyped-def]
    x, y, z, w = q[0], q[1], q[2], q[3]
    m[0, 0] = (1 - 2 * (y * y + z * z)) * s[0]
    m[0, 1] = 2 * (x * y + z * w) * s[0]
    m[0, 2] = 2 * (x * z - y * w) * s[0]
    m[1, 0] = 2 * (x * y - z * w) * s[1]
    m[1, 1] = (1 - 2 * (x * x + z * z)) * s[1]
    m[1, 2] = 2 * (y * z + x * w) * s[1]
    m[2, 0] = 2 * (x * z + y * w) * s[2]
    m[2, 1] = 2 * (y * z - x * w) * s[2]
    m[2, 2] = (1 - 2 * (x * x + y * y)) * s[2]
    m[0, 3] = 0.0
    m[1, 3] = 0.0
    m[2, 3] = 0.0
    m[3, 0] = t[0]
    m[3, 1] = t[1]
    m[3, 2] = t[2]
    m[3, 3] = 1.0

@_njit
def _matmul4(a, b, out):  # type: ignore[no-untyped-def]
    for i in range(4):
        for j in range(4):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j] + a[i, 3] * b[3, j]

@_njit
def crowd_kernel(  # type: ignore[no-untyped-def]
    ticks, weights,                       # (N, C) bounded ticks, weights
    clip_start, track_joint, has,         # (C+1,), (T,), (T, 4) channels s, r, p, m
    off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
    rest_s, rest_q, rest_t, rest_local, parents,
    bone_frames, offsets, mesh_frame,
    pos, nrm, idx, wts, K,
    P, NP, out_p, out_n, do_normals,
):
    N = ticks.shape[0]
    C = ticks.shape[1]
    F = parents.shape[0]
    B = bone_frames.shape[0]
    V = pos.shape[0] // 3
    acc = np.zeros((F, 11))
    local = np.empty((F, 4, 4))
    model = np.empty((F, 4, 4))
    pal = np.empty((4, 4))
    s3 = np.empty(3)
    q4 = np.empty(4)
    t3 = np.empty(3)
    qm = np.empty(4)
    m1 = np.empty((4, 4))
    m2 = np.empty((4, 4))
    m3 = np.empty((4, 4))
    npal = B + 1
    for n in range(N):
        acc[:, :] = 0.0
        for c in range(C):
            w = weights[n, c]
            if w <= 0.0:
                continue
            T = ticks[n, c]
            for tr in range(clip_start[c], clip_start[c + 1]):
                j = track_joint[tr]
                s3[0] = 1.0
                s3[1] = 1.0
                s3[2] = 1.0
                q4[0] = 0.0
                q4[1] = 0.0
                q4[2] = 0.0
                q4[3] = 1.0
                t3[0] = 0.0
                t3[1] = 0.0
                t3[2] = 0.0
                if has[tr, 0]:
                    k1, k2, s = _search(times_s, off[0, tr], off[0, tr + 1], T)
                    for i in range(3):
                        s3[i] = val_s[k1, i] + s * (val_s[k2, i] - val_s[k1, i])
                if has[tr, 1]:
                    k1, k2, s = _search(times_r, off[1, tr], off[1, tr + 1], T)
                    _slerp(val_r, k1, k2, s, q4)
                if has[tr, 2]:
                    k1, k2, s = _search(times_p, off[2, tr], off[2, tr + 1], T)
                    for i in range(3):
                        t3[i] = val_p[k1, i] + s * (val_p[k2, i] - val_p[k1, i])
                if has[tr, 3]:
                    k1, k2, s = _search(times_m, off[3, tr], off[3, tr + 1], T)
                    _slerp(mq, k1, k2, s, qm)
                    if has[tr, 0] or has[tr, 1] or has[tr, 2]:
                        # S·R·T·Mkey: compose both, multiply, split again
                        _compose(s3, q4, t3, m1)
                        for i in range(3):
                            s3[i] = ms[k1, i] + s * (ms[k2, i] - ms[k1, i])
                            t3[i] = mt[k1, i] + s * (mt[k2, i] - mt[k1, i])
                        _compose(s3, qm, t3, m2)
                        _matmul4(m1, m2, m3)
                        for i in range(3):
                            s3[i] = np.sqrt(m3[i, 0] ** 2 + m3[i, 1] ** 2 + m3[i, 2] ** 2)
                            t3[i] = m3[3, i]
                        # rotation of the product (rows normalised), Shepperd's method
                        r00 = m3[0, 0] / s3[0]
                        r11 = m3[1, 1] / s3[1]
                        r22 = m3[2, 2] / s3[2]
                        r01 = m3[0, 1] / s3[0]
                        r10 = m3[1, 0] / s3[1]
                        r02 = m3[0, 2] / s3[0]
                        r20 = m3[2, 0] / s3[2]
                        r12 = m3[1, 2] / s3[1]
                        r21 = m3[2, 1] / s3[2]
                        tr_ = r00 + r11 + r22
                        if tr_ > 0:
                            h = np.sqrt(1.0 + tr_) * 2
                            q4[3] = 0.25 * h
                            q4[0] = (r12 - r21) / h
                            q4[1] = (r20 - r02) / h
                            q4[2] = (r01 - r10) / h
                        elif r00 > r11 and r00 > r22:
                            h = np.sqrt(1.0 + r00 - r11 - r22) * 2
                            q4[3] = (r12 - r21) / h
                            q4[0] = 0.25 * h
                            q4[1] = (r01 + r10) / h
                            q4[2] = (r02 + r20) / h
                        elif r11 > r22:
                            h = np.sqrt(1.0 + r11 - r00 - r22) * 2
                            q4[3] = (r20 - r02) / h
                            q4[0] = (r01 + r10) / h
                            q4[1] = 0.25 * h
                            q4[2] = (r12 + r21) / h
                        else:
                            h = np.sqrt(1.0 + r22 - r00 - r11) * 2
                            q4[3] = (r01 - r10) / h
                            q4[0] = (r02 + r20) / h
                            q4[1] = (r12 + r21) / h
                            q4[2] = 0.25 * h
                    else:
                        for i in range(3):
                            s3[i] = ms[k1, i] + s * (ms[k2, i] - ms[k1, i])
                            t3[i] = mt[k1, i] + s * (mt[k2, i] - mt[k1, i])
                        for i in range(4):
                            q4[i] = qm[i]
                d = q4[0] * rest_q[j, 0] + q4[1] * rest_q[j, 1] + q4[2] * rest_q[j, 2] + q4[3] * rest_q[j, 3]
                sg = w if d >= 0.0 else -w
                for i in range(3):
                    acc[j, i] += w * s3[i]
                    acc[j, 7 + i] += w * t3[i]
                for i in range(4):
                    acc[j, 3 + i] += sg * q4[i]
                acc[j, 10] += w
        # blend -> local, then local -> model
        for j in range(F):
            W = acc[j, 10]
            if W <= 0.0:
                for a in range(4):
                    for b in range(4):
                        local[j, a, b] = rest_local[j, a, b]
            else:
                fill = 1.0 - W if W < 1.0 else 0.0
                norm = W if W > 1.0 else 1.0
                for i in range(3):
                    s3[i] = (acc[j, i] + fill * rest_s[j, i]) / norm
                    t3[i] = (acc[j, 7 + i] + fill * rest_t[j, i]) / norm
                qn = 0.0
                for i in range(4):
                    q4[i] = acc[j, 3 + i] + fill * rest_q[j, i]
                    qn += q4[i] * q4[i]
                qn = np.sqrt(qn)
                for i in range(4):
                    q4[i] /= qn
                _compose(s3, q4, t3, local[j])
            p = parents[j]
            if p < 0:
                for a in range(4):
                    for b in range(4):
                        model[j, a, b] = local[j, a, b]
            else:
                _matmul4(local[j], model[p], model[j])
        # palettes (16 floats per entry) and inverse-transpose palettes for normals
        po = n * npal * 16
        for b in range(npal):
            if b < B:
                f = bone_frames[b]
                if f >= 0:
                    _matmul4(offsets[b], model[f], pal)
                else:
                    for a in range(4):
                        for c2 in range(4):
                            pal[a, c2] = offsets[b, a, c2]
            elif mesh_frame >= 0:
                for a in range(4):
                    for c2 in range(4):
                        pal[a, c2] = model[mesh_frame, a, c2]
            else:
                for a in range(4):
                    for c2 in range(4):
                        pal[a, c2] = 1.0 if a == c2 else 0.0
            o = po + 16 * b
            for a in range(4):
                for c2 in range(4):
                    P[o + 4 * a + c2] = pal[a, c2]
            if do_normals:
                # cofactor rows (crosses of the other rows) / determinant
                c00 = pal[1, 1] * pal[2, 2] - pal[1, 2] * pal[2, 1]
                c01 = pal[1, 2] * pal[2, 0] - pal[1, 0] * pal[2, 2]
                c02 = pal[1, 0] * pal[2, 1] - pal[1, 1] * pal[2, 0]
                c10 = pal[2, 1] * pal[0, 2] - pal[2, 2] * pal[0, 1]
                c11 = pal[2, 2] * pal[0, 0] - pal[2, 0] * pal[0, 2]
                c12 = pal[2, 0] * pal[0, 1] - pal[2, 1] * pal[0, 0]
                c20 = pal[0, 1] * pal[1, 2] - pal[0, 2] * pal[1, 1]
                c21 = pal[0, 2] * pal[1, 0] - pal[0, 0] * pal[1, 2]
                c22 = pal[0, 0] * pal[1, 1] - pal[0, 1] * pal[1, 0]
                det = pal[0, 0] * c00 + pal[0, 1] * c01 + pal[0, 2] * c02
                inv = 1.0 / det if det != 0.0 else 1.0
                NP[o + 0] = c00 * inv
                NP[o + 1] = c01 * inv
                NP[o + 2] = c02 * inv
                NP[o + 4] = c10 * inv
                NP[o + 5] = c11 * inv
                NP[o + 6] = c12 * inv
                NP[o + 8] = c20 * inv
                NP[o + 9] = c21 * inv
                NP[o + 10] = c22 * inv
        # skin
        _skin_one(P, NP, po, idx, wts, K, pos, nrm, out_p, out_n, n * V * 3, V, do_normals)
