"""The ``kinema`` command line.

Each subcommand is a module in this package defining ``register(subparsers)``; modules are found
automatically, so a feature adds its command by adding one file. Error style, for every command:
bad input prints **one line** on stderr (``kinema CMD: error: ...``) and exits with status 2;
an interrupted run exits 130; a bug in kinema prints one line asking for ``KINEMA_DEBUG=1``
(which shows the traceback) and exits 1. No command prints a traceback by default.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from typing import Sequence

from .. import __version__
from ..errors import InputError

__all__ = ["main", "build_parser", "CliError", "OneLineParser"]


class CliError(InputError):
    """A bad command-line value (reported like any other bad input)."""


class OneLineParser(argparse.ArgumentParser):
    """argparse with the one-line error style (no usage dump)."""

    def error(self, message: str) -> "NoReturn":  # type: ignore[name-defined]  # noqa: F821
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="kinema",
        description="Real-time character animation: .X files, skeletal animation, blending, rendering, physics.",
    )
    parser.add_argument("--version", action="version", version=f"kinema {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in _command_modules():
        module = importlib.import_module(f"{__name__}.{name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    prog = f"kinema {args.command}"
    try:
        rc = args.func(args)
        return int(rc or 0)
    except InputError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as e:
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"{prog}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # a bug: one line unless the user asks for the traceback
        if os.environ.get("KINEMA_DEBUG"):
            raise
        print(f"{prog}: internal error: {type(e).__name__}: {e} (set KINEMA_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
