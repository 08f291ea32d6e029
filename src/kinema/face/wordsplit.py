"""Word recognition on both cores: long audio in two overlapping halves, the second in a worker process.

pocketsphinx holds the GIL while it decodes, so a thread cannot help; one long-lived worker
process (started on first use, with its own warm decoder) recognises the second half while the
caller recognises the first. The halves meet at the quietest 150 ms in the middle fifth of the
audio and overlap by :data:`OVERLAP_S` on each side, so each half's language model has context at
the seam; a word belongs to the half that holds its midpoint. Audio under :data:`SPLIT_MIN_S`, a
one-core machine, ``KINEMA_LIPSYNC_WORKERS=0`` or a failed worker: all in the caller's process.
"""

from __future__ import annotations

import atexit
import os
import re
import threading
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np
from numpy.typing import NDArray

__all__ = ["recognize", "split_frame", "stitch", "Words", "SPLIT_MIN_S", "OVERLAP_S"]

#: Shorter audio is recognised in one pass.
SPLIT_MIN_S = 3.0
#: Each half reaches this far past the seam.
OVERLAP_S = 1.0
FRAME = 160  # samples per 10 ms frame at 16 kHz

#: (word, first frame, last frame) of a recognised word.
Words = list[tuple[str, int, int]]

_POOL: ProcessPoolExecutor | None = None
_POOL_LOCK = threading.Lock()
_FILLER = re.compile(r"^(<.*>|\[.*\]|\+\+.*\+\+|\(NULL\))$")
_ALT = re.compile(r"\(\d+\)$")


def split_frame(x16: NDArray[np.generic]) -> int:
    """The seam: the 10 ms frame at the centre of the quietest 150 ms of the middle fifth."""
    n = len(x16) // FRAME
    energy = (np.asarray(x16[: n * FRAME], dtype=np.float64).reshape(n, FRAME) ** 2).mean(axis=1)
    smooth = np.convolve(energy, np.ones(15) / 15.0, mode="same")
    lo, hi = n * 4 // 10, max(n * 6 // 10, n * 4 // 10 + 1)
    return lo + int(np.argmin(smooth[lo:hi]))


def stitch(first: Words, second: Words, seam: int, offset: int) -> str:
    """The words of ``first`` centred before ``seam`` and of ``second`` (frames from ``offset``)
    centred at or after it, fillers and pronunciation variants removed."""
    def words(seg: Words, base: int, keep) -> list[str]:  # type: ignore[no-untyped-def]
        return [_ALT.sub("", w) for w, a, b in seg if not _FILLER.match(w) and keep((a + b) / 2 + base)]

    return " ".join(words(first, 0, lambda m: m < seam) + words(second, offset, lambda m: m >= seam))


def _worker_decode(pcm: bytes) -> Words:
    """In the worker: one utterance through its own warm word decoder."""
    from .lipsync import _decode_words_pcm

    return _decode_words_pcm(pcm)


def _worker_warm() -> bool:
    from .lipsync import _decoder

    _decoder("words")
    return True


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _pool() -> ProcessPoolExecutor | None:
    """The worker, started on first use; None on one core or with ``KINEMA_LIPSYNC_WORKERS=0``."""
    global _POOL
    if _cores() < 2 or os.environ.get("KINEMA_LIPSYNC_WORKERS", "1") == "0":
        return None
    with _POOL_LOCK:
        if _POOL is None:
            import multiprocessing

            _POOL = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
            _POOL.submit(_worker_warm)  # loads the model while the caller works
            atexit.register(_shutdown)
        return _POOL


def _shutdown() -> None:
    global _POOL
    with _POOL_LOCK:
        if _POOL is not None:
            _POOL.shutdown(wait=False, cancel_futures=True)
            _POOL = None


def recognize(pcm: bytes, decode) -> str:  # type: ignore[no-untyped-def]
    """The recognised words of 16 kHz 16-bit mono ``pcm``: ``decode(pcm) -> Words`` in this process
    for the first half (or all of it), the worker for the second half when the audio is long enough."""
    x = np.frombuffer(pcm, dtype="<i2")
    n = len(x) // FRAME
    pool = _pool() if n >= SPLIT_MIN_S * 100 else None
    if pool is None:
        return stitch(decode(pcm), [], n + 1, 0)
    seam = split_frame(x)
    ov = int(OVERLAP_S * 100)
    head, tail = pcm[: min(n, seam + ov) * FRAME * 2], pcm[max(0, seam - ov) * FRAME * 2:]
    fut: Future[Words] | None
    try:
        fut = pool.submit(_worker_decode, tail)
    except Exception:  # a broken pool: the second half is recognised here
        fut = None
    first = decode(head)
    second: Words
    try:
        second = fut.result() if fut is not None else decode(tail)
    except Exception:  # the worker died: the second half here, and a new worker next time
        _shutdown()
        second = decode(tail)
    return stitch(first, second, seam, max(0, seam - ov))
