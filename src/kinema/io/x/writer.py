"""Writing .X files: text, binary and MSZIP-compressed, 32- or 64-bit floats.

Objects are first flattened into a stream of leaf values (integers, floats, strings), each with
the separator run that follows it in text form (``;`` after a member, ``,`` between array
elements, an extra ``;`` closing an array or a nested template). The text writer formats the
values in bulk and interleaves the separators; the binary writer merges runs of integers and of
floats into ``INTEGER_LIST``/``FLOAT_LIST`` tokens (which need no separators) and writes strings
with their terminator token. Both are read back by :func:`kinema.io.x.read` to the same values:
floats are written with the fewest digits that give back the same 32- or 64-bit value.

Which templates are written: for an :class:`XFile`, the templates it declared (in order) plus
any custom template its objects use; for a list of objects, every template they use that is not
in the DirectX retained-mode set every loader registers (so custom templates, and the DX9 skin
and extension templates, are declared); or exactly the names passed as ``templates``.
Dependencies (member types) are declared before the templates that use them.
"""

from __future__ import annotations

import struct
import uuid
from os import PathLike
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ...errors import XFileError
from . import mszip
from .header import Header
from .objects import XFile, XObject, XReference
from .templates import PRIMITIVES, Template, TemplateRegistry, guid_to_text, standard_names
from .tokens import KEYWORD_CODES
from .values import Ragged, StructArray

__all__ = ["write", "format_floats", "RM_TEMPLATES"]

#: templates of D3DRM_XTEMPLATES (registered by every D3DX loader): not re-declared by default
RM_TEMPLATES = frozenset(
    "Header Vector Coords2d Quaternion Matrix4x4 ColorRGBA ColorRGB IndexedColor Boolean Boolean2d MaterialWrap "
    "TextureFilename Material MeshFace MeshFaceWraps MeshTextureCoords MeshMaterialList MeshNormals MeshVertexColors "
    "Mesh FrameTransformMatrix Frame FloatKeys TimedFloatKeys AnimationKey AnimationOptions Animation AnimationSet "
    "Url ProgressiveMesh Guid StringProperty PropertyBag ExternalVisual RightHanded".split()
)

_BAD_NAME = set(range(33)) | set(b'{}[]();,"<>#')

# separator codes: bits 0-5 = number of ';', bit 6 = a ',' ends the run, bit 7 = newline after
_SEMI1 = 1
_COMMA = 64
_NL = 128


def _sep_text(code: int) -> str:
    return ";" * (code & 63) + ("," if code & _COMMA else "")


_SEP_TEXT = [_sep_text(c) for c in range(256)]


# ----- float formatting ----------------------------------------------------------------------------
def _special(v: float) -> str:
    if v != v:
        return "1.#QNAN0"
    return "1.#INF00" if v > 0 else "-1.#INF00"


def format_floats(values: np.ndarray, float_size: int) -> list[str]:
    """Decimal strings (no exponent) that read back to exactly ``values`` at ``float_size`` bits."""
    a = np.asarray(values, dtype=np.float32 if float_size == 32 else np.float64).reshape(-1)
    n = len(a)
    if n == 0:
        return []
    lst = a.tolist()
    strs = (("%.6f\n" * n) % tuple(lst)).split("\n")[:-1]
    finite = np.isfinite(a)
    if not finite.all():
        for i in np.flatnonzero(~finite):
            strs[int(i)] = _special(float(a[i]))
        fin = finite
    else:
        fin = None
    back = np.array(strs if fin is None else [s if f else "0" for s, f in zip(strs, finite)], dtype=np.float64)
    if float_size == 32:
        back = back.astype(np.float32)
    bad = back != a
    if fin is not None:
        bad &= fin
    if bad.any():
        for i in np.flatnonzero(bad):
            strs[int(i)] = _exact(a[i], float_size)
    return strs


def _exact(v: Any, float_size: int) -> str:
    s = np.format_float_positional(v, unique=True, trim="-")
    target = np.float32(v) if float_size == 32 else float(v)
    conv = (lambda t: np.float32(float(t))) if float_size == 32 else float
    if conv(s) == target:
        return s
    for prec in range(6, 80):
        s = np.format_float_positional(v, unique=False, precision=prec, trim="-")
        if conv(s) == target:
            return s
    return repr(float(v))  # unreachable for finite values


# ----- the value stream ------------------------------------------------------------------------------
_CAT = {"i": 0, "f": 1, "d": 2, "s": 3}


class _Stream:
    """Leaf values with their separators, in chunks ``(vals, cats, seps, strings, indent)``.

    ``vals`` float64 (integers are exact up to 2**53), ``cats`` uint8 (0 integer, 1 FLOAT,
    2 DOUBLE, 3 string -- whose text is ``strings[position]``), ``seps`` uint8 codes.
    A ``None`` chunk is a barrier (an object's ``{``): separators never reach back past it.
    """

    def __init__(self) -> None:
        self.chunks: list[Any] = []
        self.indent = ""
        self._v: list[float] = []
        self._c: list[int] = []
        self._s: list[int] = []
        self._str: dict[int, str] = {}

    def _flush(self) -> None:
        if self._v:
            self.chunks.append((np.array(self._v, np.float64), np.array(self._c, np.uint8), np.array(self._s, np.uint8), self._str or None, self.indent))
            self._v, self._c, self._s, self._str = [], [], [], {}

    def finish(self) -> list[Any]:
        self._flush()
        return self.chunks

    def begin_object(self) -> None:
        self._flush()
        self.chunks.append(None)

    def scalar(self, cat: str, v: Any, sep: int = _SEMI1) -> None:
        c = _CAT[cat]
        if c == 3:
            self._str[len(self._v)] = v
            v = 0.0
        self._v.append(v)
        self._c.append(c)
        self._s.append(sep)

    def array(self, cat: str, values: Any, seps: np.ndarray) -> None:
        n = len(values)
        if n:
            self.mixed(np.asarray(values, dtype=np.float64), np.full(n, _CAT[cat], np.uint8), seps, None)

    def mixed(self, vals: np.ndarray, cats: np.ndarray, seps: np.ndarray, strings: dict[int, str] | None) -> None:
        if len(vals):
            self._flush()
            self.chunks.append((vals, cats, seps, strings, self.indent))

    def sep(self, code: int) -> None:
        """Append ';' (code 1) or ',' (64) (or the newline flag) to the last value's separator run."""
        if self._v:
            seps: Any = self._s
        else:
            if not self.chunks or self.chunks[-1] is None:
                return
            seps = self.chunks[-1][2]
        cur = int(seps[-1])
        if code & _NL:
            cur |= _NL
        if code & _COMMA:
            cur |= _COMMA
        elif code & 63 and not cur & _COMMA:
            cur = (cur & ~63) | min((cur & 63) + (code & 63), 63)
        seps[-1] = cur


def _array_seps(n: int, newline_every: int = 0) -> np.ndarray:
    seps = np.full(n, _COMMA, np.uint8)
    if newline_every:
        seps[newline_every - 1 :: newline_every] |= _NL
    if n:
        seps[-1] = 0
    return seps


class _Flattener:
    def __init__(self, registry: TemplateRegistry, float_size: int) -> None:
        self.reg = registry
        self.float_size = float_size
        self.out = _Stream()

    def member_template(self, m_type: str, owner: Template) -> Template:
        home = owner._cache.get("registry")
        t = home.member_type(m_type) if home is not None else None
        if t is None:
            t = self.reg.member_type(m_type)
        if t is None:
            raise XFileError(f"cannot write {owner.name}: unknown member type {m_type}")
        return t

    def cat(self, prim: str) -> str:
        c = PRIMITIVES[prim][1]
        return "i" if c == 0 else ("s" if c == 2 else ("f" if prim == "FLOAT" else "d"))

    def struct(self, tmpl: Template, values: Any, top: bool = False) -> None:
        if not isinstance(values, dict):
            if isinstance(values, (np.ndarray, list, tuple)):
                values = self.dict_from_sequence(tmpl, values)
            else:
                raise XFileError(f"cannot write {tmpl.name}: value {values!r} is not a dict of members")
        for m in tmpl.members:
            if m.name not in values:
                raise XFileError(f"cannot write {tmpl.name}: member {m.name!r} missing")
            v = values[m.name]
            if not m.dims:
                if m.primitive:
                    self.scalar(m.type, v, tmpl, m.name)
                else:
                    self.struct(self.member_template(m.type, tmpl), v)
                    self.out.sep(_SEMI1)
            else:
                count = self.count(tmpl, m, values)
                self.array(tmpl, m, v, count)
            if top:
                self.out.sep(_NL)

    def dict_from_sequence(self, tmpl: Template, seq: Any) -> dict:
        """A flat numeric struct given as a sequence of numbers (``Vector`` as ``(x, y, z)``)."""
        flat = list(np.asarray(seq, dtype=object).reshape(-1))
        out: dict = {}
        pos = 0

        def fill(t: Template, d: dict) -> None:
            nonlocal pos
            for m in t.members:
                if m.dims:
                    if not all(isinstance(x, int) for x in m.dims):
                        raise XFileError(f"cannot write {t.name} from a plain sequence (variable-size member {m.name})")
                    c = int(np.prod(m.dims))
                    d[m.name] = np.asarray(flat[pos : pos + c])
                    pos += c
                elif m.primitive:
                    d[m.name] = flat[pos]
                    pos += 1
                else:
                    sub: dict = {}
                    fill(self.member_template(m.type, t), sub)
                    d[m.name] = sub

        fill(tmpl, out)
        if pos != len(flat):
            raise XFileError(f"cannot write {tmpl.name}: {len(flat)} values given, the template holds {pos}")
        return out

    def count(self, tmpl: Template, m: Any, values: dict) -> int:
        c = 1
        for d in m.dims:
            if isinstance(d, int):
                c *= d
            else:
                c *= int(values[d])
        return c

    def scalar(self, prim: str, v: Any, tmpl: Template, name: str) -> None:
        cat = self.cat(prim)
        if cat == "s":
            if not isinstance(v, str):
                raise XFileError(f"cannot write {tmpl.name}.{name}: expected a string, got {type(v).__name__}")
            self.out.scalar("s", v)
        elif cat == "i":
            if isinstance(v, (float, np.floating)) and float(v) != int(v):
                raise XFileError(f"cannot write {tmpl.name}.{name}: {v!r} is not an integer")
            self.out.scalar("i", int(v))
        else:
            self.out.scalar(cat, float(v))

    def array(self, tmpl: Template, m: Any, v: Any, count: int) -> None:
        where = f"{tmpl.name}.{m.name}"
        if m.primitive:
            cat = self.cat(m.type)
            if cat == "s":
                items = [str(x) for x in np.asarray(v, dtype=object).reshape(-1)]
                if len(items) != count:
                    raise XFileError(f"cannot write {where}: {len(items)} strings for a count of {count}")
                for i, s in enumerate(items):
                    self.out.scalar("s", s, _COMMA if i < count - 1 else 0)
            else:
                arr = np.asarray(v).reshape(-1)
                if len(arr) != count:
                    raise XFileError(f"cannot write {where}: {len(arr)} values for a count of {count}")
                if cat == "i" and arr.dtype.kind == "f" and not np.all(arr == np.round(arr)):
                    raise XFileError(f"cannot write {where}: non-integer values")
                self.out.array(cat, arr, _array_seps(count, 16 if count > 16 else 0))
            self.out.sep(_SEMI1)
            return
        sub = self.member_template(m.type, tmpl)
        n = len(v)
        if n != count:
            raise XFileError(f"cannot write {where}: {n} elements for a count of {count}")
        if n == 0:
            return
        if self.bulk(sub, v, n):
            self.out.sep(_SEMI1)
            return
        for i in range(n):
            self.struct(sub, v[i])
            if i < n - 1:
                self.out.sep(_COMMA | _NL)
        self.out.sep(_SEMI1)

    # ----- arrays of structs in bulk -----
    def leaves(self, tmpl: Template, v: Any, n: int, out: list, ends: list | None = None) -> bool:
        """Leaf columns ``(cat, flat values, lengths (n,), is_array)`` of an element template.

        ``ends`` collects the index of the last leaf of every nested template member (D3DX
        closes a nested template with an extra ``;``: ``time; 16; values;;,``)."""
        if isinstance(v, np.ndarray) and v.dtype != object:
            cats = _flat_numeric(tmpl, self.reg)
            if cats is None:
                return False
            a = v.reshape(n, -1)
            if a.shape[1] != len(cats):
                raise XFileError(f"cannot write {tmpl.name} elements from an array of {a.shape[1]} columns (the template holds {len(cats)} values)")
            base = len(out)
            for j, c in enumerate(cats):
                out.append((c, a[:, j].astype(np.float64), np.ones(n, np.int64), False))
            if ends is not None:
                ends.extend(base + e for e in _flat_ends(tmpl, self.reg))
            return True
        if not isinstance(v, StructArray):
            return False
        for m in tmpl.members:
            col = v.columns.get(m.name)
            if col is None:
                raise XFileError(f"cannot write {tmpl.name}: member {m.name!r} missing")
            if m.primitive:
                cat = self.cat(m.type)
                if not m.dims:
                    if cat == "s":
                        out.append(("s", list(col), np.ones(n, np.int64), False))
                    else:
                        out.append((cat, np.asarray(col, dtype=np.float64).reshape(n), np.ones(n, np.int64), False))
                elif isinstance(col, Ragged):
                    out.append((cat, np.asarray(col.flat, dtype=np.float64) if cat != "s" else list(col.flat), col.counts.astype(np.int64), True))
                elif isinstance(col, np.ndarray) and col.dtype != object and cat != "s":
                    a = col.reshape(n, -1)
                    out.append((cat, a.reshape(-1).astype(np.float64), np.full(n, a.shape[1], np.int64), True))
                else:
                    rows = [list(np.asarray(r, dtype=object).reshape(-1)) for r in col]
                    flat = [x for r in rows for x in r]
                    out.append((cat, flat if cat == "s" else np.asarray(flat, dtype=np.float64), np.array([len(r) for r in rows], np.int64), True))
            else:
                if m.dims:
                    return False
                if not self.leaves(self.member_template(m.type, tmpl), col, n, out, ends):
                    return False
                if ends is not None and out:
                    ends.append(len(out) - 1)
        return True

    def bulk(self, tmpl: Template, v: Any, n: int) -> bool:
        cols: list = []
        ends: list[int] = []
        if not self.leaves(tmpl, v, n, cols, ends) or not cols:
            return False
        lengths = np.stack([c[2] for c in cols], axis=1)  # (n, leaves)
        elem_len = lengths.sum(axis=1)
        if np.any(elem_len == 0):
            return False
        elem_start = np.zeros(n, np.int64)
        np.cumsum(elem_len[:-1], out=elem_start[1:])
        leaf_start = elem_start[:, None] + np.concatenate([np.zeros((n, 1), np.int64), np.cumsum(lengths, axis=1)[:, :-1]], axis=1)
        total = int(elem_len.sum())
        vals = np.zeros(total, np.float64)
        cats = np.empty(total, np.uint8)
        seps = np.full(total, _SEMI1, np.uint8)
        strings: dict[int, str] | None = None
        for j, (cat, values, lens, is_array) in enumerate(cols):
            st = leaf_start[:, j]
            if not is_array:
                pos = st
            else:
                cnt = lens
                tot = int(cnt.sum())
                offs = np.zeros(n, np.int64)
                np.cumsum(cnt[:-1], out=offs[1:])
                pos = np.repeat(st - offs, cnt) + np.arange(tot, dtype=np.int64)
            cats[pos] = _CAT[cat]
            if cat == "s":
                strings = strings or {}
                for p, s in zip(pos.tolist(), values):
                    strings[p] = str(s)
            else:
                vals[pos] = values
            if is_array:
                seps[pos] = _COMMA
                nz = lens > 0
                seps[(st + lens - 1)[nz]] = _SEMI1
        for e in ends:  # nested templates end with an extra ';' on their last value
            p = leaf_start[:, e] + lengths[:, e] - 1
            p = p[p >= elem_start]
            seps[p] = np.minimum(seps[p] + 1, 63)
        last = elem_start + elem_len - 1
        seps[last[:-1]] |= _COMMA | _NL
        self.out.mixed(vals, cats, seps, strings)
        return True


def _flat_numeric(tmpl: Template, reg: TemplateRegistry, depth: int = 0) -> list[str] | None:
    """Leaf categories of a fixed-size, all-numeric template (``Vector``: f, f, f), or None."""
    if depth > 16:
        return None
    out: list[str] = []
    for m in tmpl.members:
        if m.primitive:
            c = PRIMITIVES[m.type][1]
            if c == 2:
                return None
            cat = "i" if c == 0 else ("f" if m.type == "FLOAT" else "d")
            if m.dims:
                if not all(isinstance(d, int) for d in m.dims):
                    return None
                out += [cat] * int(np.prod(m.dims))
            else:
                out.append(cat)
        else:
            if m.dims:
                return None
            home = tmpl._cache.get("registry")
            sub = (home.member_type(m.type) if home is not None else None) or reg.member_type(m.type)
            if sub is None:
                return None
            inner = _flat_numeric(sub, reg, depth + 1)
            if inner is None:
                return None
            out += inner
    return out


def _flat_ends(tmpl: Template, reg: TemplateRegistry, start: int = 0, depth: int = 0) -> list[int]:
    """Leaf indices (within a flat numeric template) where nested template members end."""
    ends: list[int] = []
    pos = start
    for m in tmpl.members:
        if m.primitive:
            pos += int(np.prod(m.dims)) if m.dims else 1
        elif depth < 16:
            home = tmpl._cache.get("registry")
            sub = (home.member_type(m.type) if home is not None else None) or reg.member_type(m.type)
            cats = _flat_numeric(sub, reg) if sub is not None else None
            if sub is None or cats is None:
                return ends
            ends += _flat_ends(sub, reg, pos, depth + 1)
            pos += len(cats)
            ends.append(pos - 1)
    return ends


# ----- templates to declare ------------------------------------------------------------------------
def _used_templates(objects: Sequence[XObject]) -> list[Template]:
    seen: dict[int, Template] = {}
    order: list[Template] = []
    stack = list(objects)
    while stack:
        o = stack.pop(0)
        if isinstance(o, XReference):
            continue
        t = o.template
        if id(t) not in seen:
            seen[id(t)] = t
            order.append(t)
        stack[0:0] = [c for c in o.children if isinstance(c, XObject)]
    return order


def _with_dependencies(names: list[Template], reg: TemplateRegistry, declare_standard: bool) -> list[Template]:
    std = set(standard_names())
    out: list[Template] = []
    done: set[str] = set()

    def visit(t: Template, depth: int = 0) -> None:
        if t.name in done or depth > 64:
            return
        done.add(t.name)
        for m in t.members:
            if not m.primitive:
                home = t._cache.get("registry")
                dep = (home.member_type(m.type) if home is not None else None) or reg.member_type(m.type)
                if dep is not None and (declare_standard or dep.name not in std or not _is_standard_definition(dep)):
                    visit(dep, depth + 1)
        out.append(t)

    for t in names:
        visit(t)
    return out


def _is_standard_definition(t: Template) -> bool:
    from .templates import _standard_base

    s = _standard_base().local(t.name)
    return s is not None and s.same_definition(t)


# ----- text output ------------------------------------------------------------------------------------
def _check_name(name: str, what: str) -> str:
    b = name.encode("utf-8", "surrogateescape")
    if not b or any(c in _BAD_NAME for c in b) or b"//" in b:
        raise XFileError(f"cannot write {what} name {name!r}: names may not contain spaces or any of {{}}[]();,\"<>#")
    if name.lstrip("+-").replace(".", "", 1).isdigit() or name == "...":
        raise XFileError(f"cannot write {what} name {name!r}: it would read back as a number")
    return name


def _check_template(t: Template) -> Template:
    _check_name(t.name, "template")
    for m in t.members:
        _check_name(m.name, "member")
        if not m.primitive:
            _check_name(m.type, "member type")
    for n, _ in t.allowed:
        _check_name(n, "restriction")
    return t


def _text_templates(templates: list[Template]) -> str:
    return "".join(_check_template(t).text() + "\n\n" for t in templates)


def _text_chunks(chunks: list[Any], float_size: int) -> Iterable[str]:
    for chunk in chunks:
        if chunk is None:
            continue
        vals, cats, seps, strings, indent = chunk
        n = len(vals)
        strs: list[str] = [""] * n
        for c in np.unique(cats).tolist():
            idx = np.flatnonzero(cats == c) if len(np.unique(cats)) > 1 else np.arange(n)
            if c == 0:
                k = len(idx)
                got = (("%d\n" * k) % tuple(vals[idx].astype(np.int64).tolist())).split("\n")[:-1]
            elif c == 1 or c == 2:
                got = format_floats(vals[idx], float_size if c == 1 else 64)
            else:
                got = []
                for i in idx.tolist():
                    s = strings[i]
                    if '"' in s:
                        raise XFileError(f"cannot write the string {s!r}: .X strings cannot contain '\"'")
                    got.append(f'"{s}"')
            for i, g in zip(idx.tolist(), got):
                strs[i] = g
        nl = "\n" + indent
        sep_text = [_SEP_TEXT[c & 127] + (nl if c & _NL else "") for c in range(256)]
        yield "".join([s + sep_text[c] for s, c in zip(strs, seps.tolist())])


def _write_text_object(obj: XObject, fl: _Flattener, parts: list[str], depth: int) -> None:
    ind = " " * depth
    head = _check_name(obj.template.name, "template") + (" " + _check_name(obj.name, "object") if obj.name else "")
    parts.append(f"{ind}{head} {{\n")
    if obj.instance_guid is not None:
        parts.append(f"{ind} <{guid_to_text(obj.instance_guid)}>\n")
    if obj.template.members:
        fl.out = _Stream()
        fl.out.indent = ind + " "
        fl.out.begin_object()
        fl.struct(obj.template, obj.values, top=True)
        body = "".join(_text_chunks(fl.out.finish(), fl.float_size))
        parts.append(ind + " " + body.rstrip(" ") + ("" if body.endswith("\n") or not body else "\n"))
    for c in obj.children:
        if isinstance(c, XReference):
            parts.append(f"{ind} {_ref_text(c)}\n")
        else:
            _write_text_object(c, fl, parts, depth + 1)
    parts.append(f"{ind}}}\n")


def _ref_text(r: XReference) -> str:
    name = r.name if r.name is not None else (r.target.name if r.target is not None else None)
    inner = []
    if name:
        inner.append(_check_name(name, "reference"))
    if r.instance_guid is not None:
        inner.append(f"<{guid_to_text(r.instance_guid)}>")
    if not inner:
        raise XFileError("cannot write a reference without a name or GUID")
    return "{ " + " ".join(inner) + " }"


# ----- binary output -----------------------------------------------------------------------------------
def _b_name(s: str) -> bytes:
    b = s.encode("utf-8", "surrogateescape")
    return struct.pack("<HI", 1, len(b)) + b


def _b_guid(g: uuid.UUID) -> bytes:
    return struct.pack("<H", 5) + g.bytes_le


def _b_tok(code: int) -> bytes:
    return struct.pack("<H", code)


def _binary_templates(templates: list[Template]) -> bytes:
    out = bytearray()
    for t in templates:
        out += _b_tok(31) + _b_name(t.name) + _b_tok(10)
        if t.guid is not None:
            out += _b_guid(t.guid)
        for m in t.members:
            if m.is_array:
                out += _b_tok(52)
            code = KEYWORD_CODES.get(m.type.upper()) if m.primitive else None
            out += _b_tok(code) if code is not None else _b_name(m.type)
            out += _b_name(m.name)
            for d in m.dims:
                out += _b_tok(14) + (struct.pack("<HI", 3, d) if isinstance(d, int) else _b_name(d)) + _b_tok(15)
            out += _b_tok(20)
        if t.restriction == "open":
            out += _b_tok(14) + _b_tok(18) * 3 + _b_tok(15)
        elif t.restriction == "restricted":
            out += _b_tok(14)
            for i, (n, g) in enumerate(t.allowed):
                out += _b_name(n)
                if g is not None:
                    out += _b_guid(g)
                if i < len(t.allowed) - 1:
                    out += _b_tok(19)
            out += _b_tok(15)
        out += _b_tok(11)
    return bytes(out)


def _binary_chunks(chunks: list[Any], float_size: int, out: bytearray) -> None:
    fdt = "<f4" if float_size == 32 else "<f8"
    pend: list[np.ndarray] = []
    pend_int: bool | None = None

    def flush() -> None:
        nonlocal pend, pend_int
        if not pend:
            return
        arr = np.concatenate(pend) if len(pend) > 1 else pend[0]
        if pend_int:
            if len(arr) and (arr.min() < -(2**31) or arr.max() > 0xFFFFFFFF):
                raise XFileError("cannot write an integer outside 32 bits")
            out.extend(struct.pack("<HI", 6, len(arr)))
            out.extend((arr.astype(np.int64) & 0xFFFFFFFF).astype("<u4").tobytes())
        else:
            out.extend(struct.pack("<HI", 7, len(arr)))
            out.extend(arr.astype(fdt).tobytes())
        pend, pend_int = [], None

    for chunk in chunks:
        if chunk is None:
            continue
        vals, cats, seps, strings, _ = chunk
        kind = np.where(cats == 0, 0, np.where(cats == 3, 2, 1))
        bounds = np.flatnonzero(np.diff(kind)) + 1
        starts = np.concatenate([[0], bounds]).tolist()
        ends = np.concatenate([bounds, [len(vals)]]).tolist()
        for a, b in zip(starts, ends):
            k = int(kind[a])
            if k == 2:
                flush()
                for i in range(a, b):
                    bs = strings[i].encode("utf-8", "surrogateescape")
                    c = int(seps[i])
                    out.extend(struct.pack("<HI", 2, len(bs)) + bs)
                    out.extend(_b_tok(19 if c & _COMMA and not c & 63 else 20))
                continue
            is_int = k == 0
            if pend_int is not None and pend_int != is_int:
                flush()
            pend_int = is_int
            pend.append(vals[a:b])
    flush()


def _write_binary_object(obj: XObject, fl: _Flattener, out: bytearray) -> None:
    out += _b_name(obj.template.name)
    if obj.name:
        out += _b_name(obj.name)
    out += _b_tok(10)
    if obj.instance_guid is not None:
        out += _b_guid(obj.instance_guid)
    if obj.template.members:
        fl.out = _Stream()
        fl.out.begin_object()
        fl.struct(obj.template, obj.values)
        _binary_chunks(fl.out.finish(), fl.float_size, out)
    for c in obj.children:
        if isinstance(c, XReference):
            name = c.name if c.name is not None else (c.target.name if c.target is not None else None)
            out += _b_tok(10)
            if name:
                out += _b_name(name)
            if c.instance_guid is not None:
                out += _b_guid(c.instance_guid)
            out += _b_tok(11)
        else:
            _write_binary_object(c, fl, out)
    out += _b_tok(11)


# ----- entry point -----------------------------------------------------------------------------------------
def write(
    objects: "XFile | XObject | Sequence[XObject]",
    path: "str | PathLike[str] | None" = None,
    *,
    format: str = "txt",
    float_size: int = 32,
    templates: "TemplateRegistry | Iterable[str | Template] | None" = None,
    version: tuple[int, int] | None = None,
) -> bytes | None:
    """Write objects as an .X file; returns the bytes when ``path`` is ``None``.

    ``format``: ``"txt"``, ``"bin"``, ``"tzip"`` or ``"bzip"``; ``float_size``: 32 or 64.
    ``templates``: a :class:`TemplateRegistry` to resolve member types of custom templates
    (for objects built by hand), or template names (or :class:`Template` s) to declare, in
    order, instead of the default choice (see the module docstring).
    """
    if format not in ("txt", "bin", "tzip", "bzip"):
        raise XFileError(f"unknown .X format {format!r}", expected="'txt', 'bin', 'tzip' or 'bzip'")
    if float_size not in (32, 64):
        raise XFileError(f"unsupported float size {float_size}", expected="32 or 64")
    if isinstance(objects, XFile):
        xf = objects
        objs = list(xf.objects)
        reg = xf.templates
        declared = [reg.get(n) for n in xf.declared_templates]
        decl = [t for t in declared if t is not None]
        if version is None:
            version = xf.version
    else:
        objs = [objects] if isinstance(objects, XObject) else list(objects)
        decl = []
        reg = None
    if version is None:
        version = (3, 3)
    used = _used_templates(objs)
    if reg is None:
        reg = TemplateRegistry.standard().child()
        for t in used:
            if reg.exact(t.name) is not t:
                reg.add(t)
        # member types of used templates that are not registered (user templates)
    if isinstance(templates, TemplateRegistry):
        lookup = templates.child()
        for t in used:
            if lookup.exact(t.name) is not t:
                lookup.add(t)
        reg = lookup
        templates = None
    if templates is not None:
        chosen = []
        for t in templates:
            tt = t if isinstance(t, Template) else reg.get(t)
            if tt is None:
                raise XFileError(f"cannot declare unknown template {t!r}")
            chosen.append(tt)
        to_declare = _with_dependencies(chosen, reg, declare_standard=True)
    else:
        names = {t.name for t in decl}
        extra = [t for t in used if t.name not in names and (t.name not in RM_TEMPLATES or not _is_standard_definition(t))]
        to_declare = _with_dependencies(decl + extra, reg, declare_standard=False)
    binary = format in ("bin", "bzip")
    header = Header(version, format, float_size).to_bytes()
    fl = _Flattener(reg, float_size)
    if binary:
        body = bytearray(_binary_templates(to_declare))
        for o in objs:
            _write_binary_object(o, fl, body)
        data = header + bytes(body)
    else:
        parts = ["\n", _text_templates(to_declare)]
        for o in objs:
            _write_text_object(o, fl, parts, 0)
            parts.append("\n")
        data = header + "".join(parts).encode("utf-8", "surrogateescape")
    if format in ("tzip", "bzip"):
        data = mszip.compress(data)
    if path is None:
        return data
    Path(path).write_bytes(data)
    return None
