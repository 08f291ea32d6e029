"""Quake 2 ``.md2`` files parsed into NumPy arrays (spec ch04-06 §3.3).

Layout (little-endian): a 68-byte header of 17 int32 -- ident ``"IDP2"``, version 8, skin width
and height, frame size, the counts of skins, vertices, texture coordinates, triangles, GL
commands and frames, then the offsets of skins, texture coordinates, triangles, frames, GL
commands and the end. Skins are 64-byte names; texture coordinates ``int16 s, t`` in texels;
triangles ``uint16 vertex[3], st[3]``; each frame ``float scale[3], translate[3], char name[16]``
and per vertex ``uint8 v[3], normal index``, position ``v·scale + translate``. GL commands are
not read.

Everything is checked before use -- ident and version, counts against the Quake 2 limits, every
block inside the file, the frame size, indices in range, vertices present when triangles are --
and bad input raises :class:`~kinema.errors.FormatError` with the byte offset. Values are as
stored (Quake's right-handed, Z-up axes); :mod:`kinema.scene.from_md2` converts them.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError

__all__ = ["MD2File", "read_md2", "parse_md2", "MAGIC", "VERSION", "HEADER_FIELDS", "LIMITS"]

MAGIC = b"IDP2"
VERSION = 8
HEADER_FIELDS = (
    "ident", "version", "skin_width", "skin_height", "frame_size", "num_skins", "num_vertices", "num_st", "num_tris",
    "num_glcmds", "num_frames", "ofs_skins", "ofs_st", "ofs_tris", "ofs_frames", "ofs_glcmds", "ofs_end",
)
#: upper bounds of the counts: Quake 2's own (qfiles.h) times 16, so larger fan-made models load
#: while garbage headers are still caught before anything is allocated
LIMITS = {"num_skins": 32 * 16, "num_vertices": 2048 * 16, "num_st": 2048 * 16, "num_tris": 4096 * 16, "num_frames": 512 * 16, "num_glcmds": 16384 * 64}
_TRI = np.dtype([("vertices", "<u2", (3,)), ("st", "<u2", (3,))])


@dataclass(eq=False)
class MD2File:
    """The decoded arrays of one .md2 file (``frames`` decoded to float positions)."""

    skin_width: int
    skin_height: int
    skins: list[str]
    st: NDArray[np.int16]  # (num_st, 2) texels
    tri_vertices: NDArray[np.int32]  # (num_tris, 3)
    tri_st: NDArray[np.int32]  # (num_tris, 3)
    frame_names: list[str]
    positions: NDArray[np.float32]  # (num_frames, num_vertices, 3), Quake axes
    normal_indices: NDArray[np.uint8]  # (num_frames, num_vertices)
    num_glcmds: int = 0

    @property
    def n_frames(self) -> int:
        return len(self.frame_names)

    @property
    def n_vertices(self) -> int:
        return self.positions.shape[1]

    @property
    def n_triangles(self) -> int:
        return len(self.tri_vertices)


def _text(b: bytes) -> str:
    return b.split(b"\0", 1)[0].decode("latin-1")


def parse_md2(data: bytes, path: str | PathLike[str] | None = None) -> MD2File:
    """Decode the bytes of an .md2 file (see the module docstring for what is checked)."""
    size = len(data)

    def fail(msg: str, offset: int | None = None, **kw: str) -> FormatError:
        return FormatError(f"MD2: {msg}", path=path, offset=offset, **kw)

    if size < 68:
        raise fail(f"file of {size} bytes is shorter than the 68-byte header", 0)
    if data[:4] != MAGIC:
        raise fail("bad ident", 0, expected="'IDP2'", found=repr(data[:4]))
    h = dict(zip(HEADER_FIELDS, np.frombuffer(data, "<i4", 17, 0).tolist()))
    if h["version"] != VERSION:
        raise fail(f"unsupported version {h['version']}", 4, expected="8")
    for i, name in enumerate(HEADER_FIELDS[2:], start=2):
        if h[name] < 0:
            raise fail(f"header field {name} is negative ({h[name]})", 4 * i)
    for name, hi in LIMITS.items():
        if h[name] > hi:
            raise fail(f"{name} = {h[name]} is out of range", 4 * HEADER_FIELDS.index(name), expected=f"at most {hi}")
    nv, nt, nst, nf = h["num_vertices"], h["num_tris"], h["num_st"], h["num_frames"]
    if nt and nv == 0:
        raise fail(f"{nt} triangles but no vertices", 4 * HEADER_FIELDS.index("num_vertices"), expected="num_vertices > 0 when num_tris > 0")
    if nt and nst == 0:
        raise fail(f"{nt} triangles but no texture coordinates", 4 * HEADER_FIELDS.index("num_st"), expected="num_st > 0 when num_tris > 0")
    if nf == 0:
        raise fail("no frames", 4 * HEADER_FIELDS.index("num_frames"), expected="num_frames > 0")
    if h["frame_size"] != 40 + 4 * nv:
        raise fail(f"frame size {h['frame_size']} does not fit {nv} vertices", 16, expected=f"{40 + 4 * nv} (40 + 4 x num_vertices)")
    if h["ofs_end"] > size:
        raise fail(f"ofs_end {h['ofs_end']} is past the end of the {size}-byte file (truncated?)", 64, expected=f"at most {size}")
    for ofs, count, item, what in (("ofs_skins", "num_skins", 64, "skins"), ("ofs_st", "num_st", 4, "texture coordinates"),
                                   ("ofs_tris", "num_tris", 12, "triangles"), ("ofs_frames", "num_frames", h["frame_size"], "frames"),
                                   ("ofs_glcmds", "num_glcmds", 4, "GL commands")):
        start, n = h[ofs], h[count] * item
        if n and (start < 68 or start + n > size):
            raise fail(f"{what} block at {start}..{start + n} lies outside the file (68..{size})", 4 * HEADER_FIELDS.index(ofs))
    skins = [_text(data[h["ofs_skins"] + 64 * i : h["ofs_skins"] + 64 * (i + 1)]) for i in range(h["num_skins"])]
    st = np.frombuffer(data, "<i2", 2 * nst, h["ofs_st"]).reshape(nst, 2).copy() if nst else np.zeros((0, 2), np.int16)
    tris = np.frombuffer(data, _TRI, nt, h["ofs_tris"]) if nt else np.zeros(0, _TRI)
    tv = tris["vertices"].astype(np.int32)
    ts = tris["st"].astype(np.int32)
    if nt and int(tv.max()) >= nv:
        bad = int(np.argmax(tv.max(axis=1) >= nv))
        raise fail(f"triangle {bad} uses vertex {int(tv[bad].max())} of {nv}", h["ofs_tris"] + 12 * bad, expected=f"indices below {nv}")
    if nt and int(ts.max()) >= nst:
        bad = int(np.argmax(ts.max(axis=1) >= nst))
        raise fail(f"triangle {bad} uses texture coordinate {int(ts[bad].max())} of {nst}", h["ofs_tris"] + 12 * bad + 6, expected=f"indices below {nst}")
    fs = h["frame_size"]
    raw = np.frombuffer(data, np.uint8, nf * fs, h["ofs_frames"]).reshape(nf, fs)
    head = raw[:, :24].copy().view("<f4").reshape(nf, 6)
    scale, translate = head[:, :3], head[:, 3:]
    if not (np.all(np.isfinite(scale)) and np.all(np.isfinite(translate))):
        bad = int(np.argmax(~np.all(np.isfinite(head), axis=1)))
        raise fail(f"frame {bad} has a non-finite scale or translation", h["ofs_frames"] + fs * bad)
    names = [_text(bytes(raw[f, 24:40])) for f in range(nf)]
    verts = raw[:, 40:].reshape(nf, nv, 4)
    with np.errstate(over="ignore", invalid="ignore"):
        positions = verts[:, :, :3].astype(np.float32) * scale[:, None, :] + translate[:, None, :]
    if not np.all(np.isfinite(positions)):
        bad = int(np.argmax(~np.all(np.isfinite(positions.reshape(nf, -1)), axis=1)))
        raise fail(f"frame {bad} decodes to non-finite vertex positions (scale or translation too large)",
                   h["ofs_frames"] + fs * bad, expected="finite float32 positions")
    return MD2File(h["skin_width"], h["skin_height"], skins, st, tv, ts, names, positions.astype(np.float32),
                   verts[:, :, 3].copy(), h["num_glcmds"])


def read_md2(path: str | PathLike[str]) -> MD2File:
    """Read and decode an .md2 file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read: {e.strerror or e}", path=p) from None
    return parse_md2(data, p)
