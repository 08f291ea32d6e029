"""MilkShape 3D ``.ms3d`` binary files parsed into NumPy structured arrays (spec ch04-06 §3.1).

Layout (little-endian, packed): header ``"MS3D000000"`` + int32 version (3 or 4); vertices,
triangles, groups, materials, animation header (fps, current time, total frames), joints with
rotation and position keys. MilkShape 1.8 appends optional blocks, read when present: comments
(sub-version 1), vertex extras (sub-version 1-3: three more bone ids and weights in percent),
joint extras (colour), model extras. Every read is bounds-checked; bad input raises
:class:`~kinema.errors.FormatError` with the byte offset.

Values are as stored: right-handed, Euler angles in radians, key times in seconds. The scene
builder (:mod:`kinema.scene.from_ms3d`) does the conversions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError

__all__ = ["MS3DFile", "MS3DGroup", "MS3DJoint", "parse_ms3d", "read_ms3d", "VERTEX", "TRIANGLE", "MATERIAL", "MAGIC"]

MAGIC = b"MS3D000000"

VERTEX = np.dtype([("flags", "u1"), ("position", "<f4", (3,)), ("bone", "i1"), ("ref_count", "u1")])
TRIANGLE = np.dtype(
    [
        ("flags", "<u2"),
        ("vertices", "<u2", (3,)),
        ("normals", "<f4", (3, 3)),
        ("u", "<f4", (3,)),
        ("v", "<f4", (3,)),
        ("smoothing_group", "u1"),
        ("group", "u1"),
    ]
)
MATERIAL = np.dtype(
    [
        ("name", "S32"),
        ("ambient", "<f4", (4,)),
        ("diffuse", "<f4", (4,)),
        ("specular", "<f4", (4,)),
        ("emissive", "<f4", (4,)),
        ("shininess", "<f4"),
        ("transparency", "<f4"),
        ("mode", "i1"),
        ("texture", "S128"),
        ("alphamap", "S128"),
    ]
)
KEY = np.dtype([("time", "<f4"), ("value", "<f4", (3,))])
_JOINT_HEAD = np.dtype(
    [("flags", "u1"), ("name", "S32"), ("parent", "S32"), ("rotation", "<f4", (3,)), ("position", "<f4", (3,)), ("n_rot", "<u2"), ("n_pos", "<u2")]
)
assert VERTEX.itemsize == 15 and TRIANGLE.itemsize == 70 and MATERIAL.itemsize == 361 and _JOINT_HEAD.itemsize == 93


def _text(b: bytes) -> str:
    """A fixed-size char field: up to the first NUL, Latin-1 (MilkShape writes 8-bit ANSI)."""
    return b.split(b"\0", 1)[0].decode("latin-1")


@dataclass(eq=False)
class MS3DGroup:
    flags: int
    name: str
    triangles: NDArray[np.uint16]
    material: int  # -1: none
    comment: str = ""


@dataclass(eq=False)
class MS3DJoint:
    flags: int
    name: str
    parent: str  # "" for a root
    rotation: NDArray[np.float32]  # Euler angles x, y, z (radians), applied x then y then z
    position: NDArray[np.float32]
    rotation_keys: NDArray  # KEY records: time (s), Euler angles
    position_keys: NDArray  # KEY records: time (s), translation (relative to the joint's position)
    comment: str = ""
    color: NDArray[np.float32] | None = None


@dataclass(eq=False)
class MS3DFile:
    """Everything an .ms3d file holds, as read."""

    version: int
    vertices: NDArray  # VERTEX records
    triangles: NDArray  # TRIANGLE records
    groups: list[MS3DGroup]
    materials: NDArray  # MATERIAL records
    fps: float
    current_time: float
    total_frames: int
    joints: list[MS3DJoint]
    #: MilkShape 1.8 vertex extras: ``(V, 3)`` extra bone ids (-1 = none) and weights (percent),
    #: or ``None`` when the file has none.
    extra_bones: NDArray[np.int8] | None = None
    extra_weights: NDArray[np.uint8] | None = None
    vertex_extra_version: int = 0
    comment: str = ""
    material_comments: list[str] = field(default_factory=list)
    trailing: int = 0  # bytes left unread at the end

    def material_name(self, i: int) -> str:
        return _text(self.materials["name"][i])

    def material_texture(self, i: int) -> str:
        return _text(self.materials["texture"][i])


class _Reader:
    def __init__(self, data: bytes, path: str | PathLike[str] | None) -> None:
        self.data = memoryview(data)
        self.pos = 0
        self.path = path

    def fail(self, message: str, **kw: str) -> FormatError:
        return FormatError(message, path=self.path, offset=self.pos, **kw)

    @property
    def left(self) -> int:
        return len(self.data) - self.pos

    def take(self, n: int, what: str) -> memoryview:
        if n < 0 or self.left < n:
            raise self.fail(f"truncated MS3D file while reading {what}", expected=f"{n} more bytes", found=f"{self.left}")
        b = self.data[self.pos : self.pos + n]
        self.pos += n
        return b

    def array(self, dtype: np.dtype, count: int, what: str) -> NDArray:
        b = self.take(dtype.itemsize * count, what)
        return np.frombuffer(b, dtype=dtype, count=count).copy()

    def scalar(self, fmt: str, what: str) -> int | float:
        dt = np.dtype(fmt)
        return self.array(dt, 1, what)[0].item()


def _finite(r: _Reader, records: NDArray, fields: tuple[str, ...], start: int, what: str, one: bool = False) -> None:
    """Every float of ``fields`` in ``records`` (read at ``start``) is finite, else a FormatError at the record."""
    if not len(records):
        return
    ok = np.ones(len(records), dtype=bool)
    for name in fields:
        ok &= np.isfinite(records[name].reshape(len(records), -1)).all(axis=1)
    if not ok.all():
        bad = int(np.argmin(ok))
        field = next(n for n in fields if not np.isfinite(records[n][bad]).all())
        r.pos = start + bad * records.dtype.itemsize
        label = what if one else f"{what} {bad}"
        raise r.fail(f"{label} has a non-finite {field}", expected="finite float32 values", found=str(records[field][bad].tolist()))


def _comments(r: _Reader, n_items: int, what: str) -> list[str]:
    out = [""] * n_items
    count = int(r.scalar("<u4", f"{what} comment count"))
    for _ in range(count):
        index = int(r.scalar("<i4", f"{what} comment index"))
        length = int(r.scalar("<i4", f"{what} comment length"))
        text = bytes(r.take(length, f"{what} comment")).split(b"\0", 1)[0].decode("latin-1")
        if 0 <= index < n_items:
            out[index] = text
    return out


def parse_ms3d(data: bytes, path: str | PathLike[str] | None = None) -> MS3DFile:
    """Parse the bytes of an .ms3d file."""
    r = _Reader(data, path)
    magic = bytes(r.take(10, "the header"))
    if magic != MAGIC:
        r.pos = 0
        raise r.fail("not a MilkShape 3D file", expected="'MS3D000000'", found=repr(magic))
    version = int(r.scalar("<i4", "the version"))
    if version not in (3, 4):
        r.pos -= 4
        raise r.fail(f"unsupported MS3D version {version}", expected="3 or 4")
    nv = int(r.scalar("<u2", "the vertex count"))
    vert_at = r.pos
    vertices = r.array(VERTEX, nv, f"{nv} vertices")
    _finite(r, vertices, ("position",), vert_at, "vertex")
    nt = int(r.scalar("<u2", "the triangle count"))
    tri_at = r.pos
    triangles = r.array(TRIANGLE, nt, f"{nt} triangles")
    _finite(r, triangles, ("normals", "u", "v"), tri_at, "triangle")
    if nt and int(triangles["vertices"].max()) >= nv:
        bad = int(np.flatnonzero((triangles["vertices"] >= nv).any(axis=1))[0])
        r.pos = tri_at + bad * TRIANGLE.itemsize
        raise r.fail(f"triangle {bad} refers to vertex {int(triangles['vertices'][bad].max())}", expected=f"indices below {nv}")
    ng = int(r.scalar("<u2", "the group count"))
    groups: list[MS3DGroup] = []
    group_mat_at: list[int] = []
    for g in range(ng):
        flags = int(r.scalar("u1", f"group {g}"))
        name = _text(bytes(r.take(32, f"group {g} name")))
        n = int(r.scalar("<u2", f"group {g} triangle count"))
        at = r.pos
        tris = r.array(np.dtype("<u2"), n, f"group {g} triangles")
        if n and int(tris.max()) >= nt:
            r.pos = at
            raise r.fail(f"group {name!r} refers to triangle {int(tris.max())}", expected=f"indices below {nt}")
        mat_at = r.pos
        mat = int(r.scalar("i1", f"group {g} material"))
        groups.append(MS3DGroup(flags, name, tris, mat))
        group_mat_at.append(mat_at)
    if nt and ng and int(triangles["group"].max()) >= ng:
        raise FormatError(f"a triangle refers to group {int(triangles['group'].max())} of {ng}", path=path, offset=tri_at)
    nm = int(r.scalar("<u2", "the material count"))
    mat_at = r.pos
    materials = r.array(MATERIAL, nm, f"{nm} materials")
    _finite(r, materials, ("ambient", "diffuse", "specular", "emissive", "shininess", "transparency"), mat_at, "material")
    for g, at in zip(groups, group_mat_at):
        if g.material >= nm:
            raise FormatError(f"group {g.name!r} refers to material {g.material} of {nm}", path=path, offset=at,
                              expected=f"-1 (none) or below {nm}")
    fps_at = r.pos
    fps = float(r.scalar("<f4", "the animation fps"))
    if not np.isfinite(fps):
        r.pos = fps_at
        raise r.fail(f"animation fps is {fps}", expected="a finite number")
    current = float(r.scalar("<f4", "the current time"))
    total = int(r.scalar("<i4", "the total frame count"))
    nj = int(r.scalar("<u2", "the joint count"))
    joints: list[MS3DJoint] = []
    for j in range(nj):
        at = r.pos
        head_rec = r.array(_JOINT_HEAD, 1, f"joint {j}")
        _finite(r, head_rec, ("rotation", "position"), at, f"joint {j}", one=True)
        head = head_rec[0]
        at = r.pos
        rk = r.array(KEY, int(head["n_rot"]), f"joint {j} rotation keys")
        _finite(r, rk, ("time", "value"), at, f"joint {j} rotation key")
        at = r.pos
        pk = r.array(KEY, int(head["n_pos"]), f"joint {j} position keys")
        _finite(r, pk, ("time", "value"), at, f"joint {j} position key")
        joints.append(
            MS3DJoint(int(head["flags"]), _text(head["name"]), _text(head["parent"]), head["rotation"].copy(), head["position"].copy(), rk, pk)
        )
    if nv and int(vertices["bone"].max(initial=-1)) >= nj:
        bad = int(np.argmax(vertices["bone"] >= nj))
        raise FormatError(f"vertex {bad} refers to joint {int(vertices['bone'][bad])} of {nj}", path=path,
                          offset=vert_at + bad * VERTEX.itemsize + 13, expected=f"-1 (none) or below {nj}")
    out = MS3DFile(version, vertices, triangles, groups, materials, fps, current, total, joints)
    _extras(r, out)
    out.trailing = r.left
    return out


def _extras(r: _Reader, f: MS3DFile) -> None:
    """MilkShape 1.8 optional blocks; a malformed tail is an error, a missing one is fine."""
    if r.left < 4:
        return
    sub = int(r.scalar("<i4", "the comment sub-version"))
    if sub != 1:
        r.pos -= 4
        return
    for g, c in zip(f.groups, _comments(r, len(f.groups), "group")):
        g.comment = c
    f.material_comments = _comments(r, len(f.materials), "material")
    for j, c in zip(f.joints, _comments(r, len(f.joints), "joint")):
        j.comment = c
    has_model = int(r.scalar("<i4", "the model comment flag"))
    if has_model:
        length = int(r.scalar("<i4", "the model comment length"))
        f.comment = bytes(r.take(length, "the model comment")).split(b"\0", 1)[0].decode("latin-1")
    if r.left < 4:
        return
    sub = int(r.scalar("<i4", "the vertex-extra sub-version"))
    if sub not in (1, 2, 3):
        r.pos -= 4
        return
    nv = len(f.vertices)
    extra = 4 * (sub - 1)
    rec = np.dtype([("bones", "i1", (3,)), ("weights", "u1", (3,)), ("extra", "u1", (extra,))]) if extra else np.dtype([("bones", "i1", (3,)), ("weights", "u1", (3,))])
    vx = r.array(rec, nv, "vertex extras")
    f.extra_bones = vx["bones"].copy()
    f.extra_weights = vx["weights"].copy()
    f.vertex_extra_version = sub
    nj = len(f.joints)
    if nv and int(f.extra_bones.max(initial=-1)) >= nj:
        raise FormatError(f"a vertex extra refers to joint {int(f.extra_bones.max())} of {nj}", path=r.path)
    if r.left < 4:
        return
    sub = int(r.scalar("<i4", "the joint-extra sub-version"))
    if sub != 1 or r.left < 12 * nj:
        r.pos -= 4
        return
    colors = r.array(np.dtype(("<f4", (3,))), nj, "joint colours")
    for j, c in zip(f.joints, colors):
        j.color = c


def read_ms3d(path: str | PathLike[str]) -> MS3DFile:
    """Read and parse an .ms3d file."""
    p = Path(path)
    return parse_ms3d(p.read_bytes(), p)
