"""The 16-byte .X header: ``xof 0303txt 0032`` = magic, version, format, float size."""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

from ...errors import XFileError

__all__ = ["Header", "parse_header", "FORMATS", "VERSIONS", "FLOAT_SIZES"]

FORMATS = {b"txt ": "txt", b"bin ": "bin", b"tzip": "tzip", b"bzip": "bzip"}
VERSIONS = {b"0302": (3, 2), b"0303": (3, 3)}
FLOAT_SIZES = {b"0032": 32, b"0064": 64}


@dataclass(frozen=True)
class Header:
    version: tuple[int, int] = (3, 3)
    format: str = "txt"
    float_size: int = 32

    @property
    def binary(self) -> bool:
        return self.format in ("bin", "bzip")

    @property
    def compressed(self) -> bool:
        return self.format in ("tzip", "bzip")

    def to_bytes(self) -> bytes:
        fmt = {v: k for k, v in FORMATS.items()}[self.format]
        return b"xof " + b"%02d%02d" % self.version + fmt + b"%04d" % self.float_size


def parse_header(data: bytes, path: str | PathLike[str] | None = None) -> Header:
    """Check and decode the header (errors name what D3DX would: bad type, version, float size)."""
    if len(data) < 16:
        raise XFileError(
            "file too short for an .X header", path=path, offset=0,
            expected="16 header bytes like 'xof 0303txt 0032'", found=f"{len(data)} bytes",
        )
    if data[:4] != b"xof ":
        raise XFileError("bad file type: not an .X file", path=path, offset=0, expected="'xof '", found=repr(data[:4]))
    version = VERSIONS.get(data[4:8])
    if version is None:
        raise XFileError("bad .X file version", path=path, offset=4, expected="0302 or 0303", found=repr(data[4:8]))
    fmt = FORMATS.get(data[8:12])
    if fmt is None:
        raise XFileError("bad .X file type", path=path, offset=8, expected="'txt ', 'bin ', 'tzip' or 'bzip'", found=repr(data[8:12]))
    fsize = FLOAT_SIZES.get(data[12:16])
    if fsize is None:
        raise XFileError("bad .X float size", path=path, offset=12, expected="0032 or 0064", found=repr(data[12:16]))
    return Header(version, fmt, fsize)
