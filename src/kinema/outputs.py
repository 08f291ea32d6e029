"""Outputs that are never left half-written: write to a temporary file beside the target, then rename.
Derived files kinema keeps between runs go to :func:`cache_folder`.

Every file kinema writes for a user (videos, images, sheets, converted models, poses) goes through
:func:`atomic_output`: the data lands in a hidden ``.NAME.PID.part.EXT`` file in the same folder
(same file system, so the final ``os.replace`` is atomic) and takes the asked name only once it is
complete. An interrupted run (Ctrl-C, an exception) removes the temporary file; a killed one
(SIGKILL) leaves at most that hidden file, never a truncated file under the asked name, and an old
file under that name stays intact until the new one replaces it.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .errors import InputError

__all__ = ["atomic_output", "cache_folder", "check_writable", "temporary_name"]


def temporary_name(path: Path) -> Path:
    """The hidden file beside ``path`` that :func:`atomic_output` writes first (keeps the suffix,
    so encoders that pick a format by extension still do)."""
    return path.with_name(f".{path.stem}.{os.getpid()}.part{path.suffix}")


def cache_folder(name: str) -> Path:
    """kinema's folder ``name`` for derived files kept between runs (never beside a user's data):
    ``$XDG_CACHE_HOME/kinema/NAME`` (``~/.cache``), or under the temporary folder where that
    cannot be created. Files in it are named by what they derive from and written whole
    (:func:`atomic_output`)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "kinema" / name
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError:
        base = Path(tempfile.gettempdir()) / f"kinema-{name}"
        base.mkdir(parents=True, exist_ok=True)
    return base


def check_writable(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """``path`` as a :class:`Path`, or an :class:`InputError` if it exists and ``force`` is not set."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError("output file exists (use --force to replace it)", path=p)
    if p.exists() and p.is_dir():
        raise InputError("output path is a folder", path=p)
    return p


@contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    Raises :class:`InputError` before anything is written when ``path`` exists and ``force`` is
    false. On any exception (``KeyboardInterrupt`` included) the temporary file is removed and the
    exception propagates; ``path`` is untouched.
    """
    final = check_writable(path, force=force)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(final)
    try:
        yield tmp
        if not tmp.exists():
            raise RuntimeError(f"nothing was written to {tmp}")
        if final.exists() and not force:  # appeared while we were writing
            raise InputError("output file exists (use --force to replace it)", path=final)
        os.replace(tmp, final)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
