"""Command line: ``ftcgen FILE`` (= ``ftcgen generate FILE``), ``check``, ``simulate``.

Exit codes: 0 success, 1 a design check failed, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from .errors import InputError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
COMMANDS = ("generate", "check", "simulate", "report")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError("usage", message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ftcgen", description="Generate and verify finite-time tracking controllers in C99.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    gen = sub.add_parser("generate", help="write <name>.h and <name>.c")
    gen.add_argument("file", type=Path)
    gen.add_argument("-o", "--output", type=Path, default=Path("generated"), help="output directory (default: generated)")
    gen.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help="override a YAML value")
    return parser


def _generate(args: argparse.Namespace) -> int:
    from .pipeline import generate_file
    from .writer import write_files

    files = generate_file(args.file, args.set)
    for path in write_files(args.output, files):
        print(path)
    return EXIT_OK


HANDLERS = {"generate": _generate}


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] not in COMMANDS and not args_list[0].startswith("-"):
        args_list.insert(0, "generate")
    try:
        args = build_parser().parse_args(args_list)
        return HANDLERS[args.command](args)
    except InputError as exc:
        print(f"ftcgen: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ftcgen: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, but never a traceback for the user
        print(f"ftcgen: internal error ({type(exc).__name__}: {exc}); please report it", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
