"""Mutation engine shared by the hypothesis fuzz test and the long-run script (run_fuzz.py).

Seeds are small real .X files of every encoding (plus the decompressed binary stream of a
compressed one, so mutations reach the binary tokeniser rather than only the deflate check).
A mutation is ``(op, where, payload)``: flip a byte, insert a payload or a token that matters
to the grammar, delete a run, truncate, duplicate a slice, or overwrite 4 bytes with a count.
The property: reading (and building a scene from) any mutated file raises nothing but
``XFileError``; a file that reads is written back and reads to equal objects.
"""

from __future__ import annotations

from pathlib import Path

from kinema.errors import XFileError
from kinema.io import x
from kinema.io.x import mszip
from kinema.scene.from_x import scene_from_xfile

SEED_FILES = [
    "corpus/x/assimp/models/test_cube_text.x",
    "corpus/x/assimp/models/test_cube_binary.x",
    "corpus/x/assimp/models/test_cube_compressed.x",
    "corpus/x/dxsdk/Media/misc/sphere0.x",
    "corpus/x/dxsdk/Media/misc/Cube.x",
    "corpus/x/dxsdk/Media/Tiger/tiger.x",
    "corpus/x/dxsdk/Direct3D/PostProcess/alley_skybox.x",
    "corpus/x/assimp/models/kwxport_test_cubewithvcolors.x",
    "corpus/x/wine/compressed_template.x",
    "corpus/x/wine/object_complex.x",
    "book/cd/Chap02/Data/route.x",
    "book/cd/Chap11/Data/speech1.x",
]

TOKENS = [
    b";", b",", b";;", b",,", b"{", b"}", b"[", b"]", b"<", b">", b'"', b"0", b"-1", b"4294967295", b"99999999999999999999",
    b"1.5e308", b"1.#QNAN0", b"template", b"array", b"Frame", b"Mesh", b"{ Frame }", b"//", b"#", b"\x00", b"\xff", b"...",
    b"DWORD", b"Frame { " * 40,
    b"\x06\x00\xff\xff\xff\x7f", b"\x07\x00\x10\x00\x00\x00", b"\x01\x00\xff\xff\x00\x00", b"\x02\x00\x03\x00\x00\x00ab",
    b"\x0a\x00", b"\x0b\x00", b"\x14\x00", b"\x13\x00", b"\x1f\x00", b"\x34\x00", b"\x05\x00" + bytes(16),
]

OPS = ("flip", "insert", "token", "delete", "truncate", "duplicate", "count")

#: values the ``value`` op writes (little-endian, 1, 2 or 4 bytes): edge counts and offsets,
#: and float32 NaN, infinities, huge and tiny values (used by the other formats' fuzz, formats.py)
VALUES = [
    0, 1, 2, 3, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF,
    0x7FC00000, 0x7F800000, 0xFF800000, 0x7F7FFFFF, 0xFF7FFFFF, 0x00000001, 0x3F800000, 0xBF800000, 0x4B000000,
]


def seeds(shared: Path) -> list[bytes]:
    out = []
    for rel in SEED_FILES:
        p = shared / rel
        if p.exists():
            data = p.read_bytes()
            out.append(data)
            if data[8:12] == b"bzip":  # its binary payload, uncompressed
                out.append(b"xof 0303bin " + data[12:16] + mszip.decompress(data)[16:])
    return out


def mutate(data: bytes, mutations: list[tuple[str, float, bytes]], keep: int = 16, tokens: list[bytes] = TOKENS) -> bytes:
    """Apply ``mutations`` to ``data``; the first ``keep`` bytes (the format's magic) are not
    changed in place (truncation and ``value``/``count`` overwrites may still reach them)."""
    d = bytearray(data)
    for op, where, payload in mutations:
        n = len(d)
        p = keep + int(where * max(n - keep, 1)) if op != "truncate" else int(where * n)
        if op == "flip" and n > keep:
            d[min(p, n - 1)] ^= (payload[0] if payload else 0x5A) or 1
        elif op == "insert":
            d[p:p] = payload
        elif op == "token":
            d[p:p] = tokens[(payload[0] if payload else 0) % len(tokens)]
        elif op == "delete":
            del d[p : p + 1 + (payload[0] if payload else 3) % 24]
        elif op == "truncate":
            del d[p:]
        elif op == "duplicate":
            q = keep + ((payload[0] if payload else 7) * 37) % max(n - keep, 1)
            d[p:p] = d[q : q + 1 + (payload[1] if len(payload) > 1 else 15) % 64]
        elif op == "count":
            v = int.from_bytes((payload + bytes(4))[:4], "little")
            d[p : p + 4] = v.to_bytes(4, "little")
        elif op == "value":  # an edge value over 1, 2 or 4 bytes, at an aligned offset
            width = (1, 2, 4, 4)[(payload[1] if len(payload) > 1 else 3) % 4]
            p -= p % width
            v = VALUES[(payload[0] if payload else 0) % len(VALUES)] & ((1 << (8 * width)) - 1)
            d[p : p + width] = v.to_bytes(width, "little")
    return bytes(d)


def check(data: bytes) -> str:
    """Apply the property to one input; returns "rejected", "read" or "roundtrip"; raises on a bug."""
    try:
        xf = x.read(data)
    except XFileError:
        return "rejected"
    try:
        scene_from_xfile(xf)
    except XFileError:
        pass
    for fmt in ("txt", "bin"):
        try:
            out = x.write(xf, None, format=fmt, float_size=xf.float_size)
        except XFileError:
            return "read"  # e.g. a name or string the text form cannot hold
        back = x.read(out)
        if not xf.equals(back):
            raise AssertionError(f"{fmt} round trip of a fuzzed file changed its objects")
    return "roundtrip"
