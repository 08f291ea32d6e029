"""Arrays of structs, read in bulk.

An array member whose element template is made of scalars, fixed-size primitive arrays,
primitive arrays sized by earlier scalars of the same element (``MeshFace``: a count, then that
many indices) and nested templates of the same kind is *flattened* into a short program of
ops. A compiled walker runs the program over the token stream once per element, checks every
token's type and separator, and records where each op's values start; the columns are then
gathered with NumPy. Anything else (an array of structs inside an element) falls back to the
per-element recursive parser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .templates import INT_RANGES, PRIMITIVES, Template, TemplateRegistry
from .tokens import FLOAT, INT, STRING

__all__ = ["Layout", "compile_layout", "walk", "gather", "take_run", "walk_counted"]

OP_SCALAR, OP_FIXED, OP_COUNTED = 0, 1, 2


@dataclass
class Node:
    """How to assemble one element template's columns from op results."""

    template: Template
    fields: list  # (member name, kind, payload...) kind in 'scalar' | 'fixed' | 'ragged' | 'struct'


@dataclass
class Layout:
    op_type: np.ndarray
    op_cat: np.ndarray
    op_count: np.ndarray
    op_ref1: np.ndarray
    op_ref2: np.ndarray
    root: Node
    min_tokens: int  # tokens per element at least (fixed part)
    op_offset: np.ndarray  # token offset of each op inside an element (fixed layouts)
    uniform_cat: int  # >= 0: every op is fixed-size of this numeric category
    uniform_prim: str | None = None  # with uniform_cat >= 0: the one primitive type of every op, if they agree
    counted: str | None = None  # DWORD scalars then one DWORD/FLOAT/DOUBLE array sized by one of them: its type (reader.counted)


def node_span(node: Node, lay: Layout) -> tuple[int, int]:
    """Token offsets ``[first, last)`` of a node's members inside one element of a fixed layout."""
    first, last = -1, -1
    for f in node.fields:
        if f[1] == "struct":
            a, b = node_span(f[2], lay)
        else:
            a = int(lay.op_offset[f[2]])
            b = a + int(lay.op_count[f[2]])
        if a < 0:
            continue
        first = a if first < 0 else first
        last = b
    return max(first, 0), max(last, 0)


def compile_layout(template: Template, registry: TemplateRegistry, _depth: int = 0) -> Layout | None:
    ops: list[tuple[int, int, int, int, int]] = []

    def flatten(tmpl: Template, depth: int) -> Node | None:
        if depth > 16:
            return None
        slot_of: dict[str, int] = {}
        fields: list = []
        for m in tmpl.members:
            if not m.dims:
                if m.primitive:
                    j = len(ops)
                    ops.append((OP_SCALAR, PRIMITIVES[m.type][1], 1, -1, -1))
                    slot_of[m.name] = j
                    fields.append((m.name, "scalar", j, m.type))
                else:
                    sub = registry.member_type(m.type)
                    if sub is None:
                        return None
                    node = flatten(sub, depth + 1)
                    if node is None:
                        return None
                    fields.append((m.name, "struct", node))
            else:
                if not m.primitive:
                    return None
                fixed = 1
                refs: list[int] = []
                for d in m.dims:
                    if isinstance(d, int):
                        fixed *= d
                        if fixed > 1 << 31:
                            return None
                    else:
                        if d not in slot_of:
                            return None
                        refs.append(slot_of[d])
                if len(refs) > 2:
                    return None
                j = len(ops)
                cat = PRIMITIVES[m.type][1]
                if not refs:
                    ops.append((OP_FIXED, cat, fixed, -1, -1))
                    fields.append((m.name, "fixed", j, m.type, tuple(m.dims)))
                else:
                    ops.append((OP_COUNTED, cat, fixed, refs[0], refs[1] if len(refs) > 1 else -1))
                    fields.append((m.name, "ragged", j, m.type, tuple(m.dims), tuple(slot_of.get(d, -1) if isinstance(d, str) else -1 for d in m.dims)))
        return Node(tmpl, fields)

    root = flatten(template, 0)
    if root is None or not ops:
        return None
    arr = np.array(ops, dtype=np.int64)
    min_tokens = int(sum(c for t, _, c, _, _ in ops if t != OP_COUNTED))
    offsets = np.concatenate([[0], np.cumsum(arr[:, 2])[:-1]]).astype(np.int64)
    cats = {c for _, c, _, _, _ in ops}
    uniform = next(iter(cats)) if len(cats) == 1 and all(t != OP_COUNTED for t, *_ in ops) and 2 not in cats and min_tokens > 0 else -1
    prims = set(_leaf_prims(root))
    uprim = next(iter(prims)) if uniform >= 0 and len(prims) == 1 else None
    counted = _counted_shape(root, ops)
    return Layout(arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy(), arr[:, 3].copy(), arr[:, 4].copy(), root, max(min_tokens, 0), offsets, int(uniform), uprim, counted)


def _counted_shape(root: Node, ops: list) -> str | None:
    """The element type of the last op when the layout is DWORD scalars then one array sized by
    one of them (``MeshFace``, ``TimedFloatKeys``: :func:`walk_counted`), else ``None``."""
    leaves: list = []

    def collect(node: Node) -> None:
        for f in node.fields:
            if f[1] == "struct":
                collect(f[2])
            else:
                leaves.append(f)

    collect(root)
    if len(ops) < 2 or len(leaves) != len(ops):
        return None
    *head, last = leaves
    if any(f[1] != "scalar" or f[3] != "DWORD" for f in head) or last[1] != "ragged" or len(last[4]) != 1:
        return None
    ty, _, count, ref1, ref2 = ops[-1]
    if ty != OP_COUNTED or count != 1 or ref2 != -1 or last[3] not in ("DWORD", "FLOAT", "DOUBLE"):
        return None
    return last[3]


def _leaf_prims(node: Node) -> list[str]:
    out: list[str] = []
    for f in node.fields:
        if f[1] == "struct":
            out += _leaf_prims(f[2])
        else:
            out.append(f[3])
    return out


@njit(cache=True, nogil=True)
def walk(kind, sep, num, t0, n, op_type, op_cat, op_count, op_ref1, op_ref2):  # pragma: no cover - compiled
    """Run the element program ``n`` times from token ``t0``.

    Returns ``(pos, cnt, t_end, err, err_tok, err_elem, err_op)``; ``err`` is 0 (ok), 1 (wrong
    token type), 2 (bad or missing separator), 3 (a count runs past the data), 4 (negative count).
    """
    nops = op_type.shape[0]
    ntok = kind.shape[0]
    pos = np.empty((n, nops), np.int64)
    cnt = np.empty((n, nops), np.int64)
    t = t0
    for e in range(n):
        for j in range(nops):
            ty = op_type[j]
            c = op_count[j]
            if ty == 2:
                v1 = num[pos[e, op_ref1[j]]]
                if v1 < 0:
                    return pos, cnt, t, 4, pos[e, op_ref1[j]], e, j
                if v1 > 4294967295.0:
                    return pos, cnt, t, 3, t, e, j
                c = c * np.int64(v1)
                if c > ntok:
                    return pos, cnt, t, 3, t, e, j
                if op_ref2[j] >= 0:
                    v2 = num[pos[e, op_ref2[j]]]
                    if v2 < 0:
                        return pos, cnt, t, 4, pos[e, op_ref2[j]], e, j
                    if v2 > 4294967295.0:
                        return pos, cnt, t, 3, t, e, j
                    c = c * np.int64(v2)
            if c < 0 or c > ntok - t:
                return pos, cnt, t, 3, t, e, j
            pos[e, j] = t
            cnt[e, j] = c
            cat = op_cat[j]
            for q in range(t, t + c):
                k = kind[q]
                if cat == 0:
                    ok = k == INT
                elif cat == 1:
                    ok = k == INT or k == FLOAT
                else:
                    ok = k == STRING
                if not ok:
                    return pos, cnt, t, 1, q, e, j
                s = sep[q]
                if s != 1 and s != 2:
                    return pos, cnt, t, 2, q, e, j
            t += c
    return pos, cnt, t, 0, 0, 0, 0


@njit(cache=True, nogil=True)
def take_run(kind, sep, num, t0, cat, lo, hi, out):  # pragma: no cover - compiled
    """Check and convert ``len(out)`` tokens from ``t0`` in one pass: each must be of category
    ``cat`` (0 integer, 1 number) with a valid separator and a value in ``lo..hi``; the values go
    to ``out`` (its dtype: uint32, float32 or float64). Returns -1, or the index of the first bad
    token (the caller then lets the slower checks name the problem)."""
    n = out.shape[0]
    kv, sv, nv = kind[t0 : t0 + n], sep[t0 : t0 + n], num[t0 : t0 + n]  # views indexed from 0: no
    for i in range(n):  # negative-index wraparound in the loop (2x faster, measured)
        k = kv[i]
        s = sv[i]
        v = nv[i]
        if cat == 0:
            ok = k == INT and lo <= v <= hi
        else:
            ok = k == INT or k == FLOAT
        if not ok or (s != 1 and s != 2):
            return i
        out[i] = v
    return -1


@njit(cache=True, nogil=True)
def walk_counted(kind, sep, num, t0, ref, cat, scal, offsets, flat):  # pragma: no cover - compiled
    """Elements of ``k`` DWORD scalars then one array sized by scalar ``ref`` (``MeshFace``,
    ``TimedFloatKeys``) in one pass: the scalars into ``scal (k, n)``, where each element's array
    starts into ``offsets (n + 1)``, the arrays' values (integers if ``cat`` is 0, numbers if 1) into ``flat`` (at least
    as long as the tokens left). Returns ``(t_end, total)``, ``(-2, 0)`` when ``flat`` is too short,
    or ``(-1, 0)`` at the first problem (the caller then lets the general walker name it)."""
    ntok = kind.shape[0]
    k = scal.shape[0]
    t = t0
    w = 0
    offsets[0] = 0
    for e in range(scal.shape[1]):
        if t + k > ntok:
            return -1, 0
        for j in range(k):
            v = num[t]
            s = sep[t]
            if kind[t] != INT or not (0.0 <= v <= 4294967295.0) or (s != 1 and s != 2):
                return -1, 0
            scal[j, e] = v
            t += 1
        c = np.int64(scal[ref, e])
        if c > ntok - t:
            return -1, 0
        if w + c > flat.shape[0]:
            return -2, 0
        for q in range(t, t + c):
            v = num[q]
            s = sep[q]
            kq = kind[q]
            if cat == 0:
                ok = kq == INT and 0.0 <= v <= 4294967295.0
            else:
                ok = kq == INT or kq == FLOAT
            if not ok or (s != 1 and s != 2):
                return -1, 0
            flat[w] = v
            w += 1
        offsets[e + 1] = w
        t += c
    return t, w


#: output dtypes :func:`take_run` is used for (one compiled specialisation each)
TAKE_DTYPES = {"DWORD": np.dtype(np.uint32), "FLOAT32": np.dtype(np.float32), "FLOAT64": np.dtype(np.float64)}


def int_range(prim: str) -> tuple[int, int]:
    return INT_RANGES[prim]


@njit(cache=True, nogil=True)
def gather(num, pos, cnt, op_type, op_cat):  # pragma: no cover - compiled
    """All numeric values of a walked struct array in one pass, op by op.

    Returns ``(out, seg_start, offsets, vmin, vmax)``: op ``j``'s values for all elements are
    ``out[seg_start[j]:seg_start[j+1]]`` (element-major), ``offsets[j]`` the per-element offsets
    into that segment (``n + 1`` of them), ``vmin``/``vmax`` its range. String ops get no values.
    """
    n = pos.shape[0]
    nops = op_type.shape[0]
    seg_start = np.zeros(nops + 1, np.int64)
    for j in range(nops):
        tot = 0
        if op_cat[j] != 2:
            for e in range(n):
                tot += cnt[e, j]
        seg_start[j + 1] = seg_start[j] + tot
    out = np.empty(seg_start[nops], np.float64)
    offsets = np.zeros((nops, n + 1), np.int64)
    vmin = np.full(nops, np.inf)
    vmax = np.full(nops, -np.inf)
    for j in range(nops):
        if op_cat[j] == 2:
            continue
        w = seg_start[j]
        lo = np.inf
        hi = -np.inf
        for e in range(n):
            p = pos[e, j]
            c = cnt[e, j]
            for q in range(c):
                v = num[p + q]
                out[w] = v
                if v < lo:
                    lo = v
                if v > hi:
                    hi = v
                w += 1
            offsets[j, e + 1] = offsets[j, e] + c
        vmin[j] = lo
        vmax[j] = hi
    return out, seg_start, offsets, vmin, vmax
