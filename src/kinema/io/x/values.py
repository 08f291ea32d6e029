"""Member values of data objects, and their comparison.

What a member holds, by type:

- ``DWORD`` and the other integers: ``int``; ``FLOAT``/``DOUBLE``: ``float``; ``STRING``: ``str``;
- a nested template (``ColorRGBA faceColor``): a ``dict`` member name -> value;
- an array of a numeric primitive: a NumPy array (``uint32`` for DWORD, ``float32`` for FLOAT in a
  32-bit file, ``float64`` in a 64-bit one; shaped by the dimensions, e.g. ``(16,)``);
- an array of STRING: ``list[str]``;
- an array of a template: a :class:`StructArray` -- a sequence of dicts (``a[i]["x"]``) stored
  by column (``a["x"]`` is the whole column as a NumPy array, ``a.numeric()`` the ``(N, K)``
  float array of an all-numeric struct such as ``Vector``); a member of variable size inside the
  struct (``MeshFace.faceVertexIndices``) is a :class:`Ragged` column.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Iterator

import numpy as np

__all__ = ["Ragged", "StructArray", "values_equal"]


class Ragged(Sequence):
    """A column of variable-length arrays: item ``i`` is ``flat[offsets[i]:offsets[i+1]]``."""

    __slots__ = ("offsets", "flat", "shapes")

    def __init__(self, offsets: np.ndarray, flat: np.ndarray, shapes: np.ndarray | None = None) -> None:
        self.offsets = np.asarray(offsets, dtype=np.int64)
        self.flat = flat
        self.shapes = shapes  # (n, ndim) for multi-dimensional items, else None

    @classmethod
    def from_list(cls, items: list[np.ndarray], dtype: Any = None) -> "Ragged":
        counts = np.array([np.size(a) for a in items], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        flat = np.concatenate([np.asarray(a).reshape(-1) for a in items]) if items else np.zeros(0, dtype or np.float64)
        if dtype is not None:
            flat = flat.astype(dtype, copy=False)
        shapes = None
        if items and any(np.ndim(a) > 1 for a in items):
            shapes = np.array([np.shape(a) for a in items], dtype=np.int64)
        return cls(offsets, flat, shapes)

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.offsets)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = int(i)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        a = self.flat[self.offsets[i] : self.offsets[i + 1]]
        if self.shapes is not None:
            a = a.reshape(tuple(self.shapes[i]))
        return a

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self)):
            yield self[i]

    def __eq__(self, other: object) -> bool:
        return values_equal(self, other)

    def __repr__(self) -> str:
        return f"Ragged({len(self)} items, {len(self.flat)} values)"


class StructArray(Sequence):
    """An array of template instances, stored by column; a sequence of dicts when iterated."""

    __slots__ = ("template", "columns", "_n", "block")

    def __init__(self, template: Any, columns: dict[str, Any], n: int, *, block: np.ndarray | None = None) -> None:
        self.template = template
        self.columns = columns
        self._n = n
        #: the reader's ``(n, k)`` array the numeric columns are views of (in member order), or None
        self.block = block

    @classmethod
    def from_dicts(cls, template: Any, items: list[dict]) -> "StructArray":
        """Build from a list of dicts (member name -> value) of one template (public: used to
        write hand-built objects, e.g. the book's Route paths)."""
        from .templates import PRIMITIVES

        cols: dict[str, Any] = {}
        for m in template.members:
            vals = [it[m.name] for it in items]
            if not m.dims:
                if m.primitive:
                    cat = PRIMITIVES[m.type][1]
                    cols[m.name] = vals if cat == 2 else np.array(vals, dtype=np.float64 if cat == 1 else np.int64)
                else:
                    cols[m.name] = vals  # nested template values (dicts or StructArrays) kept as given
            else:
                cols[m.name] = vals if (vals and isinstance(vals[0], (list, StructArray))) else Ragged.from_list([np.asarray(v) for v in vals])
        return cls(template, cols, len(items))

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            return self.columns[key]
        if isinstance(key, slice):
            return [self[j] for j in range(*key.indices(len(self)))]
        i = int(key)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(key)
        out = {}
        for name, col in self.columns.items():
            v = col[i]
            if isinstance(v, np.generic):
                v = v.item()
            out[name] = v
        return out

    def __iter__(self) -> Iterator[dict]:
        for i in range(self._n):
            yield self[i]

    def keys(self) -> list[str]:
        return list(self.columns)

    def numeric(self, dtype: Any = None) -> np.ndarray:
        """``(N, K)`` array of an all-numeric fixed-size struct (``Vector`` -> ``(N, 3)``)."""
        if self.block is not None:
            return self.block if dtype is None else self.block.astype(dtype, copy=False)
        parts = []
        for name, col in self.columns.items():
            if isinstance(col, StructArray):
                parts.append(col.numeric(dtype))
            elif isinstance(col, np.ndarray):
                parts.append(col.reshape(self._n, -1))
            else:
                raise TypeError(f"member {name!r} of {getattr(self.template, 'name', '?')} is not fixed-size numeric")
        if not parts:
            return np.zeros((self._n, 0))
        if dtype is None:
            dtype = np.result_type(*parts)
        return np.concatenate([p.astype(dtype, copy=False) for p in parts], axis=1) if len(parts) > 1 else parts[0].astype(dtype, copy=False)

    def to_list(self) -> list[dict]:
        return [_plain(d) for d in self]

    def __eq__(self, other: object) -> bool:
        return values_equal(self, other)

    def __repr__(self) -> str:
        return f"StructArray({getattr(self.template, 'name', '?')}, {self._n} items, columns {list(self.columns)})"


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, StructArray):
        return v.to_list()
    return v


def values_equal(a: Any, b: Any, rtol: float = 0.0, atol: float = 0.0) -> bool:
    """Deep equality of member values; floats within ``rtol``/``atol`` (NaN equals NaN)."""
    if isinstance(a, StructArray) or isinstance(b, StructArray):
        la = list(a) if not isinstance(a, StructArray) else None
        lb = list(b) if not isinstance(b, StructArray) else None
        if la is not None or lb is not None:  # compare element-wise against a plain sequence
            sa = la if la is not None else list(a)
            sb = lb if lb is not None else list(b)
            return len(sa) == len(sb) and all(values_equal(x, y, rtol, atol) for x, y in zip(sa, sb))
        if len(a) != len(b) or a.columns.keys() != b.columns.keys():
            return False
        return all(values_equal(a.columns[k], b.columns[k], rtol, atol) for k in a.columns)
    if isinstance(a, Ragged) or isinstance(b, Ragged):
        if isinstance(a, Ragged) and isinstance(b, Ragged):
            if not np.array_equal(a.offsets, b.offsets):
                return False
            if (a.shapes is None) != (b.shapes is None) or (a.shapes is not None and not np.array_equal(a.shapes, b.shapes)):
                return False
            return values_equal(a.flat, b.flat, rtol, atol)
        return len(a) == len(b) and all(values_equal(x, y, rtol, atol) for x, y in zip(a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(values_equal(a[k], b[k], rtol, atol) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a2, b2 = np.asarray(a), np.asarray(b)
        if a2.shape != b2.shape:
            return False
        if a2.dtype.kind in "fc" or b2.dtype.kind in "fc":
            return bool(np.allclose(a2.astype(np.float64), b2.astype(np.float64), rtol=rtol, atol=atol, equal_nan=True)) if (rtol or atol) else bool(
                np.array_equal(a2.astype(np.float64), b2.astype(np.float64), equal_nan=True)
            )
        return bool(np.array_equal(a2, b2))
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(values_equal(x, y, rtol, atol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        if not isinstance(b, (int, float)) or not isinstance(a, (int, float)):
            return False
        if a != a and b != b:
            return True
        return abs(a - b) <= atol + rtol * abs(b) if (rtol or atol) else a == b
    return bool(a == b)


_PACK = {"WORD": "<u2", "DWORD": "<u4", "FLOAT": "<f4", "DOUBLE": "<f8", "CHAR": "i1", "UCHAR": "u1", "BYTE": "u1", "SWORD": "<i2", "SDWORD": "<i4"}


def pack_values(template: Any, values: Any, out: bytearray, strings: list[str], registry: Any) -> None:
    """Append ``values`` of ``template`` to ``out`` in GetData layout (see :meth:`XObject.packed`)."""
    from .templates import PRIMITIVES

    for m in template.members:
        v = values[m.name]
        if m.primitive:
            if PRIMITIVES[m.type][1] == 2:
                items = [v] if not m.dims else list(np.asarray(v, dtype=object).reshape(-1))
                for it in items:
                    out += np.uint32(len(strings)).tobytes()
                    strings.append(str(it))
            else:
                out += np.asarray(v).reshape(-1).astype(_PACK[m.type]).tobytes()
            continue
        sub = registry.member_type(m.type)
        if sub is None:
            raise KeyError(f"unknown member type {m.type}")
        if not m.dims:
            pack_values(sub, v, out, strings, registry)
        else:
            for item in v:
                pack_values(sub, item, out, strings, registry)
