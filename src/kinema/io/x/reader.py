"""Reading .X files: bytes -> tokens -> templates and the data-object tree.

The parser is driven by templates: each member is read as its type says, arrays in bulk
(NumPy slices of the token arrays for primitive arrays, the compiled walker of
:mod:`.layout` for arrays of structs). Separators follow the Wine/D3DX rule (see
:mod:`.tokens`). Bounds: every count is checked against the tokens left before anything is
allocated from it, nesting is limited to :data:`MAX_DEPTH`, MSZIP output is bounded by the
header's declared size. Every problem is an :class:`~kinema.errors.XFileError` with a location.
Compressed binary files are inflated and tokenised on a second thread while this parser runs
(:mod:`.stream`); the parser then waits (:meth:`_Parser.need`) before any token not made yet.
"""

from __future__ import annotations

import uuid
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import XFileError
from . import mszip, stream
from .binary import tokenize_binary
from .header import Header, parse_header
from .layout import TAKE_DTYPES, Layout, Node, compile_layout, gather, node_span, take_run, walk, walk_counted
from .lexer import tokenize_text
from .objects import XFile, XObject, XReference
from .templates import INT_RANGES, PRIMITIVES, Member, Template, TemplateRegistry, guid_from_token, parse_template
from .tokens import (
    CBRACE,
    FLOAT,
    GUID,
    INT,
    KEYWORD,
    NAME,
    OBRACE,
    SEP_NONE,
    STRING,
    Tokens,
)
from .values import Ragged, StructArray

__all__ = ["read", "MAX_DEPTH", "parse_bytes"]

#: deepest nesting of data objects (and of nested templates) accepted
MAX_DEPTH = 256

_CAT_WORD = {0: "an integer", 1: "a number", 2: "a string"}
# token-kind acceptance per category (0 integer, 1 float, 2 string)
_OK_KIND = np.zeros((3, 256), dtype=bool)
_OK_KIND[0, INT] = True
_OK_KIND[1, INT] = True
_OK_KIND[1, FLOAT] = True
_OK_KIND[2, STRING] = True
_SIGNED = frozenset(('CHAR', 'SWORD', 'SDWORD'))
_CBRACE_BYTE = bytes([CBRACE])
_OK_SEP = np.array([False, True, True, False] + [False] * 252, dtype=bool)

#: when a reference's name matches several objects: the template a reference inside a given
#: parent template most likely means (a Frame reference inside an Animation means a Frame).
REFERENCE_PREFERENCE = {
    "animation": ("Frame",),
    "animationset": ("Animation",),
    "meshmateriallist": ("Material",),
    "frame": ("Frame", "Mesh"),
    "material": ("TextureFilename",),
}


def read(
    source: "str | PathLike[str] | bytes | bytearray | memoryview",
    *,
    templates: TemplateRegistry | None = None,
    skip_unknown: bool = False,
    strict: bool = False,
) -> XFile:
    """Parse an .X file (a path, or the file's bytes) into an :class:`XFile`.

    ``templates``: the registry to start from (default: the standard templates); the file's own
    template definitions go into an overlay, so the registry passed in is never changed.
    ``skip_unknown``: skip data objects whose template is unknown (with a warning) instead of
    failing. ``strict``: template restrictions are errors (default: warnings, because the
    book's own sample violates its Frame restriction).
    """
    path: Path | None = None
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
    else:
        path = Path(source)
        try:
            data = path.read_bytes()
        except IsADirectoryError:
            raise XFileError("is a directory, not an .X file", path=path) from None
    return parse_bytes(data, path=path, templates=templates, skip_unknown=skip_unknown, strict=strict)


def parse_bytes(data: bytes, *, path: Path | None = None, templates: TemplateRegistry | None = None, skip_unknown: bool = False, strict: bool = False) -> XFile:
    with np.errstate(over="ignore", invalid="ignore"):  # a FLOAT beyond float32 reads as inf, as in D3DX
        return _parse_bytes(data, path, templates, skip_unknown, strict)


def _parse_bytes(data: bytes, path: Path | None, templates: TemplateRegistry | None, skip_unknown: bool, strict: bool) -> XFile:
    header = parse_header(data, path)
    if header.compressed and header.binary:  # inflate + tokenise on a second core while parsing (stream.py)
        st = stream.start(data, header.float_size, path)
        if st is not None:
            try:
                base = templates if templates is not None else TemplateRegistry.standard()
                xf = _Parser(st.tokens, header, base.child(), skip_unknown=skip_unknown, strict=strict, stream=st).parse()
                xf.data = st.data()
                xf.path = path
                return xf
            except Exception:  # a bad file (or chunk, or token): the one-core path below says what is wrong
                st.close()
    if header.compressed:
        data = mszip.decompress(data, path)
    if header.binary:
        tokens = tokenize_binary(data, header.float_size, path, compressed=header.compressed)
    else:
        tokens = tokenize_text(data, path, compressed=header.compressed)
    base = templates if templates is not None else TemplateRegistry.standard()
    parser = _Parser(tokens, header, base.child(), skip_unknown=skip_unknown, strict=strict)
    xf = parser.parse()
    xf.path = path
    return xf


class _Parser:
    def __init__(self, tk: Tokens, header: Header, registry: TemplateRegistry, *, skip_unknown: bool, strict: bool, stream: "stream.Stream | None" = None) -> None:
        self.tk = tk
        self.header = header
        self.reg = registry
        self.skip_unknown = skip_unknown
        self.strict = strict
        self.stream = stream
        if stream is None:
            self.K = tk.kind.tobytes()
            self.S = tk.sep.tobytes()
        else:  # the arrays grow while parsing: views of the whole buffers (read below self.n only)
            self.K = memoryview(stream.kind)
            self.S = memoryview(stream.sep)
        self.kind = tk.kind
        self.sep = tk.sep
        self.num = tk.num
        self.run_first = None if tk.runs is None else np.ascontiguousarray(tk.runs[:, 0])  # binary lists' first tokens
        self.n = len(tk.kind)
        self.float_dtype = np.dtype("<f4" if header.float_size == 32 else "<f8")
        self.warnings: list[str] = []
        self.declared: list[str] = []
        self.refs: list[tuple[XReference, Template, tuple[int, ...], int]] = []
        self.named: dict[str, list[tuple[int, XObject]]] = {}
        self.by_instance_guid: dict[uuid.UUID, XObject] = {}
        self.order = 0
        self._layouts: dict[tuple[int, int], Layout | None] = {}
        self._types: dict[tuple[int, str], Template] = {}

    # ----- helpers -------------------------------------------------------------------------
    def need(self, t: int) -> None:
        """Streaming (stream.py): wait until token ``t`` exists or the file has ended. Every read
        of token ``t >= self.n`` goes through here first, so the parse sees what a one-core
        parse sees."""
        st = self.stream
        if st is None or t < self.n or self.complete():
            return
        n, nr = st.wait(t)
        tk = self.tk
        tk.kind, tk.sep, tk.num = st.kind[:n], st.sep[:n], st.num[:n]
        tk.start, tk.length, tk.runs = st.start[:n], st.length[:n], st.runs[:nr]
        self.kind, self.sep, self.num = tk.kind, tk.sep, tk.num
        self.run_first = np.ascontiguousarray(tk.runs[:, 0])
        self.n = n

    def need_close(self, t: int) -> None:
        """Streaming: wait until a '}' after token ``t`` exists (a template definition is parsed in one go)."""
        st = self.stream
        lo = t
        while st is not None:
            hi = min(self.n, lo + 256)
            if self.K[lo:hi].tobytes().find(_CBRACE_BYTE) >= 0:
                return
            if hi < self.n:
                lo = hi
                continue
            if self.complete():
                return
            lo = hi
            self.need(self.n)

    def need_all(self) -> None:
        """Streaming: wait for the whole file (before a pass whose extent is not known)."""
        while not self.complete():
            self.need(self.n)

    def complete(self) -> bool:
        """All tokens of the file are in the arrays (always, unless streaming)."""
        st = self.stream
        return st is None or (st.final is not None and self.n == st.final[0])

    def err(self, msg: str, t: int | None, expected: str | None = None, found: str | None = None) -> XFileError:
        return self.tk.error(msg, t, expected=expected, found=found)

    def warn(self, msg: str, t: int | None = None) -> None:
        if t is not None:
            e = self.tk.error(msg, t)
            msg = str(e)
        self.warnings.append(msg)

    def member_template(self, type_name: str, t: int) -> Template:
        key = (self.reg.version, type_name)
        tmpl = self._types.get(key)
        if tmpl is None:
            tmpl = self.reg.member_type(type_name)
            if tmpl is None:
                raise self.err(f"unknown member type '{type_name}'", t)
            self._types[key] = tmpl
        return tmpl

    def layout(self, tmpl: Template) -> Layout | None:
        key = (id(tmpl), self.reg.version)
        if key not in self._layouts:
            self._layouts[key] = compile_layout(tmpl, self.reg)
        return self._layouts[key]

    # ----- top level -------------------------------------------------------------------------
    def parse(self) -> XFile:
        K = self.K
        t = 0
        objects: list[XObject] = []
        while True:
            if t >= self.n:
                self.need(t)
                if t >= self.n:
                    break
            k = K[t]
            if k == NAME or k == KEYWORD:
                w = self.tk.word(t)
                if w is not None and w.lower() == "template":
                    self.need_close(t)
                    tmpl, t = parse_template(self.tk, t, self.reg)
                    tmpl._cache["registry"] = self.reg  # member types resolve here (the writer uses it)
                    self.reg.add(tmpl)
                    if tmpl.name in self.declared:
                        self.declared.remove(tmpl.name)
                    self.declared.append(tmpl.name)
                    continue
                if k == NAME:
                    obj, t = self.parse_object(t, None, 0, ())
                    if obj is not None:
                        objects.append(obj)
                    continue
            raise self.err("unexpected token at the top level", t, expected="a template definition or a data object")
        self.resolve_references()
        h = self.header
        return XFile(h.format, h.float_size, h.version, self.reg, self.declared, objects, None, self.warnings, self.tk.data)

    # ----- data objects ------------------------------------------------------------------------
    def lookup_data_template(self, name: str) -> Template | None:
        t = self.reg.exact(name)
        if t is None:
            t = self.reg.by_name_nocase(name)
        return t

    def skip_object(self, t: int) -> int:
        """Skip an object (name, optional name, balanced braces) starting at its template name."""
        K = self.K
        t0 = t
        t += 1
        self.need(t + 1)
        if t < self.n and K[t] == NAME:
            t += 1
        if t >= self.n or K[t] != OBRACE:
            raise self.err("bad data object", t, expected="'{'")
        depth = 0
        while True:
            if t >= self.n:
                self.need(t)
                if t >= self.n:
                    break
            k = K[t]
            if k == OBRACE:
                depth += 1
            elif k == CBRACE:
                depth -= 1
                if depth == 0:
                    return t + 1
            t += 1
        raise self.err("unexpected end of file inside an object", t0, expected="'}'")

    def parse_object(self, t: int, parent: Template | None, depth: int, ancestors: tuple[int, ...]) -> tuple[XObject | None, int]:
        K, S = self.K, self.S
        tk = self.tk
        if depth > MAX_DEPTH:
            raise self.err(f"data objects nested deeper than {MAX_DEPTH} levels", t, expected=f"at most {MAX_DEPTH} levels of nesting")
        self.need(t + 3)  # (streaming) name, object name, '{', GUID
        tname = tk.text(t)
        tmpl = self.lookup_data_template(tname)
        if tmpl is None:
            if self.skip_unknown:
                self.warn(f"skipped data object of unknown template '{tname}'", t)
                return None, self.skip_object(t)
            raise self.err(f"data object of unknown template '{tname}'", t, expected="a standard template or one declared before its use")
        if S[t] != SEP_NONE:
            raise self.err(f"separator after the template name '{tname}'", t, expected="an object name or '{'")
        start = int(tk.start[t])  # a name token: never a binary list element (see Tokens.runs)
        t += 1
        name = None
        if t < self.n and K[t] == NAME:
            name = tk.text(t) or None
            if S[t] != SEP_NONE:
                raise self.err(f"separator after the object name '{name}'", t, expected="'{'")
            t += 1
        if t >= self.n or K[t] != OBRACE:
            raise self.err(f"{tname} object: missing '{{'", t, expected="'{'")
        if S[t] != SEP_NONE:
            raise self.err(f"separator after '{{' of {tname}", t, expected="the first member value")
        t += 1
        instance_guid = None
        if t < self.n and K[t] == GUID:
            instance_guid = guid_from_token(tk, t)
            t += 1
        obj = XObject(tmpl, name, None, [], instance_guid, start)
        what = f"{tname}{' ' + repr(name) if name else ''}"
        obj.values, t = self.parse_members(tmpl, t, what, 0)
        self.order += 1
        order = self.order
        if name:
            self.named.setdefault(name, []).append((order, obj))
        if instance_guid is not None:
            self.by_instance_guid[instance_guid] = obj
        anc = ancestors + (id(obj),)
        children = obj.children
        while True:
            if t >= self.n:
                self.need(t)
            if t >= self.n:
                raise self.err(f"{what}: unexpected end of file", t, expected="'}'")
            k = K[t]
            if k == CBRACE:
                if S[t] != SEP_NONE:
                    raise self.err(f"separator after the '}}' closing {what}", t, expected="a data object or '}'")
                t += 1
                break
            if k == OBRACE:
                ref, t = self.parse_reference(t, tmpl, anc)
                children.append(ref)
                continue
            if k == NAME:
                child, t2 = self.parse_object(t, tmpl, depth + 1, anc)
                if child is not None:
                    if not tmpl.allows(child.template):
                        msg = f"{what}: its template does not allow a {child.template.name} child ({tmpl.restriction}" + (
                            f": {', '.join(n for n, _ in tmpl.allowed)})" if tmpl.restriction == "restricted" else ")"
                        )
                        if self.strict:
                            raise self.err(msg, t)
                        self.warn(msg, t)
                    children.append(child)
                t = t2
                continue
            if k == INT or k == FLOAT or k == STRING:
                raise self.err(f"{what}: more values than its template {tmpl.name} has members", t, expected="a child object, a reference or '}'")
            raise self.err(f"{what}: unexpected token", t, expected="a child object, a reference or '}'")
        return obj, t

    def parse_reference(self, t: int, parent: Template, ancestors: tuple[int, ...]) -> tuple[XReference, int]:
        K, S, tk = self.K, self.S, self.tk
        t0 = t
        self.need(t + 3)
        t += 1
        name = None
        guid = None
        if t < self.n and K[t] == NAME:
            name = tk.text(t)
            t += 1
        if t < self.n and K[t] == GUID:
            guid = guid_from_token(tk, t)
            t += 1
        if (name is None and guid is None) or t >= self.n or K[t] != CBRACE:
            raise self.err("bad data reference", t, expected="{ Name }, { Name <GUID> } or { <GUID> }")
        if S[t] != SEP_NONE or (S[t - 1] != SEP_NONE):
            raise self.err("separator in a data reference", t, expected="'}' closing the reference")
        ref = XReference(name, guid, None, int(tk.start[t0]))
        self.refs.append((ref, parent, ancestors, self.order))
        return ref, t + 1

    def resolve_references(self) -> None:
        for ref, parent, ancestors, order in self.refs:
            cands: list[tuple[int, XObject]] = []
            if ref.name is not None:
                cands = self.named.get(ref.name, [])
            elif ref.instance_guid is not None and ref.instance_guid in self.by_instance_guid:
                o = self.by_instance_guid[ref.instance_guid]
                cands = [(0, o)]
            if ref.instance_guid is not None and ref.name is not None:
                g = [c for c in cands if c[1].instance_guid == ref.instance_guid]
                cands = g or cands
            if len(cands) > 1:  # an object cannot sensibly refer to its own ancestor: prefer others
                cands = [c for c in cands if id(c[1]) not in ancestors] or cands
            if not cands:
                what = ref.name if ref.name is not None else str(ref.instance_guid)
                raise self.tk.error(
                    f"reference to an undefined object '{what}'", None, offset=ref.offset,
                    expected="the name of an object defined in the file", found=f"{{{what}}}",
                )
            if len(cands) > 1:
                narrowed = cands
                if parent.restriction == "restricted":
                    narrowed = [c for c in cands if parent.allows(c[1].template)] or cands
                pref = REFERENCE_PREFERENCE.get(parent.name.lower())
                if pref:
                    p2 = [c for c in narrowed if c[1].template.name in pref]
                    narrowed = p2 or narrowed
                before = [c for c in narrowed if c[0] <= order]
                cands = [before[-1]] if before else narrowed[:1]
            ref.target = cands[0][1]

    # ----- members ---------------------------------------------------------------------------------
    def parse_members(self, tmpl: Template, t: int, what: str, depth: int) -> tuple[dict[str, Any], int]:
        if depth > 32:
            raise self.err(f"{what}: templates nested too deeply", t)
        values: dict[str, Any] = {}
        K = self.K
        for m in tmpl.members:
            if not m.dims:
                if m.primitive:
                    values[m.name] = self.scalar(t, m.type, what, m.name)
                    t += 1
                else:
                    sub = self.member_template(m.type, t)
                    values[m.name], t = self.parse_members(sub, t, f"{what}.{m.name}", depth + 1)
            else:
                count = 1
                shape = []
                for d in m.dims:
                    if isinstance(d, int):
                        v = d
                    else:
                        v = values.get(d)
                        if not isinstance(v, int):
                            raise self.err(f"{what}: array size {d} of {m.name} is not an integer", t)
                    shape.append(v)
                    count *= v
                values[m.name], t = self.parse_array(m, count, tuple(shape), t, what, depth)
        return values, t

    def scalar(self, t: int, prim: str, what: str, member: str) -> Any:
        if t >= self.n:
            self.need(t)
        if t >= self.n:
            raise self.err(f"{what}: unexpected end of file reading {member}", t, expected=_CAT_WORD[PRIMITIVES[prim][1]])
        k = self.K[t]
        cat = PRIMITIVES[prim][1]
        if cat == 0:
            if k != INT:
                raise self.err(f"{what}: bad value for {prim} {member}", t, expected=f"an integer ({prim})")
            v = self.num[t]
            if self.tk.binary and v >= 2147483648.0 and prim in _SIGNED:
                v -= 4294967296.0  # binary integers are 32-bit words
            lo, hi = INT_RANGES[prim]
            if not lo <= v <= hi:
                raise self.err(f"{what}: {prim} {member} out of range", t, expected=f"{lo}..{hi}")
            val: Any = int(v)
        elif cat == 1:
            if k != INT and k != FLOAT:
                raise self.err(f"{what}: bad value for {prim} {member}", t, expected="a number")
            val = float(self.num[t])
            if prim == "FLOAT" and self.header.float_size == 32:
                val = float(np.float32(val))
        else:
            if k != STRING:
                raise self.err(f"{what}: bad value for {prim} {member}", t, expected="a string in double quotes")
            val = self.tk.text(t)
        s = self.S[t]
        if s != 1 and s != 2:
            raise self.err(
                f"{what}: bad separator after {member}", t, expected="';' or ','",
                found="no separator" if s == 0 else "',,' or ',;'",
            )
        return val

    def take(self, t: int, count: int, prim: str) -> np.ndarray | None:
        """Tokens t..t+count as an array of ``prim`` in one compiled pass (DWORD, FLOAT, DOUBLE),
        or ``None`` when the type has no fast path or a token is wrong (the caller's checks then
        raise the located error)."""
        if prim == "DWORD":
            dt, cat, lo, hi = TAKE_DTYPES["DWORD"], 0, 0.0, 4294967295.0
        elif prim == "FLOAT" or prim == "DOUBLE":
            dt, cat, lo, hi = self.float_dtype if prim == "FLOAT" else TAKE_DTYPES["FLOAT64"], 1, 0.0, 0.0
        else:
            return None
        if count >= 64 and self.run_first is not None:  # (short ones: take_run is cheaper)
            direct = self.take_list(t, count, dt, cat)
            if direct is not None:
                return direct
        out = np.empty(count, dt)
        if count and take_run(self.kind, self.sep, self.num, t, cat, lo, hi, out) >= 0:
            return None
        return out

    def take_list(self, t: int, count: int, dt: np.dtype, cat: int) -> np.ndarray | None:
        """Binary files: ``count`` tokens inside one integer/float list are that list's bytes, read
        as they are (only the list's last element can carry a bad separator)."""
        i = int(self.run_first.searchsorted(t, side="right")) - 1
        if i < 0:
            return None
        first, n, off, size = self.tk.runs[i].tolist()
        last = t + count - 1
        if last >= first + n or self.kind[t] != self.kind[last]:
            return None
        if last == first + n - 1 and self.S[last] not in (1, 2):
            return None
        is_int = self.kind[t] == INT
        if cat == 0 and not is_int:
            return None
        src = "<u4" if is_int else ("<f4" if size == 4 else "<f8")
        raw = np.frombuffer(self.tk.data, src, count, off + (t - first) * size)
        return raw.astype(dt)

    def counted(self, lay: Layout, t: int, count: int) -> tuple[StructArray, int] | None:
        """An array of elements shaped ``{DWORD a; ... DWORD n; array T v[n];}`` (nested structs
        allowed: ``TimedFloatKeys``) by :func:`walk_counted`, or ``None`` when a token is wrong
        (the general walker then raises the located error)."""
        prim = lay.counted
        k = len(lay.op_type) - 1
        scal = np.empty((k, count), np.uint32)
        offsets = np.empty(count + 1, np.int64)
        dt = np.uint32 if prim == "DWORD" else (self.float_dtype if prim == "FLOAT" else np.float64)
        ref, cat = int(lay.op_ref1[k]), 0 if prim == "DWORD" else 1
        # room for 16 values an element (faces, matrix keys) first; the tokens left if that is short
        flat = np.empty(min(self.n - t, 16 * count + 64), dt)
        t_end, total = walk_counted(self.kind, self.sep, self.num, t, ref, cat, scal, offsets, flat)
        if t_end == -2:
            flat = np.empty(self.n - t, dt)
            t_end, total = walk_counted(self.kind, self.sep, self.num, t, ref, cat, scal, offsets, flat)
        if t_end < 0:
            return None
        values = flat[:total].copy() if len(flat) > 2 * total + 4096 else flat[:total]

        def build(node: Node) -> StructArray:
            cols: dict[str, Any] = {}
            for f in node.fields:
                if f[1] == "struct":
                    cols[f[0]] = build(f[2])
                elif f[1] == "scalar":
                    cols[f[0]] = scal[f[2]]
                else:
                    cols[f[0]] = Ragged(offsets, values)
            return StructArray(node.template, cols, count)

        return build(lay.root), int(t_end)

    def check_run(self, t: int, count: int, cat: int, what: str, member: str) -> None:
        """Raise unless tokens t..t+count are all of category ``cat``, each with a valid separator."""
        seg_k = self.kind[t : t + count]
        seg_s = self.sep[t : t + count]
        ok = _OK_KIND[cat][seg_k] & _OK_SEP[seg_s]
        if not ok.all():  # (the common arrays never get here: take() converts them in one pass)
            i = int(np.argmin(ok))
            q = t + i
            if not _OK_KIND[cat][seg_k[i]]:
                raise self.err(f"{what}: bad value for {member}[{i}] (array of {count})", q, expected=_CAT_WORD[cat])
            s = int(seg_s[i])
            raise self.err(
                f"{what}: bad separator after {member}[{i}]", q, expected="';' or ','",
                found="no separator" if s == 0 else "',,' or ',;'",
            )

    def cast_ints(self, vals: np.ndarray, prim: str, t: int, what: str, member: str) -> np.ndarray:
        lo, hi = INT_RANGES[prim]
        if self.tk.binary and prim in _SIGNED and len(vals):
            vals = np.where(vals >= 2147483648.0, vals - 4294967296.0, vals)
        if len(vals):
            mn, mx = vals.min(), vals.max()
            if mn < lo or mx > hi:
                i = int(np.flatnonzero((vals < lo) | (vals > hi))[0])
                raise self.err(f"{what}: {prim} {member}[{i}] out of range", t + i, expected=f"{lo}..{hi}")
        return vals.astype(PRIMITIVES[prim][0])

    def parse_array(self, m: Member, count: int, shape: tuple[int, ...], t: int, what: str, depth: int) -> tuple[Any, int]:
        if m.primitive and count:
            self.need(t + count - 1)
        left = self.n - t
        if m.primitive:
            cat = PRIMITIVES[m.type][1]
            if count > left:
                raise self.err(
                    f"{what}: {m.name} claims {count} values but the file holds at most {left} more", t,
                    expected=f"{count} values", found="the end of the data",
                )
            if cat == 2:
                vals = [self.scalar(t + i, m.type, what, f"{m.name}[{i}]") for i in range(count)]
                if len(shape) > 1:
                    vals = np.array(vals, dtype=object).reshape(shape).tolist()
                return vals, t + count
            arr = self.take(t, count, m.type)
            if arr is not None:
                return (arr.reshape(shape) if len(shape) > 1 else arr), t + count
            self.check_run(t, count, cat, what, m.name)
            raw = self.num[t : t + count]
            if cat == 0:
                arr = self.cast_ints(raw, m.type, t, what, m.name)
            else:
                arr = raw.astype(self.float_dtype if m.type == "FLOAT" else np.float64)
            if len(shape) > 1:
                arr = arr.reshape(shape)
            return arr, t + count
        # array of structs
        sub = self.member_template(m.type, t)
        lay = self.layout(sub)
        if lay is not None:
            if count and self.stream is not None:  # (the fixed part; counted arrays: a typical 3 more an element)
                self.need(t + count * (max(lay.min_tokens, 1) + (3 if lay.counted is not None else 0)) - 1)
                left = self.n - t
            if count * max(lay.min_tokens, 1) > left:
                raise self.err(
                    f"{what}: {m.name} claims {count} {sub.name} elements but the file holds at most {left} more values", t,
                    expected=f"{count} elements", found="the end of the data",
                )
            if lay.uniform_cat >= 0:  # fixed-size struct of one numeric kind (Vector, Coords2d ...): in bulk
                k = lay.min_tokens
                conv = self.take(t, count * k, lay.uniform_prim) if lay.uniform_prim in ("FLOAT", "DOUBLE") else None
                if conv is None:
                    self.check_run(t, count * k, lay.uniform_cat, what, f"{m.name} ({sub.name} x {count})")
                    block = self.num[t : t + count * k].reshape(count, k)
                else:
                    block = conv = conv.reshape(count, k)
                sa = self.assemble_flat(lay.root, block, lay, count, t, what, m.name, conv)
                if len(shape) > 1:
                    return list(_reshape_list(list(sa), shape)), t + count * k
                return sa, t + count * k
            if lay.counted is not None and len(shape) <= 1:  # MeshFace, TimedFloatKeys ...: one fused pass
                sa2 = self.counted(lay, t, count)
                if sa2 is None and not self.complete():  # ran past the tokens made so far
                    self.need_all()
                    sa2 = self.counted(lay, t, count)
                if sa2 is not None:
                    return sa2
            pos, cnt, t_end, err, etok, ee, ej = walk(self.kind, self.sep, self.num, t, count, lay.op_type, lay.op_cat, lay.op_count, lay.op_ref1, lay.op_ref2)
            if err and not self.complete():  # perhaps only past the tokens made so far
                self.need_all()
                pos, cnt, t_end, err, etok, ee, ej = walk(self.kind, self.sep, self.num, t, count, lay.op_type, lay.op_cat, lay.op_count, lay.op_ref1, lay.op_ref2)
            if err:
                elem = f"{m.name}[{int(ee)}]"
                cat = int(lay.op_cat[ej])
                if err == 1:
                    raise self.err(f"{what}: bad value in {elem} ({sub.name})", int(etok), expected=_CAT_WORD[cat])
                if err == 2:
                    s = int(self.sep[etok])
                    raise self.err(f"{what}: bad separator in {elem} ({sub.name})", int(etok), expected="';' or ','", found="no separator" if s == 0 else "',,' or ',;'")
                if err == 3:
                    raise self.err(f"{what}: {elem} ({sub.name}) claims more values than the file holds", int(etok), expected="a smaller count", found="the end of the data")
                raise self.err(f"{what}: negative count in {elem} ({sub.name})", int(etok), expected="a count >= 0")
            sa = self.assemble(lay.root, pos, cnt, count, t, what, m.name, lay)
            if len(shape) > 1:
                return list(_reshape_list(list(sa), shape)), int(t_end)
            return sa, int(t_end)
        # general fallback: one element at a time
        items = []
        for i in range(count):
            if t >= self.n:
                self.need(t)
            if t >= self.n:
                raise self.err(f"{what}: unexpected end of file in {m.name}[{i}]", t, expected=f"{count} elements")
            v, t = self.parse_members(sub, t, f"{what}.{m.name}[{i}]", depth + 1)
            items.append(v)
        if len(shape) > 1:
            return list(_reshape_list(items, shape)), t
        return items, t

    def assemble_flat(self, node: Node, block: np.ndarray, lay: Layout, n: int, t0: int, what: str, member: str, conv: np.ndarray | None = None) -> StructArray:
        if conv is None and lay.uniform_prim in ("FLOAT", "DOUBLE"):
            # every member is a FLOAT (or every one a DOUBLE): convert the whole (n, k) block once;
            # the columns are views of it and StructArray.numeric() hands back the block itself
            conv = block.astype(self.float_dtype if lay.uniform_prim == "FLOAT" else np.float64)
        cols: dict[str, Any] = {}
        for f in node.fields:
            name, kind = f[0], f[1]
            if kind == "struct":
                sa = self.assemble_flat(f[2], block, lay, n, t0, what, f"{member}[].{name}", conv)
                cols[name] = sa
                continue
            j, prim = f[2], f[3]
            o = int(lay.op_offset[j])
            c = int(lay.op_count[j])
            if conv is not None:
                vals = conv[:, o] if kind == "scalar" else conv[:, o : o + c]
            else:
                vals = block[:, o] if kind == "scalar" else block[:, o : o + c]
                if PRIMITIVES[prim][1] == 0:
                    vals = self.cast_ints(vals.reshape(-1), prim, t0, what, f"{member}[].{name}").reshape(vals.shape)
                else:
                    vals = vals.astype(self.float_dtype if prim == "FLOAT" else np.float64)
            cols[name] = vals if kind == "scalar" else vals.reshape((n,) + tuple(f[4]))
        whole = None
        if conv is not None:  # this node's members are consecutive ops of the element
            first, last = node_span(node, lay)
            whole = conv[:, first:last]
        return StructArray(node.template, cols, n, block=whole)

    def assemble(self, node: Node, pos: np.ndarray, cnt: np.ndarray, n: int, t0: int, what: str, member: str, lay: Layout | None = None, g: Any = None) -> StructArray:
        if g is None:
            assert lay is not None
            g = gather(self.num, pos, cnt, lay.op_type, lay.op_cat)
        out, seg, offsets, vmin, vmax = g
        cols: dict[str, Any] = {}
        for f in node.fields:
            name, kind = f[0], f[1]
            if kind == "struct":
                cols[name] = self.assemble(f[2], pos, cnt, n, t0, what, f"{member}[].{name}", lay, g)
                continue
            j, prim = f[2], f[3]
            cat = PRIMITIVES[prim][1]
            if cat == 2:  # strings come from their tokens
                if kind == "scalar":
                    cols[name] = [self.tk.text(int(q)) for q in pos[:, j]]
                else:
                    rows = [[self.tk.text(int(pos[e, j] + q)) for q in range(int(cnt[e, j]))] for e in range(n)]
                    cols[name] = rows
                continue
            vals = out[seg[j] : seg[j + 1]]
            if cat == 0:
                lo, hi = INT_RANGES[prim]
                signed_fix = self.tk.binary and prim in _SIGNED and vmax[j] >= 2147483648.0
                if signed_fix or vmin[j] < lo or vmax[j] > hi:
                    vals = self.cast_ints(vals, prim, t0, what, f"{member}[].{name}")
                else:
                    vals = vals.astype(PRIMITIVES[prim][0])
            else:
                vals = vals.astype(self.float_dtype if prim == "FLOAT" else np.float64)
            if kind == "scalar":
                cols[name] = vals
            elif kind == "fixed":
                cols[name] = vals.reshape((n,) + tuple(f[4]))
            else:  # ragged
                dims, slots = f[4], f[5]
                shapes = None
                if len(dims) > 1:
                    shapes = np.empty((n, len(dims)), np.int64)
                    for di, d in enumerate(dims):
                        shapes[:, di] = d if isinstance(d, int) else self.num[pos[:, slots[di]]].astype(np.int64)
                cols[name] = Ragged(offsets[j], vals, shapes)
        return StructArray(node.template, cols, n)


def _reshape_list(items: list, shape: tuple[int, ...]) -> list:
    if len(shape) <= 1:
        return items
    step = int(np.prod(shape[1:]))
    return [_reshape_list(items[i * step : (i + 1) * step], shape[1:]) for i in range(shape[0])]
