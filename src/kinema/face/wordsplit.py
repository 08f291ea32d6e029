"""Word recognition on both cores: long audio in two overlapping halves, the second in a worker process.

pocketsphinx holds the GIL while it decodes, so a thread cannot help; one long-lived worker
process (:mod:`kinema.face.wordworker`, started on first use, with its own warm decoder)
recognises and aligns the second half while the caller does the first. The halves meet at the
quietest 150 ms in the middle fifth of the audio and overlap by :data:`OVERLAP_S` on each side, so
each half's language model has context at the seam; a word (with its phones) belongs to the half
that holds its midpoint. Audio under :data:`SPLIT_MIN_S`, a one-core machine,
``KINEMA_LIPSYNC_WORKERS=0`` or a failed worker: all in the caller's process.
"""

from __future__ import annotations

import atexit
import json
import os
import re
import struct
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..cpus import usable_cpus
from .wordworker import read_exact

__all__ = ["recognize", "split_frame", "stitch", "text_of", "spelling", "is_filler", "worker", "Worker", "Words", "SPLIT_MIN_S", "OVERLAP_S"]

#: Shorter audio is recognised in one pass.
SPLIT_MIN_S = 3.0
#: Each half reaches this far past the seam.
OVERLAP_S = 1.0
FRAME = 160  # samples per 10 ms frame at 16 kHz

#: Recognised words: (word, first frame, last frame, phones), each phone (name, first frame, frames);
#: the phones are empty where the hypothesis could not be aligned.
Words = list[tuple[str, int, int, list[tuple[str, int, int]]]]

_FILLER = re.compile(r"^(<.*>|\[.*\]|\+\+.*\+\+|\(NULL\))$")
_ALT = re.compile(r"\(\d+\)$")


def split_frame(x16: NDArray[np.generic]) -> int:
    """The seam: the 10 ms frame at the centre of the quietest 150 ms of the middle fifth."""
    n = len(x16) // FRAME
    energy = (np.asarray(x16[: n * FRAME], dtype=np.float64).reshape(n, FRAME) ** 2).mean(axis=1)
    smooth = np.convolve(energy, np.ones(15) / 15.0, mode="same")
    lo, hi = n * 4 // 10, max(n * 6 // 10, n * 4 // 10 + 1)
    return lo + int(np.argmin(smooth[lo:hi]))


def stitch(first: Words, second: Words, seam: int, offset: int) -> Words:
    """The words of ``first`` centred before ``seam`` and of ``second`` (frames from ``offset``,
    made absolute) centred at or after it."""
    def shifted(w: tuple[str, int, int, list[tuple[str, int, int]]]):  # type: ignore[no-untyped-def]
        return (w[0], w[1] + offset, w[2] + offset, [(p, a + offset, n) for p, a, n in w[3]])

    return [w for w in first if (w[1] + w[2]) / 2 < seam] + [shifted(w) for w in second if (w[1] + w[2]) / 2 + offset >= seam]


def is_filler(word: str) -> bool:
    """Sentence marks, silence and noise "words" (``<s>``, ``<sil>``, ``[NOISE]``, ``++UH++``)."""
    return bool(_FILLER.match(word))


def spelling(word: str) -> str:
    """A dictionary entry's word without its pronunciation-variant mark (``the(2)`` -> ``the``)."""
    return _ALT.sub("", word)


def text_of(words: Words) -> str:
    """The words as text: fillers and pronunciation variants (``the(2)``) removed."""
    return " ".join(spelling(w[0]) for w in words if not is_filler(w[0]))


class Worker:
    """One ``python -m kinema.face.wordworker`` process with its own warm decoder."""

    def __init__(self) -> None:
        import kinema

        env = dict(os.environ)
        root = str(Path(kinema.__file__).resolve().parents[1])  # where this kinema is imported from
        env["PYTHONPATH"] = os.pathsep.join([root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        self.proc = subprocess.Popen([sys.executable, "-m", "kinema.face.wordworker"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        self.lock = threading.Lock()  # one request at a time
        try:  # a request fits the pipe even while the worker still loads its model (Linux)
            import fcntl

            fcntl.fcntl(self.proc.stdin.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)  # type: ignore[union-attr]
        except (ImportError, OSError):
            pass

    def send(self, pcm: bytes) -> None:
        """Ask for the aligned words of ``pcm`` (returns once the worker has the request; it decodes on)."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(struct.pack("<I", len(pcm)) + pcm)
        self.proc.stdin.flush()

    def receive(self) -> Words:
        """The answer to the last :meth:`send` (waits for it)."""
        assert self.proc.stdout is not None
        head = read_exact(self.proc.stdout, 4)
        body = read_exact(self.proc.stdout, struct.unpack("<I", head)[0]) if head is not None else None
        if body is None:
            raise RuntimeError(f"the word recogniser's worker ended (exit status {self.proc.poll()})")
        return [(str(w), int(a), int(b), [(str(p), int(s), int(n)) for p, s, n in ph]) for w, a, b, ph in json.loads(body)]

    def close(self) -> None:
        try:
            if self.proc.stdin is not None:
                self.proc.stdin.close()
            self.proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()


_WORKER: Worker | None = None
_WORKER_LOCK = threading.Lock()
_WARNED = False


def _cores() -> int:
    return usable_cpus()


def worker() -> Worker | None:
    """The worker, started on first use; None on one core or with ``KINEMA_LIPSYNC_WORKERS=0``."""
    global _WORKER
    if _cores() < 2 or os.environ.get("KINEMA_LIPSYNC_WORKERS", "1") == "0":
        return None
    with _WORKER_LOCK:
        if _WORKER is None:
            try:
                _WORKER = Worker()
            except OSError as e:
                _warn(e)
                return None
            atexit.register(_shutdown)
        return _WORKER


def _shutdown() -> None:
    global _WORKER
    with _WORKER_LOCK:
        if _WORKER is not None:
            _WORKER.close()
            _WORKER = None


def _failed(e: Exception) -> None:
    _shutdown()  # a new worker next time
    _warn(e)


def _warn(e: Exception) -> None:
    global _WARNED
    if not _WARNED:
        _WARNED = True
        warnings.warn(f"lip sync: the second core's word recogniser failed ({e}); recognising on one core", RuntimeWarning, stacklevel=3)


def recognize(pcm: bytes, decode) -> Words:  # type: ignore[no-untyped-def]
    """The recognised, aligned words of 16 kHz 16-bit mono ``pcm``: ``decode(pcm) -> Words`` in this process
    for the first half (or all of it), the worker for the second half when the audio is long enough."""
    x = np.frombuffer(pcm, dtype="<i2")
    n = len(x) // FRAME
    w = worker() if n >= SPLIT_MIN_S * 100 else None
    if w is None:
        return decode(pcm)
    seam = split_frame(x)
    ov = int(OVERLAP_S * 100)
    head, tail = pcm[: min(n, seam + ov) * FRAME * 2], pcm[max(0, seam - ov) * FRAME * 2:]
    with w.lock:
        try:
            w.send(tail)  # before this process's decoder takes the GIL for the first half
            sent = True
        except OSError as e:
            _failed(e)
            sent = False
        try:
            first = decode(head)
        except BaseException:
            if sent:  # its answer would be read as the next request's
                _shutdown()
            raise
        second: Words | None = None
        if sent:
            try:
                second = w.receive()
            except (OSError, RuntimeError, ValueError) as e:
                _failed(e)
    if second is None:
        second = decode(tail)
    return stitch(first, second, seam, max(0, seam - ov))
