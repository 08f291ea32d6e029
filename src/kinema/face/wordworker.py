"""The word recogniser's worker process (:mod:`kinema.face.wordsplit`): ``python -m kinema.face.wordworker``.

A plain subprocess rather than :mod:`multiprocessing`, which would import the caller's ``__main__``
script in the worker (and run it again, where it lacks a ``__main__`` guard). Protocol on
stdin/stdout: a request is a little-endian uint32 byte count and that much 16 kHz 16-bit mono PCM;
the answer is a uint32 byte count and a JSON list of ``[word, first frame, last frame, phones]``,
each phone ``[name, first frame, frames]``. The
process ends at the end of its input.
"""

from __future__ import annotations

import json
import struct
import sys
from typing import BinaryIO


def read_exact(f: BinaryIO, n: int) -> bytes | None:
    """``n`` bytes from ``f``, or None at the end of the stream."""
    chunks, got = [], 0
    while got < n:
        b = f.read(n - got)
        if not b:
            return None
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def serve(inp: BinaryIO, out: BinaryIO) -> None:
    """Answer requests until the end of ``inp``."""
    from .lipsync import _decode_words_pcm, _decoder

    _decoder("words")  # load the model before the first request arrives
    while True:
        head = read_exact(inp, 4)
        if head is None:
            return
        pcm = read_exact(inp, struct.unpack("<I", head)[0])
        if pcm is None:
            return
        body = json.dumps(_decode_words_pcm(pcm)).encode()
        out.write(struct.pack("<I", len(body)) + body)
        out.flush()


if __name__ == "__main__":
    serve(sys.stdin.buffer, sys.stdout.buffer)
