"""glTF 2.0 at the file level, on top of pygltflib: a binary-buffer builder and accessor reading.

This module knows glTF's containers (buffers, buffer views, accessors, images) and nothing of
kinema's scene; :mod:`kinema.scene.to_gltf` and :mod:`kinema.scene.from_gltf` map scenes onto it.
pygltflib does the JSON and GLB container work (``GLTF2.save_binary``, ``save_json``,
``load``); this module only packs NumPy arrays into one little-endian binary buffer, with the
4-byte alignment and the ``min``/``max`` bounds the specification asks for.
"""

from __future__ import annotations

import warnings
from os import PathLike
from pathlib import Path

import numpy as np
import pygltflib
from numpy.typing import NDArray

from ..errors import FormatError
from .resources import inside_roots, refusal

__all__ = ["BufferBuilder", "read_accessor", "load_document", "validate_document", "image_bytes", "COMPONENT_TYPES"]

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
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=path) from None
    if head[:4] == b"glTF":
        version = int.from_bytes(head[4:8], "little")
        if version != 2:
            raise FormatError(f"GLB container version {version}", path=path, offset=4, expected="2 (glTF 2.0)")
    try:
        with warnings.catch_warnings():  # pygltflib warns (on stderr) of chunks it ignores, as the specification says to
            warnings.simplefilter("ignore")
            gltf = pygltflib.GLTF2().load(str(path))
    except Exception as e:  # pygltflib raises many kinds on malformed input
        raise FormatError(f"not a readable glTF file ({type(e).__name__}: {e})", path=path) from None
    if gltf is None:
        raise FormatError("not a readable glTF file", path=path)
    validate_document(gltf, path)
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


# -- structure checks ---------------------------------------------------------------------------
#
# pygltflib decodes the JSON into dataclasses without checking what the specification requires
# (an index may be a string, a list, null or out of range; a matrix may have 3 numbers). Everything
# kinema reads is checked here once, so the scene builder can index without guarding each use.

#: a zero-filled accessor (no bufferView) larger than this is refused (it would only allocate)
MAX_ZERO_ACCESSOR_VALUES = 1 << 24


def _get(obj: object, name: str) -> object:
    return obj.get(name) if isinstance(obj, dict) else getattr(obj, name, None)


class _Check:
    def __init__(self, path: Path | None) -> None:
        self.path = path

    def fail(self, what: str, expected: str, value: object) -> FormatError:
        shown = repr(value)
        return FormatError(f"{what} is malformed", path=self.path, expected=expected, found=shown if len(shown) < 60 else shown[:57] + "...")

    def index(self, value: object, n: int, what: str, optional: bool = True) -> None:
        if value is None and optional:
            return
        expected = f"an index 0..{n - 1}" if n else "no index (there is nothing to refer to)"
        if isinstance(value, int) and not isinstance(value, bool) and not 0 <= value < n:
            raise FormatError(f"{what}: index {value} does not exist", path=self.path, expected=expected)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(what, expected, value)

    def natural(self, value: object, what: str, optional: bool = True) -> None:
        if value is None and optional:
            return
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise self.fail(what, "an integer >= 0", value)

    def numbers(self, value: object, k: int, what: str) -> None:
        if value is None:
            return
        if not isinstance(value, (list, tuple)) or len(value) != k or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) for x in value):
            raise self.fail(what, f"{k} finite numbers", value)

    def number(self, value: object, what: str) -> None:
        if value is not None and (not isinstance(value, (int, float)) or isinstance(value, bool) or not np.isfinite(value)):
            raise self.fail(what, "a finite number", value)

    def obj(self, value: object, what: str, optional: bool = True, dict_ok: bool = False) -> None:
        if value is None and optional:
            return
        if isinstance(value, (list, tuple, str, int, float, bool)) or value is None or (isinstance(value, dict) and not dict_ok):
            raise self.fail(what, "a JSON object", value)

    def items(self, value: object, what: str) -> list:
        if value is None:
            return []
        if not isinstance(value, list):
            raise self.fail(what, "an array", value)
        return value

    def string(self, value: object, what: str, choices: tuple[str, ...] | None = None) -> None:
        if value is None:
            return
        if not isinstance(value, str) or (choices is not None and value not in choices):
            raise self.fail(what, " or ".join(repr(c) for c in choices) if choices else "a string", value)


def validate_document(gltf: pygltflib.GLTF2, path: Path | None = None) -> None:
    """Check the types and indices of everything kinema reads from a glTF document (FormatError)."""
    c = _Check(path)
    n = {}
    for k in ("buffers", "bufferViews", "accessors", "images", "textures", "materials", "meshes", "nodes", "skins", "scenes", "animations"):
        setattr(gltf, k, c.items(getattr(gltf, k), k))
        n[k] = len(getattr(gltf, k))
    for i, b in enumerate(gltf.buffers):
        c.obj(b, f"buffers[{i}]", optional=False)
        c.natural(b.byteLength, f"buffers[{i}].byteLength")
        c.string(b.uri, f"buffers[{i}].uri")
    for i, v in enumerate(gltf.bufferViews):
        c.obj(v, f"bufferViews[{i}]", optional=False)
        c.index(v.buffer, n["buffers"], f"bufferViews[{i}].buffer", optional=False)
        c.natural(v.byteOffset, f"bufferViews[{i}].byteOffset")
        c.natural(v.byteLength, f"bufferViews[{i}].byteLength", optional=False)
        if v.byteStride is not None and (not isinstance(v.byteStride, int) or isinstance(v.byteStride, bool) or not 4 <= v.byteStride <= 252):
            raise c.fail(f"bufferViews[{i}].byteStride", "4..252", v.byteStride)
    for i, a in enumerate(gltf.accessors):
        w = f"accessors[{i}]"
        c.obj(a, w, optional=False)
        c.index(a.bufferView, n["bufferViews"], f"{w}.bufferView")
        c.natural(a.byteOffset, f"{w}.byteOffset")
        c.natural(a.count, f"{w}.count", optional=False)
        if a.componentType not in COMPONENT_TYPES or isinstance(a.componentType, bool):
            raise c.fail(f"{w}.componentType", "5120, 5121, 5122, 5123, 5125 or 5126", a.componentType)
        if not isinstance(a.type, str) or a.type not in _WIDTH:
            raise c.fail(f"{w}.type", "'SCALAR', 'VEC2', 'VEC3', 'VEC4', 'MAT2', 'MAT3' or 'MAT4'", a.type)
        if a.normalized is not None and not isinstance(a.normalized, bool):
            raise c.fail(f"{w}.normalized", "true or false", a.normalized)
        if a.bufferView is None and a.count * _WIDTH[a.type] > MAX_ZERO_ACCESSOR_VALUES:
            raise c.fail(f"{w}.count", f"at most {MAX_ZERO_ACCESSOR_VALUES // _WIDTH[a.type]} for an accessor without a bufferView", a.count)
        sp = a.sparse
        if sp is not None:
            c.obj(sp, f"{w}.sparse")
            c.natural(sp.count, f"{w}.sparse.count", optional=False)
            if sp.count > a.count:
                raise c.fail(f"{w}.sparse.count", f"at most the accessor's count {a.count}", sp.count)
            for part in ("indices", "values"):
                sub = _get(sp, part)
                c.obj(sub, f"{w}.sparse.{part}", optional=False)
                c.index(_get(sub, "bufferView"), n["bufferViews"], f"{w}.sparse.{part}.bufferView", optional=False)
                c.natural(_get(sub, "byteOffset"), f"{w}.sparse.{part}.byteOffset")
            if sp.indices.componentType not in (pygltflib.UNSIGNED_BYTE, pygltflib.UNSIGNED_SHORT, pygltflib.UNSIGNED_INT) or isinstance(sp.indices.componentType, bool):
                raise c.fail(f"{w}.sparse.indices.componentType", "5121, 5123 or 5125", sp.indices.componentType)
    for i, im in enumerate(gltf.images):
        c.obj(im, f"images[{i}]", optional=False)
        c.string(im.uri, f"images[{i}].uri")
        c.index(im.bufferView, n["bufferViews"], f"images[{i}].bufferView")
    for i, t in enumerate(gltf.textures):
        c.obj(t, f"textures[{i}]", optional=False)
        c.index(t.source, n["images"], f"textures[{i}].source")
    for i, m in enumerate(gltf.materials):
        w = f"materials[{i}]"
        c.obj(m, w, optional=False)
        c.string(m.name, f"{w}.name")
        c.numbers(m.emissiveFactor, 3, f"{w}.emissiveFactor")
        pbr = m.pbrMetallicRoughness
        c.obj(pbr, f"{w}.pbrMetallicRoughness")
        if pbr is not None:
            c.numbers(pbr.baseColorFactor, 4, f"{w}.pbrMetallicRoughness.baseColorFactor")
            c.number(pbr.roughnessFactor, f"{w}.pbrMetallicRoughness.roughnessFactor")
            c.obj(pbr.baseColorTexture, f"{w}.pbrMetallicRoughness.baseColorTexture")
            if pbr.baseColorTexture is not None:
                c.index(pbr.baseColorTexture.index, n["textures"], f"{w}.pbrMetallicRoughness.baseColorTexture.index", optional=False)
        ext = m.extensions
        if ext is not None and not isinstance(ext, dict):
            raise c.fail(f"{w}.extensions", "a JSON object", ext)
        spec = (ext or {}).get("KHR_materials_specular")
        if spec is not None:
            if not isinstance(spec, dict):
                raise c.fail(f"{w}.extensions.KHR_materials_specular", "a JSON object", spec)
            c.numbers(spec.get("specularColorFactor"), 3, f"{w}.extensions.KHR_materials_specular.specularColorFactor")
    for i, mesh in enumerate(gltf.meshes):
        w = f"meshes[{i}]"
        c.obj(mesh, w, optional=False)
        c.string(mesh.name, f"{w}.name")
        for k, prim in enumerate(c.items(mesh.primitives, f"{w}.primitives")):
            pw = f"{w}.primitives[{k}]"
            c.obj(prim, pw, optional=False)
            c.obj(prim.attributes, f"{pw}.attributes", optional=False)
            for name, value in vars(prim.attributes).items():
                c.index(value, n["accessors"], f"{pw}.attributes.{name}")
            c.index(prim.indices, n["accessors"], f"{pw}.indices")
            c.index(prim.material, n["materials"], f"{pw}.material")
            if prim.mode is not None and (not isinstance(prim.mode, int) or isinstance(prim.mode, bool) or not 0 <= prim.mode <= 6):
                raise c.fail(f"{pw}.mode", "0..6", prim.mode)
            for t, target in enumerate(c.items(prim.targets, f"{pw}.targets")):
                c.obj(target, f"{pw}.targets[{t}]", optional=False, dict_ok=True)
                for name, value in (target if isinstance(target, dict) else vars(target)).items():
                    c.index(value, n["accessors"], f"{pw}.targets[{t}].{name}")
    for i, node in enumerate(gltf.nodes):
        w = f"nodes[{i}]"
        c.obj(node, w, optional=False)
        c.string(node.name, f"{w}.name")
        for k, ch in enumerate(c.items(node.children, f"{w}.children")):
            c.index(ch, n["nodes"], f"{w}.children[{k}]", optional=False)
        c.index(node.mesh, n["meshes"], f"{w}.mesh")
        c.index(node.skin, n["skins"], f"{w}.skin")
        c.numbers(node.matrix, 16, f"{w}.matrix")
        c.numbers(node.translation, 3, f"{w}.translation")
        c.numbers(node.rotation, 4, f"{w}.rotation")
        c.numbers(node.scale, 3, f"{w}.scale")
    for i, sk in enumerate(gltf.skins):
        w = f"skins[{i}]"
        c.obj(sk, w, optional=False)
        for k, j in enumerate(c.items(sk.joints, f"{w}.joints")):
            c.index(j, n["nodes"], f"{w}.joints[{k}]", optional=False)
        c.index(sk.inverseBindMatrices, n["accessors"], f"{w}.inverseBindMatrices")
    if gltf.scene is not None and (not isinstance(gltf.scene, int) or isinstance(gltf.scene, bool)):
        raise c.fail("scene", "an index into scenes", gltf.scene)
    for i, sc in enumerate(gltf.scenes):
        c.obj(sc, f"scenes[{i}]", optional=False)
        for k, r in enumerate(c.items(sc.nodes, f"scenes[{i}].nodes")):
            c.index(r, n["nodes"], f"scenes[{i}].nodes[{k}]", optional=False)
    for i, an in enumerate(gltf.animations):
        w = f"animations[{i}]"
        c.obj(an, w, optional=False)
        c.string(an.name, f"{w}.name")
        samplers = c.items(an.samplers, f"{w}.samplers")
        for k, smp in enumerate(samplers):
            c.obj(smp, f"{w}.samplers[{k}]", optional=False)
            c.index(smp.input, n["accessors"], f"{w}.samplers[{k}].input", optional=False)
            c.index(smp.output, n["accessors"], f"{w}.samplers[{k}].output", optional=False)
            c.string(smp.interpolation, f"{w}.samplers[{k}].interpolation", ("LINEAR", "STEP", "CUBICSPLINE"))
        for k, ch in enumerate(c.items(an.channels, f"{w}.channels")):
            c.obj(ch, f"{w}.channels[{k}]", optional=False)
            c.index(ch.sampler, len(samplers), f"{w}.channels[{k}].sampler", optional=False)
            c.obj(ch.target, f"{w}.channels[{k}].target", optional=False)
            c.index(ch.target.node, n["nodes"], f"{w}.channels[{k}].target.node")
            c.string(ch.target.path, f"{w}.channels[{k}].target.path")
        if an.extras is not None and isinstance(an.extras, dict):
            c.number(an.extras.get("ticksPerSecond"), f"{w}.extras.ticksPerSecond")
            tps = an.extras.get("ticksPerSecond")
            if tps is not None and tps <= 0:
                raise c.fail(f"{w}.extras.ticksPerSecond", "a number > 0", tps)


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
        io, vo = sp.indices.byteOffset or 0, sp.values.byteOffset or 0
        if io + sp.count * idt.itemsize > len(ib) or vo + sp.count * width * dtype.itemsize > len(vb):
            raise FormatError(f"accessor {index}: {sp.count} sparse elements do not fit in their bufferViews", path=path)
        idx = np.frombuffer(ib, idt, count=sp.count, offset=io).astype(np.int64)
        vals = np.frombuffer(vb, dtype, count=sp.count * width, offset=vo).reshape(-1, width)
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
