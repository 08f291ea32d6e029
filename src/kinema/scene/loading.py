"""``kinema.load``: open any supported file, choosing the format from its first bytes.

Formats register here with a sniffing test and the dotted path of their loader, imported only
when used, so ``import kinema`` stays light.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Callable

from ..errors import InputError, MissingFileError, naming
from .scene import Scene

__all__ = ["load", "FORMATS", "Format", "sniff"]


@dataclass(frozen=True)
class Format:
    name: str
    description: str
    sniff: Callable[[bytes], bool]
    loader: str  # "module:function", called as function(path, **options) -> Scene


FORMATS: list[Format] = [
    Format("x", "DirectX .X (text, binary, MSZIP-compressed)", lambda b: b[:4] == b"xof ", "kinema.scene.from_x:load_x"),
    Format("ms3d", "MilkShape 3D", lambda b: b[:10] == b"MS3D000000", "kinema.scene.from_ms3d:load_ms3d"),
    Format("md2", "Quake 2 MD2", lambda b: b[:4] == b"IDP2", "kinema.scene.from_md2:load_md2"),
    Format("gltf", "glTF 2.0 binary", lambda b: b[:4] == b"glTF", "kinema.scene.from_gltf:load_gltf"),
    Format("gltf-json", "glTF 2.0 JSON", lambda b: b.lstrip(b"\xef\xbb\xbf \t\r\n")[:1] == b"{", "kinema.scene.from_gltf:load_gltf"),
]


def sniff(head: bytes) -> Format | None:
    for f in FORMATS:
        if f.sniff(head):
            return f
    return None


def load(path: str | PathLike[str], **options: Any) -> Scene:
    """Load a scene from ``path``; the format comes from the file's header, not its name."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except IsADirectoryError:
        raise InputError("is a directory, not a file", path=path) from None
    except FileNotFoundError:
        raise MissingFileError(path=path) from None
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=path) from None
    fmt = sniff(head)
    if fmt is None:
        shown = head[:8]
        raise InputError(
            "unrecognised file format", path=path, offset=0,
            expected="an .X header 'xof ', 'MS3D000000', 'IDP2', 'glTF' or a glTF JSON '{'", found=repr(shown) if shown else "an empty file",
        )
    module, func = fmt.loader.split(":")
    try:
        loader = getattr(importlib.import_module(module), func)
    except ModuleNotFoundError as e:  # a format whose loader has not landed yet
        raise InputError(f"{fmt.description} files are recognised but not supported yet", path=path) from e
    with naming(path):  # an error raised below the reader (a mesh, a track) says which file it came from
        return loader(path, **options)
