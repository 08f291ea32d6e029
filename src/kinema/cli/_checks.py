"""Argument checks several commands share: an input file that exists, an .x output not to clobber."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError, MissingFileError
from ..outputs import check_writable


def input_file(path: Path) -> Path:
    """``path`` if it is a file, else the one-line 'no such file' (or 'is a directory') error."""
    if path.is_dir():
        raise InputError("is a directory, not a file", path=path)
    if not path.is_file():
        raise MissingFileError(path=path)
    return path


def x_output(path: Path, force: bool) -> Path:
    """An output that must end in ``.x`` and, without ``force``, must not exist yet."""
    if path.suffix.lower() != ".x":
        raise InputError("the output must be an .x file", path=path, expected="a name ending in .x")
    return check_writable(path, force=force)
