"""A numba intrinsic for the skinning inner step, written as LLVM vector code.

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

Caching caveat: numba's on-disk cache of a kernel that inlines these intrinsics is invalidated
by changes to the kernel's own module only; after editing this file, touch
``skinning.py`` and ``crowd.py`` (or clear their ``__pycache__``).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["blend_transform_point", "blend_transform_vector", "blend_transform_normal"]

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


def _make(use_t: bool, normalize: bool = False):  # type: ignore[no-untyped-def]
    @intrinsic
    def kernel(typingctx, P, p_off, idx, w, i_off, K, src, s_off, dst, d_off):  # type: ignore[no-untyped-def]
        if not _typecheck(P, idx, w, src, dst):
            return None
        return types.void(P, p_off, idx, w, i_off, K, src, s_off, dst, d_off), _codegen(use_t, idx.dtype.signed, normalize)

    return kernel


def _codegen(use_t: bool, signed: bool, normalize: bool = False):  # type: ignore[no-untyped-def]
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
            sqrt = builder.module.declare_intrinsic("llvm.sqrt", [ft])
            # 1 / sqrt(d); zero vectors stay zero (d clamped, so no division by zero).
            dsafe = builder.select(builder.fcmp_ordered(">", d, ir.Constant(ft, 1e-30)), d, ir.Constant(ft, 1.0))
            ln = builder.call(sqrt, [dsafe], fastmath=_FAST)
            inv = builder.fdiv(ir.Constant(ft, 1.0), ln, flags=_FAST)
            r = builder.fmul(r, _splat(builder, inv, 4), flags=_FAST)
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
