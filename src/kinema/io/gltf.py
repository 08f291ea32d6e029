"""glTF 2.0 at the file level, on top of pygltflib: a binary-buffer builder and accessor reading.

This module knows glTF's containers (buffers, buffer views, accessors, images) and nothing of
kinema's scene; :mod:`kinema.scene.to_gltf` and :mod:`kinema.scene.from_gltf` map scenes onto it.
pygltflib does the JSON and GLB container work (``GLTF2.save_binary``, ``save_json``,
``load``); this module only packs NumPy arrays into one little-endian binary buffer, with the
4-byte alignment and the ``min``/``max`` bounds the specification asks for.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np
import pygltflib
from numpy.typing import NDArray

from ..errors import FormatError
from .resources import inside_roots, refusal

__all__ = ["BufferBuilder", "read_accessor", "load_document", "image_bytes", "COMPONENT_TYPES"]

#: glTF componentType → NumPy dtype.
COMPONENT_TYPES: dict[int, np.dtype] = {
    pygltflib.BYTE: np.dtype("<i1"),
    pygltflib.UNSIGNED_BYTE: np.dtype("<u1"),
    pygltflib.SHORT: np.dtype("<i2"),
    pygltflib.UNSIGNED_SHORT: np.dtype("<u2"),
    pygltflib.UNSIGNED_INT: np.dtype("<u4"),
    pygltflib.FLOAT: np.dtype("<f4"),
}
_COMPONENT_OF = {v: k for k, v in COMPONENT_TYPES.items()}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_TYPE_OF = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class BufferBuilder:
    """Packs arrays into one binary buffer (buffer 0) of a :class:`pygltflib.GLTF2`."""

    def __init__(self, gltf: pygltflib.GLTF2) -> None:
        self.gltf = gltf
        self.chunks: list[bytes] = []
        self.size = 0
        self._group: tuple[int, int] | None = None  # (bufferView, its start) while a group is open

    def begin_group(self) -> None:
        """Accessors until :meth:`end_group` share one buffer view (fewer JSON objects: an
        animation's many small key arrays); only for data without a buffer-view target."""
        self.end_group()
        self._pad()
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=self.size, byteLength=0))
        self._group = (len(self.gltf.bufferViews) - 1, self.size)

    def end_group(self) -> None:
        if self._group is not None:
            view, start = self._group
            self._group = None
            if self.size == start and view == len(self.gltf.bufferViews) - 1:
                self.gltf.bufferViews.pop()  # nothing was added: no empty view (invalid glTF)
            else:
                self.gltf.bufferViews[view].byteLength = self.size - start

    def _pad(self) -> None:
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\0" * pad)
            self.size += pad

    def view(self, data: bytes, target: int | None = None) -> int:
        """Append ``data`` (4-byte aligned) as a new buffer view; returns its index."""
        self.end_group()
        self._pad()
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data), target=target))
        self.chunks.append(bytes(data))
        self.size += len(data)
        return len(self.gltf.bufferViews) - 1

    def accessor(self, array: NDArray, *, target: int | None = None, type: str | None = None,
                 normalized: bool = False, bounds: bool = False) -> int:
        """An accessor over ``array`` (``(N,)`` or ``(N, k)``; ``(N, 4, 4)`` as MAT4, column-major
        as glTF stores matrices: pass the column-vector matrices, they are transposed here)."""
        a = np.asarray(array)
        if a.ndim == 3 and a.shape[1:] == (4, 4):
            a = np.swapaxes(a, 1, 2).reshape(len(a), 16)  # glTF matrices are column-major
            type = type or "MAT4"
        a2 = a.reshape(len(a), -1)
        dtype = a2.dtype.newbyteorder("<")
        if dtype not in _COMPONENT_OF:
            raise TypeError(f"no glTF component type for {a2.dtype}")
        type = type or _TYPE_OF[a2.shape[1]]
        data = np.ascontiguousarray(a2, dtype=dtype)
        if self._group is not None and target is None:
            self._pad()
            view, offset = self._group[0], self.size - self._group[1]
            self.chunks.append(data.tobytes())
            self.size += data.nbytes
        else:
            view, offset = self.view(data.tobytes(), target), None
        acc = pygltflib.Accessor(bufferView=view, byteOffset=offset or None, componentType=_COMPONENT_OF[dtype],
                                 count=len(data), type=type, normalized=normalized or None)
        if bounds and len(data):
            acc.min = [float(x) if dtype.kind == "f" else int(x) for x in data.min(axis=0)]
            acc.max = [float(x) if dtype.kind == "f" else int(x) for x in data.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def finish(self) -> bytes:
        """The whole buffer (padded to 4 bytes), recorded as buffer 0's length."""
        self.end_group()
        pad = (-self.size) % 4
        blob = b"".join(self.chunks) + b"\0" * pad
        if not self.gltf.buffers:
            self.gltf.buffers.append(pygltflib.Buffer())
        self.gltf.buffers[0].byteLength = len(blob)
        return blob


def load_document(path: str | PathLike[str]) -> tuple[pygltflib.GLTF2, list[bytes]]:
    """Read a .glb or .gltf: the document and every buffer's bytes (GLB chunk, data URI or a
    file beside the document; external buffers must lie in the document's folder)."""
    path = Path(path)
    try:
        gltf = pygltflib.GLTF2().load(str(path))
    except Exception as e:  # pygltflib raises many kinds on malformed input
        raise FormatError(f"not a readable glTF file ({type(e).__name__}: {e})", path=path) from None
    if gltf is None:
        raise FormatError("not a readable glTF file", path=path)
    blobs: list[bytes] = []
    for i, buf in enumerate(gltf.buffers):
        if buf.uri is None:
            blob = gltf.binary_blob()
            if blob is None:
                raise FormatError(f"buffer {i} has no uri and the file has no binary chunk", path=path)
            blobs.append(bytes(blob))
        elif buf.uri.startswith("data:"):
            try:
                blobs.append(gltf.decode_data_uri(buf.uri))
            except Exception:
                raise FormatError(f"buffer {i}: malformed data URI", path=path) from None
        else:
            p = _inside(path.parent, buf.uri)
            if p is None:
                raise FormatError(f"buffer {i}: uri {buf.uri!r} points outside the file's folder", path=path)
            try:
                blobs.append(p.read_bytes())
            except OSError as e:
                raise FormatError(f"buffer {i}: cannot read {buf.uri!r} ({e.strerror})", path=path) from None
        if buf.byteLength is not None and len(blobs[-1]) < buf.byteLength:
            raise FormatError(f"buffer {i} holds {len(blobs[-1])} bytes, byteLength says {buf.byteLength}", path=path)
    return gltf, blobs


def _inside(root: Path, uri: str) -> Path | None:
    from urllib.parse import unquote

    return inside_roots(root / unquote(uri), [root])


def _view_bytes(gltf: pygltflib.GLTF2, blobs: list[bytes], index: int, path: Path | None) -> tuple[bytes, int | None]:
    if not 0 <= index < len(gltf.bufferViews):
        raise FormatError(f"bufferView {index} does not exist", path=path)
    bv = gltf.bufferViews[index]
    if not 0 <= bv.buffer < len(blobs):
        raise FormatError(f"bufferView {index}: buffer {bv.buffer} does not exist", path=path)
    start = bv.byteOffset or 0
    blob = blobs[bv.buffer]
    if start + bv.byteLength > len(blob):
        raise FormatError(f"bufferView {index} runs past the end of buffer {bv.buffer}", path=path)
    return blob[start:start + bv.byteLength], bv.byteStride


def read_accessor(gltf: pygltflib.GLTF2, blobs: list[bytes], index: int, path: Path | None = None) -> NDArray:
    """Accessor ``index`` as an ``(count, k)`` array (``(count,)`` for scalars, ``(count, 4, 4)``
    column-major-decoded matrices); normalised integers become floats; sparse accessors applied."""
    if not 0 <= index < len(gltf.accessors):
        raise FormatError(f"accessor {index} does not exist", path=path)
    acc = gltf.accessors[index]
    dtype = COMPONENT_TYPES.get(acc.componentType)
    width = _WIDTH.get(acc.type)
    if dtype is None or width is None:
        raise FormatError(f"accessor {index}: component type {acc.componentType} / type {acc.type!r} unknown", path=path)
    n = int(acc.count)
    if acc.bufferView is None:
        out = np.zeros((n, width), dtype)
    else:
        data, stride = _view_bytes(gltf, blobs, acc.bufferView, path)
        item = dtype.itemsize * width
        stride = stride or item
        off = acc.byteOffset or 0
        need = off + (n - 1) * stride + item if n else 0
        if need > len(data):
            raise FormatError(f"accessor {index}: {n} elements do not fit in bufferView {acc.bufferView}", path=path)
        raw = np.frombuffer(data, np.uint8, count=max(need - off, 0), offset=off) if n else np.zeros(0, np.uint8)
        if stride == item:
            out = raw.view(dtype).reshape(n, width).copy()
        else:
            rows = np.lib.stride_tricks.as_strided(raw, (n, item), (stride, 1))
            out = np.ascontiguousarray(rows).view(dtype).reshape(n, width)
    if acc.sparse is not None and acc.sparse.count:
        sp = acc.sparse
        idt = COMPONENT_TYPES[sp.indices.componentType]
        ib, _ = _view_bytes(gltf, blobs, sp.indices.bufferView, path)
        vb, _ = _view_bytes(gltf, blobs, sp.values.bufferView, path)
        idx = np.frombuffer(ib, idt, count=sp.count, offset=sp.indices.byteOffset or 0).astype(np.int64)
        vals = np.frombuffer(vb, dtype, count=sp.count * width, offset=sp.values.byteOffset or 0).reshape(-1, width)
        if len(idx) and (idx.min() < 0 or idx.max() >= n):
            raise FormatError(f"accessor {index}: sparse index out of range", path=path)
        out = out.copy()
        out[idx] = vals
    if acc.normalized and dtype.kind in "iu":
        info = np.iinfo(dtype)
        out = np.maximum(out.astype(np.float64) / info.max, -1.0)
    if acc.type == "MAT4":
        return np.swapaxes(out.reshape(n, 4, 4), 1, 2)
    return out.reshape(n) if width == 1 else out


def image_bytes(gltf: pygltflib.GLTF2, blobs: list[bytes], index: int, base: Path | None, roots: list[Path] | None = None) -> tuple[bytes | None, str | None]:
    """The encoded bytes of image ``index`` and where it came from (``None`` with the reason as
    a warning when it cannot be read, or its URI is outside ``roots`` -- default: ``base``)."""
    img = gltf.images[index]
    if img.bufferView is not None:
        data, _ = _view_bytes(gltf, blobs, img.bufferView, None)
        return data, None
    if not img.uri:
        return None, f"image {index} has neither a uri nor a bufferView"
    if img.uri.startswith("data:"):
        try:
            return gltf.decode_data_uri(img.uri), None
        except Exception:
            return None, f"image {index}: malformed data URI"
    if base is None:
        return None, f"image {index}: external uri {img.uri!r} with no folder to resolve it in"
    from urllib.parse import unquote

    p = inside_roots(base / unquote(img.uri), roots if roots is not None else [base])
    if p is None:
        return None, refusal(img.uri, "image")
    try:
        return p.read_bytes(), None
    except OSError as e:
        return None, f"image {index}: cannot read {img.uri!r} ({e.strerror})"
