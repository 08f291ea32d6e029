"""Exception types shared by every layer.

kinema raises :class:`InputError` (or a subclass) for anything wrong with data a user handed
in: a file, a command-line value, an array of the wrong shape. It carries *where* (file, line and
column for text, byte offset for binary) and *what was expected*, so the CLI can print it as one
line and exit with status 2. Bugs in kinema itself surface as ordinary exceptions.
"""

from __future__ import annotations

import errno
from collections.abc import Iterator
from contextlib import contextmanager
from os import PathLike
from pathlib import Path

__all__ = ["KinemaError", "InputError", "MissingFileError", "XFileError", "FormatError", "naming"]


class KinemaError(Exception):
    """Base class of every exception kinema raises on purpose."""


class InputError(KinemaError, ValueError):
    """Bad input: a malformed file, an impossible value, a missing object.

    Attributes are all optional; ``str(err)`` joins what is known as
    ``path:line:column: message (expected ..., found ...)`` or ``path@offset: ...`` for binary data.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | PathLike[str] | None = None,
        line: int | None = None,
        column: int | None = None,
        offset: int | None = None,
        expected: str | None = None,
        found: str | None = None,
    ) -> None:
        self.message = message
        self.path = Path(path) if path is not None else None
        self.line = line
        self.column = column
        self.offset = offset
        self.expected = expected
        self.found = found
        super().__init__(self._format())

    def where(self) -> str:
        """Location prefix: ``file:line:col``, ``file@offset`` or ``file`` (empty if unknown)."""
        parts = str(self.path) if self.path is not None else ""
        if self.line is not None:
            parts += f":{self.line}"
            if self.column is not None:
                parts += f":{self.column}"
        elif self.offset is not None:
            parts += f"@{self.offset}"
        return parts

    def _format(self) -> str:
        text = self.message
        detail = []
        if self.expected is not None:
            detail.append(f"expected {self.expected}")
        if self.found is not None:
            detail.append(f"found {self.found}")
        if detail:
            text += " (" + ", ".join(detail) + ")"
        where = self.where()
        return f"{where}: {text}" if where else text

    def with_path(self, path: str | PathLike[str]) -> "InputError":
        """Return this error with ``path`` filled in (used when a parser ran on bytes)."""
        self.path = Path(path)
        self.args = (self._format(),)
        return self


class MissingFileError(InputError, FileNotFoundError):
    """A file that is not there: an :class:`InputError` (one line naming it) that is also the
    ``FileNotFoundError`` Python code expects from opening a missing file."""

    def __init__(self, message: str = "no such file", *, path: str | PathLike[str] | None = None, **where: object) -> None:
        super().__init__(message, path=path, **where)  # type: ignore[arg-type]
        self.errno = errno.ENOENT
        self.filename = str(path) if path is not None else None

    def with_path(self, path: str | PathLike[str]) -> "MissingFileError":
        super().with_path(path)
        self.filename = str(path)
        return self

    def __str__(self) -> str:  # kinema's one line, not OSError's "[Errno 2] ...: 'path'"
        return str(self.args[0]) if self.args else self.message


@contextmanager
def naming(path: str | PathLike[str]) -> Iterator[None]:
    """Inside it, an :class:`InputError` that names no file (raised by a mesh, a track, a parser
    run on bytes) gets ``path``."""
    try:
        yield
    except InputError as e:
        if e.path is None:
            e.with_path(path)
        raise


class FormatError(InputError):
    """A file in some format (MS3D, MD2, image, ...) is malformed."""


class XFileError(FormatError):
    """A DirectX .X file is malformed, truncated, or refers to something that is not there."""
