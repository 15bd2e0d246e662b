"""What every subcommand shares: exit codes, the parser class, the repeated options, the compiler probe.

Imported by ``ftcgen --help``: no NumPy, SymPy or SciPy here (each command imports its
stage when it runs).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, NoReturn

from ftcgen.errors import InputError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
PRINTED_PATH_CHARS = 4096
LIMIT_HELP = "raise a budget, e.g. derive_ops=10000000 (docs/cli.md, \"Limits\"; also FTCGEN_MAX_<NAME>)"


class Parser(argparse.ArgumentParser):
    """argparse's usage errors become one :class:`InputError` line (exit 2), not argparse's own exit."""

    def error(self, message: str) -> NoReturn:
        if message.endswith(": expected one argument"):  # e.g. --schema -x: argparse reads -x as an option
            message += " (a value that begins with '-' is written --option=VALUE)"
        raise InputError("usage", message)


def add_set(parser: argparse.ArgumentParser, help: str | None = None) -> None:  # noqa: A002 - argparse's name
    """``--set KEY.PATH=VALUE``, repeatable, as every command that reads a model has it."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help=help)


def add_limit(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--limit", action="append", default=[], metavar="NAME=N", help=LIMIT_HELP)


def require_compiler(command: str) -> None:
    """The bench compiles C: a blank, missing or failing compiler (or TMPDIR) is one line, before any work."""
    from ftcgen.sim.compiler import compiler_problem

    problem = compiler_problem()
    if problem is not None:
        raise InputError(command, problem)


def say(line: str) -> None:
    """Write one line to stderr, whatever its encoding (the line is already escaped)."""
    if sys.stderr is None:  # started with descriptor 2 closed: print(file=None) would write to stdout
        return
    try:
        print(line, file=sys.stderr)
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed or a broken pipe: the exit code still tells
        pass


def subparsers(parser: argparse.ArgumentParser) -> Any:
    """The ``_SubParsersAction`` of ``parser`` (None for a subcommand's own parser)."""
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
