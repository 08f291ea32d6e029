"""The book's ``ClothMasses`` and ``ClothSprings`` .X templates (spec ch12-14 §2.10): cloth data in .X files.

Objects are found by template **GUID** anywhere in the file (the book's parser recurses through
every data object) and applied in file order as ``cClothMesh::ParseObject`` does: the last
``ClothSprings`` wins (each replaces all springs); a ``ClothMasses`` whose count differs from the
mesh's points is ignored (CD) by :meth:`kinema.physics.Cloth.apply_xcloth`.

>>> from kinema.physics import xcloth
>>> data = xcloth.write_cloth([1, 0, 0, 1, 1, 1], [(0, 1), (1, 2), (2, 0)], format="bin")
>>> xcloth.read_cloth(data).springs.tolist()
[[0, 1], [1, 2], [2, 0]]
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "CLOTH_MASSES_GUID", "CLOTH_SPRINGS_GUID", "ClothData", "cloth_data", "cloth_from_xfile", "cloth_from_scene",
    "masses_xobject", "springs_xobject", "read_cloth", "write_cloth",
]

#: ``DEFINE_GUID(ClothMasses, 0xf5ad0f93, 0x9bf2, 0x4bcf, 0xb7, 0xcf, 0xd6, 0x8c, 0xd6, 0xb5, 0x41, 0x56)``
CLOTH_MASSES_GUID = uuid.UUID("F5AD0F93-9BF2-4bcf-B7CF-D68CD6B54156")
#: ``DEFINE_GUID(ClothSprings, 0x8c08b088, 0x728e, 0x46c8, 0xbe, 0x87, 0x72, 0x67, 0x2b, 0x81, 0xdb, 0x11)``
CLOTH_SPRINGS_GUID = uuid.UUID("8C08B088-728E-46c8-BE87-72672B81DB11")


@dataclass
class ClothData:
    """What a file says about its cloth: ``masses (N,)`` float (0 = pinned) and ``springs (S, 2)``
    point pairs, each ``None`` when the file has no such object (the last object of each kind)."""

    masses: NDArray[np.float64] | None = None
    springs: NDArray[np.int64] | None = None

    def __iter__(self):  # (masses, springs), for Cloth.from_mesh(xcloth=...)
        return iter((self.masses, self.springs))


def _guid(obj: Any) -> uuid.UUID | None:
    return getattr(obj, "guid", None)


def _masses(obj: Any) -> NDArray[np.float64]:
    v = obj.values
    n = int(v["NumPoints"])
    m = np.asarray(v["Mass"], np.float64).reshape(-1)
    if len(m) != n:
        raise InputError(f"ClothMasses {obj.name or ''}: NumPoints {n} but {len(m)} masses")
    return m


def _springs(obj: Any) -> NDArray[np.int64]:
    v = obj.values
    ns, nv = int(v["NumSprings"]), int(v["NumVertices"])
    idx = np.asarray(v["Vertex"], np.int64).reshape(-1)
    if nv != 2 * ns:
        raise InputError(f"ClothSprings {obj.name or ''}: NumVertices must be 2·NumSprings",
                         expected=str(2 * ns), found=str(nv))
    return idx.reshape(ns, 2)


def cloth_data(objects: Iterable[Any]) -> ClothData:
    """Fold ``ClothMasses``/``ClothSprings`` objects (in file order) into :class:`ClothData`."""
    out = ClothData()
    for o in objects:
        g = _guid(o)
        if g == CLOTH_MASSES_GUID:
            out.masses = _masses(o)
        elif g == CLOTH_SPRINGS_GUID:
            out.springs = _springs(o)
    return out


def cloth_from_xfile(xfile: Any) -> ClothData:
    """The cloth data of an :class:`kinema.io.x.XFile` (every depth, file order)."""
    return cloth_data(o for o, _parent, _depth, is_ref in xfile.walk() if not is_ref)


def cloth_from_scene(scene: Any) -> ClothData:
    """The cloth data of a :class:`kinema.scene.Scene` loaded from .X (its ``extras``, by GUID)."""
    return cloth_data(o for group in scene.extras.values() if isinstance(group, list) for o in group)


def masses_xobject(masses: ArrayLike, name: str | None = None) -> Any:
    from ..io import x as xio

    m = np.asarray(masses, np.float32).reshape(-1)
    reg = xio.TemplateRegistry.standard()
    return xio.XObject(reg["ClothMasses"], name, {"NumPoints": len(m), "Mass": m}, [])


def springs_xobject(springs: ArrayLike, name: str | None = None) -> Any:
    from ..io import x as xio

    s = np.asarray(springs, np.int64).reshape(-1, 2)
    if len(s) and s.min() < 0:
        raise InputError("ClothSprings: negative point index")
    reg = xio.TemplateRegistry.standard()
    return xio.XObject(reg["ClothSprings"], name, {"NumSprings": len(s), "NumVertices": 2 * len(s),
                                                  "Vertex": s.reshape(-1).astype(np.uint32)}, [])


def read_cloth(source: str | os.PathLike[str] | bytes) -> ClothData:
    """Read the cloth data of an .X file (a path or its bytes) in any encoding."""
    from ..io import x as xio

    return cloth_from_xfile(xio.read(source))


def write_cloth(masses: ArrayLike | None, springs: ArrayLike | None, path: str | os.PathLike[str] | None = None, *,
                format: str = "txt", float_size: int = 32, extra: Iterable[Any] = (), force: bool = False) -> bytes | None:
    """Write ``ClothMasses``/``ClothSprings`` (after ``extra`` objects, e.g. the mesh) declaring both templates."""
    from ..io import x as xio

    objs = list(extra)
    if masses is not None:
        objs.append(masses_xobject(masses))
    if springs is not None:
        objs.append(springs_xobject(springs))
    if path is not None:
        from ..outputs import atomic_output

        with atomic_output(path, force=force) as tmp:
            xio.write(objs, tmp, format=format, float_size=float_size)
        return None
    return xio.write(objs, None, format=format, float_size=float_size)
