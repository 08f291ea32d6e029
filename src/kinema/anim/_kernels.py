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

For 1-4 influences the skinning passes run whole vertex loops emitted as one intrinsic each
(:func:`_make_loop`): no per-vertex call or dispatch, and float32 normals normalised 8 vertices at
a time (:func:`_normalize8`; per vertex, the squared-length shuffles and ``rsqrt`` were the longest
dependency chain of the fused position + normal pass).

The kernels live here, at module level, so numba's on-disk cache (``cache=True``) works -- it
does not for closures -- and so editing the intrinsic invalidates the kernels' cache too (numba
keys a cache on the defining file). :func:`lbs_kernel` is used by :mod:`.skinning`,
:func:`crowd_pose_kernel` and :func:`crowd_skin_kernel` by :mod:`.crowd`.
"""

from __future__ import annotations

import platform

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["blend_transform_point", "blend_transform_vector", "blend_transform_normal", "blend_transform_pn", "lbs_kernel", "crowd_pose_kernel", "crowd_skin_kernel"]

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


# ------------------------------------------------------------- fused position + normal, one blend

def _store3(builder, r, dd, doff, wide, ft, align):  # type: ignore[no-untyped-def]
    if wide:  # one 4-wide store; its 4th lane is overwritten by the next vertex's x
        v4 = ir.VectorType(ft, 4)
        builder.store(r, builder.bitcast(builder.gep(dd, [doff]), v4.as_pointer()), align=align)
    else:
        for c in range(3):
            builder.store(builder.extract_element(r, ir.Constant(_I32, c)), builder.gep(dd, [builder.add(doff, ir.Constant(_I64, c))]))


#: x86: float32 normals use the hardware reciprocal square root (12 bits) and one Newton step
#: (~23 bits, float32 round-off), 4-8x the throughput of sqrt + divide, which bound the normal pass.
_RSQRT = platform.machine().lower() in ("x86_64", "amd64", "i686", "x86")


def _normalize4(builder, r, ft):  # type: ignore[no-untyped-def]
    """``r / |r.xyz|`` for a 4-vector whose 4th lane is 0 (zero vectors stay zero).

    All in vector registers: the squared length is summed into every lane by two shuffles, so
    no scalar round trip (the skinning loops are bound by their dependency chains)."""
    v4 = r.type
    sq = builder.fmul(r, r, flags=_FAST)
    sw = builder.shuffle_vector(sq, ir.Constant(v4, ir.Undefined), ir.Constant(ir.VectorType(_I32, 4), [1, 0, 3, 2]))
    s1 = builder.fadd(sq, sw, flags=_FAST)
    sw2 = builder.shuffle_vector(s1, ir.Constant(v4, ir.Undefined), ir.Constant(ir.VectorType(_I32, 4), [2, 3, 0, 1]))
    d = builder.fadd(s1, sw2, flags=_FAST)
    tiny = ir.Constant(v4, [1e-30] * 4)
    big = builder.fcmp_ordered(">", d, tiny)
    dsafe = builder.select(big, d, ir.Constant(v4, [1.0] * 4))
    if _RSQRT and ft.intrinsic_name == "f32":
        fn = builder.module.declare_intrinsic("llvm.x86.sse.rsqrt.ps", fnty=ir.FunctionType(v4, [v4]))
        y = builder.call(fn, [dsafe])
        # one Newton step: y (1.5 - 0.5 d y²)
        hdy2 = builder.fmul(builder.fmul(builder.fmul(dsafe, ir.Constant(v4, [0.5] * 4)), y), y)
        inv = builder.fmul(y, builder.fsub(ir.Constant(v4, [1.5] * 4), hdy2))
    else:
        sqrt = builder.module.declare_intrinsic(f"llvm.sqrt.v4{ft.intrinsic_name}", fnty=ir.FunctionType(v4, [v4]))
        inv = builder.fdiv(ir.Constant(v4, [1.0] * 4), builder.call(sqrt, [dsafe], fastmath=_FAST), flags=_FAST)
    return builder.fmul(r, inv, flags=_FAST)


def _tree_sum(builder, terms):  # type: ignore[no-untyped-def]
    """Pairwise sum (a shorter dependency chain than a running sum: the kernels are latency-bound)."""
    while len(terms) > 1:
        terms = [builder.fadd(terms[i], terms[i + 1], flags=_FAST) if i + 1 < len(terms) else terms[i] for i in range(0, len(terms), 2)]
    return terms[0]


def _make(use_t: bool, normalize: bool = False, wide: bool = False, fixed_k: int = 0):  # type: ignore[no-untyped-def]
    @intrinsic
    def kernel(typingctx, P, p_off, idx, w, i_off, K, src, s_off, dst, d_off):  # type: ignore[no-untyped-def]
        if not _typecheck(P, idx, w, src, dst):
            return None
        return types.void(P, p_off, idx, w, i_off, K, src, s_off, dst, d_off), _codegen(use_t, idx.dtype.signed, normalize, wide, fixed_k)

    return kernel


def _unpack(context, builder, signature, args, arrays, ints):  # type: ignore[no-untyped-def]
    """Data pointers of the array arguments at positions ``arrays``, int64 values of those at ``ints``."""
    at = signature.args
    ptrs = [context.make_array(at[i])(context, builder, args[i]).data for i in arrays]
    return ptrs, [context.cast(builder, args[i], at[i], types.int64) for i in ints]


def _codegen(use_t: bool, signed: bool, normalize: bool = False, wide: bool = False, fixed_k: int = 0):  # type: ignore[no-untyped-def]
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        (Pd, idd, wd, sd, dd), (poff, ioff, kk, soff, doff) = _unpack(context, builder, signature, args, (0, 2, 3, 6, 8), (1, 4, 5, 7, 9))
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
            acc = _tree_sum(builder, [term(builder.add(ioff, ir.Constant(_I64, k))) for k in range(fixed_k)])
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
            r = _normalize4(builder, r, ft)
        _store3(builder, r, dd, doff, wide, ft, align)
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




# ------------------------------------------------------------- fused position + normal, one blend

def _make_pn(wide: bool, fixed_k: int, pairs: bool = False):  # type: ignore[no-untyped-def]
    """Position and normal of one vertex from ONE blended palette matrix ``M = Σ w·P``.

    ``dst_p = [p 1]·M`` and ``dst_n = normalize((n·G)·M₃)``, with ``G`` (3 rows of 4 floats at
    ``g_off``) the character's shared normal correction: when every palette entry satisfies
    ``Pᵢ·Pᵢᵀ = D`` (the same ``D`` for all: rigid bones under one common, possibly non-uniform,
    bind scale), the inverse-transposes are ``Pᵢ⁻ᵀ = D⁻¹·Pᵢ`` exactly, so the blended normal matrix
    is ``D⁻¹·M`` and ``G = D⁻¹`` -- half the blending work of a separate normal palette.
    """
    @intrinsic
    def kernel(typingctx, P, p_off, idx, w, i_off, K, src_p, src_n, s_off, G, g_off, dst_p, dst_n, d_off):  # type: ignore[no-untyped-def]
        if not _typecheck(P, idx, w, src_p, dst_p) or not (src_n == src_p and dst_n == dst_p and G.dtype == P.dtype):
            return None
        sig = types.void(P, p_off, idx, w, i_off, K, src_p, src_n, s_off, G, g_off, dst_p, dst_n, d_off)
        return sig, _codegen_pn(idx.dtype.signed, wide, fixed_k, pairs)

    return kernel


def _codegen_pn(signed: bool, wide: bool, fixed_k: int, pairs: bool = False):  # type: ignore[no-untyped-def]
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        (Pd, idd, wd, spd, snd, Gd, dpd, dnd), (poff, ioff, kk, soff, goff, doff) = _unpack(
            context, builder, signature, args, (0, 2, 3, 6, 7, 9, 11, 12), (1, 4, 5, 8, 10, 13))
        ft = Pd.type.pointee
        v16 = ir.VectorType(ft, 16)
        v4 = ir.VectorType(ft, 4)
        align = 8 if ft.intrinsic_name == "f64" else 4

        def term(j: ir.Value) -> ir.Value:
            raw = builder.load(builder.gep(idd, [j]))
            b = raw if raw.type.width == 64 else (builder.sext(raw, _I64) if signed else builder.zext(raw, _I64))
            wk = builder.load(builder.gep(wd, [j]))
            row_ptr = builder.gep(Pd, [builder.add(poff, builder.mul(b, ir.Constant(_I64, 16)))])
            row = builder.load(builder.bitcast(row_ptr, v16.as_pointer()), align=align)
            return builder.fmul(_splat(builder, wk, 16), row, flags=_FAST)

        def comp(ptr: ir.Value, off: ir.Value, c: int) -> ir.Value:
            return builder.load(builder.gep(ptr, [builder.add(off, ir.Constant(_I64, c))]))

        def xform(rows: list, v: list, use_t: bool) -> ir.Value:
            r = builder.fmul(_splat(builder, v[0], 4), rows[0], flags=_FAST)
            r = builder.fadd(r, builder.fmul(_splat(builder, v[1], 4), rows[1], flags=_FAST), flags=_FAST)
            r = builder.fadd(r, builder.fmul(_splat(builder, v[2], 4), rows[2], flags=_FAST), flags=_FAST)
            return builder.fadd(r, rows[3], flags=_FAST) if use_t else r

        def c64(x: int) -> ir.Value:
            return ir.Constant(_I64, x)

        # ``pairs``: two consecutive vertices, their steps interleaved so the two dependency chains
        # overlap (the loop is bound by the chain blend -> transform -> normalise, not by throughput)
        verts = [(ioff, soff, doff)]
        if pairs:
            verts.append((builder.add(ioff, c64(fixed_k) if fixed_k else kk), builder.add(soff, c64(3)), builder.add(doff, c64(3))))
        accs = []
        for io, _, _ in verts:
            if fixed_k:
                accs.append(_tree_sum(builder, [term(builder.add(io, c64(k))) for k in range(fixed_k)]))
            else:
                accs.append(_accumulate(builder, kk, io, term, v16))
        rows_l = [[_quarter(builder, acc, 4 * r) for r in range(4)] for acc in accs]
        g = [builder.load(builder.bitcast(builder.gep(Gd, [builder.add(goff, c64(4 * r))]), v4.as_pointer()), align=align) for r in range(3)]
        ps = [xform(rows, [comp(spd, so, c) for c in range(3)], True) for rows, (_, so, _) in zip(rows_l, verts)]
        ms_ = []
        for _, so, _ in verts:
            n = [comp(snd, so, c) for c in range(3)]
            m = builder.fmul(_splat(builder, n[0], 4), g[0], flags=_FAST)
            m = builder.fadd(m, builder.fmul(_splat(builder, n[1], 4), g[1], flags=_FAST), flags=_FAST)
            ms_.append(builder.fadd(m, builder.fmul(_splat(builder, n[2], 4), g[2], flags=_FAST), flags=_FAST))
        mns = [xform(rows, [builder.extract_element(m, ir.Constant(_I32, c)) for c in range(3)], False) for rows, m in zip(rows_l, ms_)]
        nns = [_normalize4(builder, mn, ft) for mn in mns]
        for p_, (_, _, do) in zip(ps, verts):
            _store3(builder, p_, dpd, do, wide, ft, align)
        for n_, (_, _, do) in zip(nns, verts):
            _store3(builder, n_, dnd, do, wide, ft, align)
        return context.get_dummy_value()

    return codegen


#: Fused position + normal through one blend (see :func:`_make_pn`); ``_pn`` any K, ``_pn_wN`` wide stores, K = N.
blend_transform_pn = _make_pn(False, 0)
blend_transform_pn_w = _make_pn(True, 0)
#: Two consecutive vertices per call (wide stores: both must be followed by another vertex).
_pn2_w = _make_pn(True, 0, pairs=True)


# ------------------------------------------------- whole vertex loops, fixed K, batched normalisation

#: Vertices per block of :func:`_make_loop`: their normals are normalised together, 8 per vector op.
NORM_BLOCK = 64


def _c64(x: int) -> ir.Value:
    return ir.Constant(_I64, x)


def _shuffle(builder, a, b, lanes):  # type: ignore[no-untyped-def]
    return builder.shuffle_vector(a, b, ir.Constant(ir.VectorType(_I32, len(lanes)), list(lanes)))


def _normalize8(builder, base, off, dst=None, doff=None, nontemporal=False):  # type: ignore[no-untyped-def]
    """Scale the 8 interleaved float32 3-vectors at ``base[off:off+24]`` to unit length, in place.

    Per-vertex normalisation is a long dependency chain of shuffles (the squared length summed
    across lanes), most of the normal pass; here 8 vertices share it: three 8-float loads,
    de-interleave into x/y/z vectors, ``rsqrt`` + one Newton step on 8 lanes, the factor spread
    back to the interleaved lanes, three multiplies and stores (to ``dst[doff:]`` when given,
    ``nontemporal``: cache-bypassing, ``dst`` 32-byte aligned there). Zero vectors stay zero."""
    v8 = ir.VectorType(base.type.pointee, 8)
    ptrs = [builder.bitcast(builder.gep(base, [builder.add(off, _c64(8 * i))]), v8.as_pointer()) for i in range(3)]
    a, b, c = (builder.load(q, align=4) for q in ptrs)
    ab = _shuffle(builder, a, b, range(16))
    cc = _shuffle(builder, c, ir.Constant(v8, ir.Undefined), list(range(8)) + [0] * 8)
    abc = _shuffle(builder, ab, cc, range(24))
    u24 = ir.Constant(abc.type, ir.Undefined)
    x, y, z = (_shuffle(builder, abc, u24, range(k, 24, 3)) for k in range(3))
    d = builder.fadd(builder.fadd(builder.fmul(x, x, flags=_FAST), builder.fmul(y, y, flags=_FAST), flags=_FAST),
                     builder.fmul(z, z, flags=_FAST), flags=_FAST)
    mx = builder.module.declare_intrinsic("llvm.x86.avx.max.ps.256", fnty=ir.FunctionType(v8, [v8, v8]))
    d = builder.call(mx, [d, ir.Constant(v8, [1e-30] * 8)])
    rs = builder.module.declare_intrinsic("llvm.x86.avx.rsqrt.ps.256", fnty=ir.FunctionType(v8, [v8]))
    r = builder.call(rs, [d])
    hdr2 = builder.fmul(builder.fmul(d, ir.Constant(v8, [0.5] * 8), flags=_FAST), builder.fmul(r, r, flags=_FAST), flags=_FAST)
    inv = builder.fmul(r, builder.fsub(ir.Constant(v8, [1.5] * 8), hdr2, flags=_FAST), flags=_FAST)
    u8 = ir.Constant(v8, ir.Undefined)
    if dst is not None:
        ptrs = [builder.bitcast(builder.gep(dst, [builder.add(doff, _c64(8 * i))]), v8.as_pointer()) for i in range(3)]
    for i, (q, v) in enumerate(zip(ptrs, (a, b, c))):
        spread = _shuffle(builder, inv, u8, [(8 * i + j) // 3 for j in range(8)])
        st = builder.store(builder.fmul(v, spread, flags=_FAST), q, align=32 if nontemporal else 4)
        if nontemporal:
            st.set_metadata("nontemporal", builder.module.add_metadata([ir.Constant(_I32, 1)]))


def _stream_out(builder, sp, sn, dp, dn, off, n):  # type: ignore[no-untyped-def]
    """Write a scratch block of ``n`` floats (a multiple of 24) to ``dp``/``dn`` at ``off``: the
    positions ``sp`` copied, the normals ``sn`` normalised on the way (:func:`_normalize8`), with
    non-temporal 8-float stores when both targets are 32-byte aligned there, plain stores if not."""
    ft = sp.type.pointee
    v8 = ir.VectorType(ft, 8)
    tp, tn = builder.gep(dp, [off]), builder.gep(dn, [off])
    mis = builder.and_(builder.or_(builder.ptrtoint(tp, _I64), builder.ptrtoint(tn, _I64)), _c64(31))
    md = builder.module.add_metadata([ir.Constant(_I32, 1)])
    with builder.if_else(builder.icmp_unsigned("==", mis, _c64(0))) as (aligned, unaligned):
        for nt in (True, False):
            with aligned if nt else unaligned:
                for i in range(0, n, 8):
                    val = builder.load(builder.bitcast(builder.gep(sp, [_c64(i)]), v8.as_pointer()), align=32)
                    st = builder.store(val, builder.bitcast(builder.gep(tp, [_c64(i)]), v8.as_pointer()), align=32 if nt else 4)
                    if nt:
                        st.set_metadata("nontemporal", md)
                for i in range(0, n, 24):
                    _normalize8(builder, sn, _c64(i), tn, _c64(i), nt)


def _host_has_avx() -> bool:
    """AVX on the host LLVM compiles for (the batched normalisation uses 8-float x86 intrinsics)."""
    if not _RSQRT:
        return False
    feats = numba.config.CPU_FEATURES  # NUMBA_CPU_FEATURES overrides what numba compiles for
    if feats is not None:
        return "+avx" in feats.split(",")
    if numba.config.CPU_NAME is not None:  # a named target CPU (e.g. "generic"): do not assume AVX
        return False
    try:
        from llvmlite import binding as llvm

        return bool(llvm.get_host_cpu_features().get("avx", False))
    except Exception:  # pragma: no cover - feature query unavailable: take the per-vertex path
        return False


#: Normals of float32 loops are normalised 8 at a time (:func:`_normalize8`) when True.
_AVX = _host_has_avx()


def _make_loop(K: int, normals: bool, with_g: bool):  # type: ignore[no-untyped-def]
    """A whole vertex loop for ``K`` influences as one intrinsic (no per-vertex call, dispatch or
    argument reloads)::

        loop(P, p_off, idx, w, src_p, src_n, G, g_off, dst_p, dst_n, v0, v1, d_off, stream)

    skins vertices ``[v0, v1)`` (sources at ``3v``, influences at ``K·v``) into ``dst[d_off + 3v]``
    through one blended matrix ``M`` per vertex: ``[p 1]·M`` and, with ``normals``,
    ``normalize((n·G)·M₃)`` (``with_g``; else ``normalize(n·M₃)``: ``src_n`` already holds ``n·G``,
    see :func:`_skin_one_shared`). Every vertex but the last uses 4-float stores. float32 normals on
    x86 are normalised in blocks of :data:`NORM_BLOCK` vertices (:func:`_normalize8`). With
    ``stream`` (a run-time bool) such a block is skinned into a scratch block in L1 and copied out with non-temporal
    (cache-bypassing) 8-float stores where ``dst`` is 32-byte aligned there: a normal store first
    reads the line it writes (twice the memory traffic), which bounds a large crowd on two cores."""

    @intrinsic
    def loop(typingctx, P, p_off, idx, w, src_p, src_n, G, g_off, dst_p, dst_n, v0, v1, d_off, stream):  # type: ignore[no-untyped-def]
        if not _typecheck(P, idx, w, src_p, dst_p) or not (src_n == src_p and dst_n == dst_p and G.dtype == P.dtype):
            return None
        if not isinstance(stream, types.Boolean):
            return None
        sig = types.void(P, p_off, idx, w, src_p, src_n, G, g_off, dst_p, dst_n, v0, v1, d_off, stream)
        return sig, _loop_codegen(K, normals, with_g, idx.dtype.signed)

    return loop


def _loop_codegen(K: int, normals: bool, with_g: bool, signed: bool):  # type: ignore[no-untyped-def]
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        (Pd, idd, wd, spd, snd, Gd, dpd, dnd), (poff, goff, v0, v1, doff) = _unpack(
            context, builder, signature, args, (0, 2, 3, 4, 5, 6, 8, 9), (1, 7, 10, 11, 12))
        stream = args[13]
        ft = Pd.type.pointee
        v16 = ir.VectorType(ft, 16)
        v4 = ir.VectorType(ft, 4)
        align = 8 if ft.intrinsic_name == "f64" else 4
        pbase = builder.gep(Pd, [poff])
        batched = normals and _AVX and ft.intrinsic_name == "f32"
        g = []
        if normals and with_g:
            g = [builder.load(builder.bitcast(builder.gep(Gd, [builder.add(goff, _c64(4 * r))]), v4.as_pointer()), align=align) for r in range(3)]

        def vertex(v: ir.Value, wide: bool, normalize: bool, to: tuple | None = None) -> None:
            # ``to``: (positions, normals, offset) of a scratch block instead of dst
            io = builder.mul(v, _c64(K))
            so = builder.mul(v, _c64(3))
            do = builder.add(doff, so)
            dp, dn = dpd, dnd
            if to is not None:
                dp, dn, do = to
            terms = []
            for k in range(K):
                j = builder.add(io, _c64(k))
                raw = builder.load(builder.gep(idd, [j]))
                b = raw if raw.type.width == 64 else (builder.sext(raw, _I64) if signed else builder.zext(raw, _I64))
                row = builder.load(builder.bitcast(builder.gep(pbase, [builder.mul(b, _c64(16))]), v16.as_pointer()), align=align)
                terms.append(builder.fmul(_splat(builder, builder.load(builder.gep(wd, [j])), 16), row, flags=_FAST))
            acc = _tree_sum(builder, terms)
            rows = [_quarter(builder, acc, 4 * r) for r in range(4)]

            def comp(ptr: ir.Value, c: int) -> ir.Value:
                return builder.load(builder.gep(ptr, [builder.add(so, _c64(c))]))

            def xform(vals: list, m: list, t: bool) -> ir.Value:
                parts = [builder.fmul(_splat(builder, vals[c], 4), m[c], flags=_FAST) for c in range(3)]
                return _tree_sum(builder, parts + [m[3]] if t else parts)

            _store3(builder, xform([comp(spd, c) for c in range(3)], rows, True), dp, do, wide, ft, align)
            if normals:
                nv = [comp(snd, c) for c in range(3)]
                if with_g:
                    m = xform(nv, g, False)
                    nv = [builder.extract_element(m, ir.Constant(_I32, c)) for c in range(3)]
                n = xform(nv, rows, False)
                _store3(builder, _normalize4(builder, n, ft) if normalize else n, dn, do, wide, ft, align)

        count = builder.sub(v1, v0)
        with builder.if_then(builder.icmp_signed(">", count, _c64(0))):
            start = v0
            if batched:
                # full blocks, never the last vertex (its stores must stay inside dst)
                nblk = builder.sdiv(builder.sub(count, _c64(1)), _c64(NORM_BLOCK))
                # streaming: scratch blocks (+8: the last vertex's wide store), one fence at the end
                scratch = []
                for _ in range(2):
                    a = cgutils.alloca_once(builder, ir.ArrayType(ft, 3 * NORM_BLOCK + 8))
                    a.align = 64  # whole cache lines: the 8-float reloads never split one
                    scratch.append(builder.bitcast(a, ft.as_pointer()))
                sp, sn = scratch
                with builder.if_else(stream) as (streamed, plain):
                    for st in (True, False):
                        with streamed if st else plain:
                            with cgutils.for_range(builder, nblk) as blk:
                                b0 = builder.add(v0, builder.mul(blk.index, _c64(NORM_BLOCK)))
                                nbase = builder.add(doff, builder.mul(b0, _c64(3)))
                                with cgutils.for_range(builder, _c64(NORM_BLOCK)) as it:
                                    vertex(builder.add(b0, it.index), True, False, (sp, sn, builder.mul(it.index, _c64(3))) if st else None)
                                if st:
                                    _stream_out(builder, sp, sn, dpd, dnd, nbase, 3 * NORM_BLOCK)
                                else:
                                    with cgutils.for_range(builder, _c64(NORM_BLOCK // 8)) as q:
                                        _normalize8(builder, dnd, builder.add(nbase, builder.mul(q.index, _c64(24))))
                            if st:
                                fence = builder.module.declare_intrinsic("llvm.x86.sse.sfence", fnty=ir.FunctionType(ir.VoidType(), []))
                                builder.call(fence, [])
                start = builder.add(v0, builder.mul(nblk, _c64(NORM_BLOCK)))
            last = builder.sub(v1, _c64(1))
            with cgutils.for_range(builder, builder.sub(last, start)) as it:
                vertex(builder.add(start, it.index), True, True)
            vertex(last, False, True)
        return context.get_dummy_value()

    return codegen


#: ``_LOOPS[(K, normals, with_g)]`` for K = 1..4.
_LOOPS = {(k, nrm, wg): _make_loop(k, nrm, wg) for k in (1, 2, 3, 4) for nrm in (False, True) for wg in (False, True) if nrm or not wg}
_pos1, _pos2, _pos3, _pos4 = (_LOOPS[(k, False, False)] for k in (1, 2, 3, 4))
_pn1, _pn2, _pn3, _pn4 = (_LOOPS[(k, True, False)] for k in (1, 2, 3, 4))
_png1, _png2, _png3, _png4 = (_LOOPS[(k, True, True)] for k in (1, 2, 3, 4))


_njit = numba.njit(cache=True, boundscheck=False, nogil=True)
#: small helpers of the crowd kernels, inlined at numba-IR level (calls were a large share of the sampling time)
_inline = numba.njit(cache=True, boundscheck=False, nogil=True, inline="always")


#: Relative difference up to which a character's normal correction ``G`` counts as the reference one
#: (normals then read the precomputed ``n·G_ref``). A ``G`` found from float32 palettes scatters by
#: ~3e-6 around the exact one (tiny.x), so for rigid animation ``G_ref`` (from the float64 rest
#: palette) is at least as accurate; a different bind scale differs by far more than this.
G_TOL = 1e-5


@_njit
def _g_close(G, go, R, ro):  # type: ignore[no-untyped-def]
    """Whether the 3x4 ``G[go:]`` equals ``R[ro:]`` to :data:`G_TOL` relative (NaN in ``R``: never)."""
    scale = 0.0
    for i in range(12):
        scale = max(scale, abs(R[ro + i]))
    if not scale > 0.0:
        return False
    for i in range(12):
        if not abs(G[go + i] - R[ro + i]) <= G_TOL * scale:
            return False
    return True


@_njit
def _skin_one_shared(P, po, G, go, R, ro, idx, w, K, src_p, src_n, src_ng, dst_p, dst_n, do, n_verts, stream):  # type: ignore[no-untyped-def]
    """:func:`_skin_one` with normals from the same blend (``G``: the shared normal correction at ``go``).

    When ``G`` equals the reference ``R[ro:]`` (:func:`_g_close`), ``src_ng`` holds the normals
    already multiplied by it (``n·R``, computed once per mesh) and the loop skips that product.
    K = 1..4 run the whole-loop intrinsics (:func:`_make_loop`; ``stream``: with non-temporal
    output stores); other counts two vertices per call
    (interleaved dependency chains), the last one alone."""
    if K >= 1 and K <= 4:
        pre = _g_close(G, go, R, ro)
        sn = src_ng if pre else src_n
        if K == 1:
            if pre:
                _pn1(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
            else:
                _png1(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
        elif K == 2:
            if pre:
                _pn2(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
            else:
                _png2(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
        elif K == 3:
            if pre:
                _pn3(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
            else:
                _png3(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
        elif pre:
            _pn4(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
        else:
            _png4(P, po, idx, w, src_p, sn, G, go, dst_p, dst_n, 0, n_verts, do, stream)
        return
    last = n_verts - 1
    pairs = last // 2  # vertices 0 .. 2·pairs - 1, each followed by another one (wide stores)
    for h in range(pairs):
        _pn2_w(P, po, idx, w, 2 * h * K, K, src_p, src_n, 6 * h, G, go, dst_p, dst_n, do + 6 * h)
    for v in range(2 * pairs, last):
        blend_transform_pn_w(P, po, idx, w, v * K, K, src_p, src_n, 3 * v, G, go, dst_p, dst_n, do + 3 * v)
    if last >= 0:
        blend_transform_pn(P, po, idx, w, last * K, K, src_p, src_n, 3 * last, G, go, dst_p, dst_n, do + 3 * last)


@_njit
def _gram(P, o):  # type: ignore[no-untyped-def]
    """The 6 distinct entries ``(00, 11, 22, 01, 02, 12)`` of ``A·Aᵀ``, ``A`` the 3x3 part of the entry at ``P[o:]``."""
    return (P[o + 0] * P[o + 0] + P[o + 1] * P[o + 1] + P[o + 2] * P[o + 2],
            P[o + 4] * P[o + 4] + P[o + 5] * P[o + 5] + P[o + 6] * P[o + 6],
            P[o + 8] * P[o + 8] + P[o + 9] * P[o + 9] + P[o + 10] * P[o + 10],
            P[o + 0] * P[o + 4] + P[o + 1] * P[o + 5] + P[o + 2] * P[o + 6],
            P[o + 0] * P[o + 8] + P[o + 1] * P[o + 9] + P[o + 2] * P[o + 10],
            P[o + 4] * P[o + 8] + P[o + 5] * P[o + 9] + P[o + 6] * P[o + 10])


@_njit
def shared_normal_matrix(P, po, n_pal, G, go, tol):  # type: ignore[no-untyped-def]
    """If every entry of the palette at ``P[po:]`` has the same ``D = Pᵢ₃·Pᵢ₃ᵀ`` (to ``tol`` relative),
    write ``D⁻¹`` as 3 rows of 4 at ``G[go:]`` and return True (normals may then share the blend)."""
    d00, d11, d22, d01, d02, d12 = _gram(P, po)
    scale = max(d00, d11, d22)
    if not scale > 0.0:
        return False
    lim = tol * scale
    for b in range(1, n_pal):
        e00, e11, e22, e01, e02, e12 = _gram(P, po + 16 * b)
        if (abs(e00 - d00) > lim or abs(e11 - d11) > lim or abs(e22 - d22) > lim
                or abs(e01 - d01) > lim or abs(e02 - d02) > lim or abs(e12 - d12) > lim):
            return False
    # symmetric 3x3 inverse
    c00 = d11 * d22 - d12 * d12
    c01 = d02 * d12 - d01 * d22
    c02 = d01 * d12 - d02 * d11
    c11 = d00 * d22 - d02 * d02
    c12 = d01 * d02 - d00 * d12
    c22 = d00 * d11 - d01 * d01
    det = d00 * c00 + d01 * c01 + d02 * c02
    if not abs(det) > 1e-12 * scale * scale * scale:
        return False
    inv = 1.0 / det
    G[go + 0] = c00 * inv
    G[go + 1] = c01 * inv
    G[go + 2] = c02 * inv
    G[go + 3] = 0.0
    G[go + 4] = c01 * inv
    G[go + 5] = c11 * inv
    G[go + 6] = c12 * inv
    G[go + 7] = 0.0
    G[go + 8] = c02 * inv
    G[go + 9] = c12 * inv
    G[go + 10] = c22 * inv
    G[go + 11] = 0.0
    return True


@_inline
def normal_entry(P, o, NP):  # type: ignore[no-untyped-def]
    """``NP[o:]``'s 3x3 part = the inverse-transpose of the entry at ``P[o:]`` (its cofactor rows,
    crosses of the other rows, over its determinant; a singular entry keeps its cofactors). The
    other 7 values of the entry are left as they are (zero)."""
    c00 = P[o + 5] * P[o + 10] - P[o + 6] * P[o + 9]
    c01 = P[o + 6] * P[o + 8] - P[o + 4] * P[o + 10]
    c02 = P[o + 4] * P[o + 9] - P[o + 5] * P[o + 8]
    c10 = P[o + 9] * P[o + 2] - P[o + 10] * P[o + 1]
    c11 = P[o + 10] * P[o + 0] - P[o + 8] * P[o + 2]
    c12 = P[o + 8] * P[o + 1] - P[o + 9] * P[o + 0]
    c20 = P[o + 1] * P[o + 6] - P[o + 2] * P[o + 5]
    c21 = P[o + 2] * P[o + 4] - P[o + 0] * P[o + 6]
    c22 = P[o + 0] * P[o + 5] - P[o + 1] * P[o + 4]
    det = P[o + 0] * c00 + P[o + 1] * c01 + P[o + 2] * c02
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
    else:  # positions only: the whole-loop intrinsics for K = 1..4 (src_n/dst_n/G are not read)
        if K == 1:
            _pos1(P, po, idx, w, src_p, src_p, P, 0, dst_p, dst_p, 0, n_verts, do, False)
        elif K == 2:
            _pos2(P, po, idx, w, src_p, src_p, P, 0, dst_p, dst_p, 0, n_verts, do, False)
        elif K == 3:
            _pos3(P, po, idx, w, src_p, src_p, P, 0, dst_p, dst_p, 0, n_verts, do, False)
        elif K == 4:
            _pos4(P, po, idx, w, src_p, src_p, P, 0, dst_p, dst_p, 0, n_verts, do, False)
        else:
            for v in range(last):
                blend_transform_point_w(P, po, idx, w, v * K, K, src_p, 3 * v, dst_p, do + 3 * v)
            if last >= 0:
                blend_transform_point(P, po, idx, w, last * K, K, src_p, 3 * last, dst_p, do + 3 * last)


#: The identity as a 3x4 normal correction (rigid bones: the normals need no extra product).
G_IDENTITY = np.array([1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0])


@_njit
def prepare_palettes(pal, tol, P, G, shared):  # type: ignore[no-untyped-def]
    """Flat float64 palettes of ``shared.shape[0]`` characters (16 values an entry) → ``P`` (in
    ``P``'s dtype) and, with ``tol >= 0``, :func:`shared_normal_matrix` of each (computed on the
    float64 entries): ``shared[c]`` and ``G[12c:12c + 12]`` (the identity where not shared).
    Returns whether every character shares (then no normal palette is needed)."""
    n = shared.shape[0]
    per = pal.shape[0] // n
    every = True
    for i in range(pal.shape[0]):
        P[i] = pal[i]
    for c in range(n):
        for k in range(12):
            G[12 * c + k] = 1.0 if k % 5 == 0 else 0.0
        shared[c] = tol >= 0.0 and shared_normal_matrix(pal, c * per, per // 16, G, 12 * c, tol)
        every = every and shared[c]
    return every


@_njit
def pack_normal_palettes(pal, NP):  # type: ignore[no-untyped-def]
    """:func:`normal_entry` of every entry of the flat float64 palettes ``pal`` into ``NP``
    (zeroed first: what :func:`kinema.anim.skinning.normal_palette` gives, packed)."""
    for i in range(NP.shape[0]):
        NP[i] = 0.0
    for o in range(0, pal.shape[0], 16):
        normal_entry(pal, o, NP)


@_njit
def lbs_kernel(P, NP, G, shared, idx, w, K, src_p, src_n, dst_p, dst_n, n_chars, n_verts, n_pal, do_normals):  # type: ignore[no-untyped-def]
    """Skin ``n_chars`` characters; a character with ``shared[c]`` takes its normals from the position
    blend corrected by ``G[12c:]`` (:func:`shared_normal_matrix`; skipped when it is the identity),
    the others blend ``NP``."""
    R = G_IDENTITY.astype(G.dtype)
    for c in range(n_chars):
        if do_normals and shared[c]:
            _skin_one_shared(P, c * n_pal * 16, G, 12 * c, R, 0, idx, w, K, src_p, src_n, src_n, dst_p, dst_n, c * n_verts * 3, n_verts, False)
        else:
            _skin_one(P, NP, c * n_pal * 16, idx, w, K, src_p, src_n, dst_p, dst_n, c * n_verts * 3, n_verts, do_normals)


# ----------------------------------------------------------------------------------- crowd kernel

@_inline
def _search(times, lo, hi, t):  # type: ignore[no-untyped-def]
    # last key in [lo, hi) with time <= t (lo if none), the next one, and s in [0, 1]
    a = lo
    b = hi - 1
    if t <= times[a]:
        k1 = a
    elif t >= times[b]:
        k1 = b
    else:
        # times[a] < t < times[b]: first guess the key from evenly spaced times (exact for the usual
        # uniformly keyed track: no search), then bisect what is left of the bracket
        g = a + int((t - times[a]) / (times[b] - times[a]) * (b - a))
        if g > a and g < b:  # keep times[a] <= t < times[b]; the guess may be one key off (rounding)
            if times[g] <= t:
                a = g
                if a + 1 < b and times[a + 1] > t:
                    b = a + 1
                elif a + 2 < b and times[a + 2] > t:
                    a += 1
                    b = a + 1
            else:
                b = g
                if b - 1 > a and times[b - 1] <= t:
                    a = b - 1
                elif b - 2 > a and times[b - 2] <= t:
                    b -= 1
                    a = b - 1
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

@_inline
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
        inv = 1.0 / n  # one division (the divider is a bottleneck of the pose kernel), ~1 ulp
        for i in range(4):
            out[i] *= inv

@_inline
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

@_inline
def _matmul4(a, b, out):  # type: ignore[no-untyped-def]
    for i in range(4):
        for j in range(4):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j] + a[i, 3] * b[3, j]

@intrinsic
def _mm4(typingctx, a, b, out):  # type: ignore[no-untyped-def]
    """``out = a @ b`` for C-contiguous float64 4x4 arrays, one ``<4 x double>`` row at a time.

    Bit-identical to :func:`_matmul4` (the same products summed in the same order, no fused
    multiply-add); all inputs are loaded before ``out`` is written, so ``out`` may be ``a`` or
    ``b``. The scalar form was ~100 cycles a product, a third of the crowd's pose stage."""
    ok = all(isinstance(x, types.Array) and x.ndim == 2 and x.layout == "C" and x.dtype == types.float64 for x in (a, b, out))
    if not ok:
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        pa, pb, po = _unpack(context, builder, signature, args, (0, 1, 2), ())[0]
        v4 = ir.VectorType(ir.DoubleType(), 4)
        rows = [builder.load(builder.bitcast(builder.gep(pb, [_c64(4 * k)]), v4.as_pointer()), align=8) for k in range(4)]
        av = [[builder.load(builder.gep(pa, [_c64(4 * i + k)])) for k in range(4)] for i in range(4)]
        for i in range(4):
            r = builder.fmul(_splat(builder, av[i][0], 4), rows[0])
            for k in range(1, 4):
                r = builder.fadd(r, builder.fmul(_splat(builder, av[i][k], 4), rows[k]))
            builder.store(r, builder.bitcast(builder.gep(po, [_c64(4 * i)]), v4.as_pointer()), align=8)
        return context.get_dummy_value()

    return types.void(a, b, out), codegen


@_njit
def _decompose(m, s, q, t):  # type: ignore[no-untyped-def]
    """``(scale, quaternion, translation)`` of an ``S·R·T`` matrix, as :func:`.sampling.decompose`
    (row norms, a negative determinant flips the x scale, zero scale gives the identity rotation)."""
    for i in range(3):
        s[i] = np.sqrt(m[i, 0] ** 2 + m[i, 1] ** 2 + m[i, 2] ** 2)
        t[i] = m[3, i]
    det = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
           + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))
    if det < 0.0:
        s[0] = -s[0]
    if s[0] == 0.0 or s[1] == 0.0 or s[2] == 0.0:
        q[0] = 0.0
        q[1] = 0.0
        q[2] = 0.0
        q[3] = 1.0
        return
    _rot_quat(m[0, 0] / s[0], m[0, 1] / s[0], m[0, 2] / s[0], m[1, 0] / s[1], m[1, 1] / s[1], m[1, 2] / s[1],
              m[2, 0] / s[2], m[2, 1] / s[2], m[2, 2] / s[2], q)


@_njit
def _rot_quat(r00, r01, r02, r10, r11, r12, r20, r21, r22, q):  # type: ignore[no-untyped-def]
    """Unit quaternion of a row-vector rotation matrix (Shepperd's method, the same branch choice as
    :func:`kinema.math.quat.from_matrix`: the largest of trace and diagonal, so nearly-rotations --
    the rows of a book-blended matrix -- give the same quaternion)."""
    tr_ = r00 + r11 + r22
    if tr_ >= r00 and tr_ >= r11 and tr_ >= r22:
        h = np.sqrt(max(1.0 + tr_, 0.0)) * 2
        q[3] = 0.25 * h
        q[0] = (r12 - r21) / h
        q[1] = (r20 - r02) / h
        q[2] = (r01 - r10) / h
    elif r00 >= r11 and r00 >= r22:
        h = np.sqrt(max(1.0 + r00 - r11 - r22, 0.0)) * 2
        q[3] = (r12 - r21) / h
        q[0] = 0.25 * h
        q[1] = (r01 + r10) / h
        q[2] = (r02 + r20) / h
    elif r11 >= r22:
        h = np.sqrt(max(1.0 + r11 - r00 - r22, 0.0)) * 2
        q[3] = (r20 - r02) / h
        q[0] = (r01 + r10) / h
        q[1] = 0.25 * h
        q[2] = (r12 + r21) / h
    else:
        h = np.sqrt(max(1.0 + r22 - r00 - r11, 0.0)) * 2
        q[3] = (r01 - r10) / h
        q[0] = (r02 + r20) / h
        q[1] = (r12 + r21) / h
        q[2] = 0.25 * h
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n


@_njit
def _qmul(a, b, out):  # type: ignore[no-untyped-def]
    """Hamilton product ``a·b`` (as :func:`kinema.math.quat.multiply`)."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    out[0] = aw * bx + ax * bw + ay * bz - az * by
    out[1] = aw * by - ax * bz + ay * bw + az * bx
    out[2] = aw * bz + ax * by - ay * bx + az * bw
    out[3] = aw * bw - ax * bx - ay * by - az * bz


@_inline
def _lerp3(vals, k1, k2, s, out):  # type: ignore[no-untyped-def]
    for i in range(3):
        out[i] = vals[k1, i] + s * (vals[k2, i] - vals[k1, i])


@_njit
def _sample_track(tr, T, has, off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,  # type: ignore[no-untyped-def]
                  s3, q4, t3, qm, m1, m2, m3, want_matrix):
    """One track at tick ``T``: its ``(s3, q4, t3)`` and, with ``want_matrix``, its local matrix in ``m3``
    (``S·R·T·Mkey`` as :meth:`.sampling.Clip.sample` with rigid matrix keys, rotations normalised)."""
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
        _lerp3(val_s, k1, k2, s, s3)
    if has[tr, 1]:
        k1, k2, s = _search(times_r, off[1, tr], off[1, tr + 1], T)
        _slerp(val_r, k1, k2, s, q4)
    if has[tr, 2]:
        k1, k2, s = _search(times_p, off[2, tr], off[2, tr + 1], T)
        _lerp3(val_p, k1, k2, s, t3)
    if has[tr, 3]:
        k1, k2, s = _search(times_m, off[3, tr], off[3, tr + 1], T)
        _slerp(mq, k1, k2, s, qm)
        mixed = has[tr, 0] or has[tr, 1] or has[tr, 2]
        if mixed:  # S·R·T·Mkey: compose both, multiply, split again
            _compose(s3, q4, t3, m1)
        _lerp3(ms, k1, k2, s, s3)
        _lerp3(mt, k1, k2, s, t3)
        if mixed:
            _compose(s3, qm, t3, m2)
            _mm4(m1, m2, m3)
            _decompose(m3, s3, q4, t3)
            return
        for i in range(4):
            q4[i] = qm[i]
    if want_matrix:
        _compose(s3, q4, t3, m3)


@_njit
def crowd_pose_kernel(  # type: ignore[no-untyped-def]
    ticks, weights, mode,                 # (N, C) bounded ticks and weights; 0 normalised, 1 book (difference)
    clip_start, track_joint, has, additive, masks,  # (C+1,), (T,), (T, 4), (C,) bool, (C, F)
    off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
    rest_s, rest_q, rest_t, rest_local, parents, ref_s, ref_q, ref_t,
    bone_frames, offsets, pal_start, mesh_frames, do_normals, tol,
    local, model, P, NP, G, shared,       # outputs: (N, F, 4, 4) x 2, palettes (N·Ptot·16), normal palettes, (N·M·12), (N·M)
    n0, n1,                               # the characters [n0, n1) (callers run chunks on several threads: no GIL)
):
    """Per character: sample, blend (normalised or the book's difference blend, masks), add the
    additive clips, local -> model, then every mesh's palette (``offset @ combined``, the mesh-frame
    entry last) and either the shared normal correction or the inverse-transpose palette."""
    F = parents.shape[0]
    acc = np.zeros((F, 11))
    accm = np.zeros((F, 4, 4))
    s3 = np.empty(3)
    q4 = np.empty(4)
    t3 = np.empty(3)
    qm = np.empty(4)
    q5 = np.empty(4)
    m1 = np.empty((4, 4))
    m2 = np.empty((4, 4))
    m3 = np.empty((4, 4))
    pal = np.empty((4, 4))
    bs = np.empty(3)
    bq = np.empty(4)
    bt = np.empty(3)
    two = np.zeros((2, 4))
    _pose_range(n0, n1, ticks, weights, mode, clip_start, track_joint, has, additive, masks,
                off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
                rest_s, rest_q, rest_t, rest_local, parents, ref_s, ref_q, ref_t,
                bone_frames, offsets, pal_start, mesh_frames, do_normals, tol,
                local, model, P, NP, G, shared,
                acc, accm, s3, q4, t3, qm, q5, m1, m2, m3, pal, bs, bq, bt, two)


@_njit
def _pose_range(  # type: ignore[no-untyped-def]
    n0, n1, ticks, weights, mode, clip_start, track_joint, has, additive, masks,
    off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
    rest_s, rest_q, rest_t, rest_local, parents, ref_s, ref_q, ref_t,
    bone_frames, offsets, pal_start, mesh_frames, do_normals, tol,
    local, model, P, NP, G, shared,
    acc, accm, s3, q4, t3, qm, q5, m1, m2, m3, pal, bs, bq, bt, two,
):
    """Characters ``[n0, n1)`` of :func:`crowd_pose_kernel` (the remaining arguments are its scratch;
    one call per chunk: a call passing some 60 arrays costs microseconds of reference counting)."""
    for n in range(n0, n1):
        C = ticks.shape[1]
        F = parents.shape[0]
        M = mesh_frames.shape[0]
        Ptot = pal_start[M]
        if mode == 0:
            acc[:, :] = 0.0
        else:
            accm[:, :, :] = 0.0
        two[:, :] = 0.0
        # pass 0 blends the clips, pass 1 layers the additive ones on the locals pass 0 made
        for ph in range(2):
            if ph == 1:
                for j in range(F):
                    if mode == 1:
                        for a in range(4):
                            for b in range(4):
                                local[n, j, a, b] = rest_local[j, a, b] + accm[j, a, b]
                        continue
                    W = acc[j, 10]
                    if W <= 0.0:
                        for a in range(4):
                            for b in range(4):
                                local[n, j, a, b] = rest_local[j, a, b]
                    else:
                        fill = 1.0 - W if W < 1.0 else 0.0
                        inv_w = 1.0 / W if W > 1.0 else 1.0
                        for i in range(3):
                            s3[i] = (acc[j, i] + fill * rest_s[j, i]) * inv_w
                            t3[i] = (acc[j, 7 + i] + fill * rest_t[j, i]) * inv_w
                        qn = 0.0
                        for i in range(4):
                            q4[i] = acc[j, 3 + i] + fill * rest_q[j, i]
                            qn += q4[i] * q4[i]
                        inv_q = 1.0 / np.sqrt(qn)
                        for i in range(4):
                            q4[i] *= inv_q
                        _compose(s3, q4, t3, local[n, j])
                # additive clips, in order: t += w (t - t_ref), s += w (s - s_ref), q = q_base · slerp(1, q_ref⁻¹ q, w)
                two[0, 3] = 1.0
            for c in range(C):
                if additive[c] != (ph == 1):
                    continue
                wc = weights[n, c]
                T = ticks[n, c]
                for tr in range(clip_start[c], clip_start[c + 1]):
                    j = track_joint[tr]
                    w = wc * masks[c, j]
                    if ph == 0:
                        if (w <= 0.0) if mode == 0 else (w == 0.0):  # normalised: negative weights count as 0
                            continue
                        if has[tr, 3] and not (has[tr, 0] or has[tr, 1] or has[tr, 2]):
                            # matrix keys only (the usual .X track), inline: a call passing arrays costs ~200 ns
                            # of reference counting, more than the sampling itself
                            k1, k2, s = _search(times_m, off[3, tr], off[3, tr + 1], T)
                            _slerp(mq, k1, k2, s, q4)
                            for i in range(3):
                                s3[i] = ms[k1, i] + s * (ms[k2, i] - ms[k1, i])
                                t3[i] = mt[k1, i] + s * (mt[k2, i] - mt[k1, i])
                            if mode == 1:
                                _compose(s3, q4, t3, m3)
                        else:
                            _sample_track(tr, T, has, off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
                                          s3, q4, t3, qm, m1, m2, m3, mode == 1)
                        if mode == 0:
                            d = q4[0] * rest_q[j, 0] + q4[1] * rest_q[j, 1] + q4[2] * rest_q[j, 2] + q4[3] * rest_q[j, 3]
                            sg = w if d >= 0.0 else -w
                            for i in range(3):
                                acc[j, i] += w * s3[i]
                                acc[j, 7 + i] += w * t3[i]
                            for i in range(4):
                                acc[j, 3 + i] += sg * q4[i]
                            acc[j, 10] += w
                        else:
                            for a in range(4):
                                for b in range(4):
                                    accm[j, a, b] += w * (m3[a, b] - rest_local[j, a, b])
                    else:
                        # no skip at w == 0: like blend_additive, every driven joint is re-composed from its
                        # scale/rotation/translation (which drops the shear of a book-blended base)
                        _sample_track(tr, T, has, off, times_s, val_s, times_r, val_r, times_p, val_p, times_m, ms, mq, mt,
                                      s3, q4, t3, qm, m1, m2, m3, False)
                        _decompose(local[n, j], bs, bq, bt)
                        qm[0] = -ref_q[j, 0]
                        qm[1] = -ref_q[j, 1]
                        qm[2] = -ref_q[j, 2]
                        qm[3] = ref_q[j, 3]
                        _qmul(qm, q4, q5)
                        for i in range(4):
                            two[1, i] = q5[i]
                        _slerp(two, 0, 1, w, q5)
                        _qmul(bq, q5, q4)
                        qn = np.sqrt(q4[0] ** 2 + q4[1] ** 2 + q4[2] ** 2 + q4[3] ** 2)
                        for i in range(4):
                            q4[i] /= qn
                        for i in range(3):
                            bs[i] += w * (s3[i] - ref_s[j, i])
                            bt[i] += w * (t3[i] - ref_t[j, i])
                        _compose(bs, q4, bt, local[n, j])
        for j in range(F):
            p = parents[j]
            if p < 0:
                for a in range(4):
                    for b in range(4):
                        model[n, j, a, b] = local[n, j, a, b]
            else:
                _mm4(local[n, j], model[n, p], model[n, j])
        # palettes of every mesh: 16 floats per entry, the mesh-frame entry after the bones
        for mi in range(M):
            b0 = pal_start[mi] - mi  # first bone of this mesh in bone_frames / offsets
            nb = pal_start[mi + 1] - pal_start[mi] - 1
            po = (n * Ptot + pal_start[mi]) * 16
            for b in range(nb + 1):
                if b < nb:
                    f = bone_frames[b0 + b]
                    if f >= 0:
                        _mm4(offsets[b0 + b], model[n, f], pal)
                    else:
                        for a in range(4):
                            for c2 in range(4):
                                pal[a, c2] = offsets[b0 + b, a, c2]
                elif mesh_frames[mi] >= 0:
                    for a in range(4):
                        for c2 in range(4):
                            pal[a, c2] = model[n, mesh_frames[mi], a, c2]
                else:
                    for a in range(4):
                        for c2 in range(4):
                            pal[a, c2] = 1.0 if a == c2 else 0.0
                o = po + 16 * b
                for a in range(4):
                    for c2 in range(4):
                        P[o + 4 * a + c2] = pal[a, c2]
            gi = n * M + mi
            shared[gi] = do_normals and shared_normal_matrix(P, po, nb + 1, G, 12 * gi, tol)
            if do_normals and not shared[gi]:
                for b in range(nb + 1):
                    normal_entry(P, po + 16 * b, NP)


@_njit
def crowd_skin_kernel(  # type: ignore[no-untyped-def]
    N, pal_start, vert_start, infl_start, Ks, pos, nrm, idx, wts, P, NP, G, shared, out_p, out_n, do_normals, n0, n1,
    G_ref, nrm_g, stream,
):
    """Skin every mesh of the characters ``[n0, n1)``; mesh ``m`` of character ``n`` goes to
    ``out[(N·vert_start[m] + n·V_m)·3 :]`` (each mesh's characters contiguous, ``(N, V_m, 3)``).
    ``G_ref[12m:]`` is mesh ``m``'s usual normal correction (its rest pose's) and ``nrm_g`` its
    normals times it: a character whose ``G`` matches skips that product per vertex. ``stream``:
    non-temporal output stores (see :func:`_make_loop`)."""
    M = Ks.shape[0]
    Ptot = pal_start[M]
    for n in range(n0, n1):
        for m in range(M):
            i = n * M + m
            V = vert_start[m + 1] - vert_start[m]
            K = Ks[m]
            po = (n * Ptot + pal_start[m]) * 16
            do = (N * vert_start[m] + n * V) * 3
            vs = vert_start[m] * 3
            ia = infl_start[m]
            src_p = pos[vs:vs + 3 * V]
            src_n = nrm[vs:vs + 3 * V]
            ii = idx[ia:ia + K * V]
            ww = wts[ia:ia + K * V]
            if do_normals and shared[i]:
                _skin_one_shared(P, po, G, 12 * i, G_ref, 12 * m, ii, ww, K, src_p, src_n, nrm_g[vs:vs + 3 * V], out_p, out_n, do, V, stream)
            else:
                _skin_one(P, NP, po, ii, ww, K, src_p, src_n, out_p, out_n, do, V, do_normals)
