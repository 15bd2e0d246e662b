"""The ``ftcgen`` parser: one subparser per command module, ``--limit`` on each; unknown options named first."""

from __future__ import annotations

import argparse
from typing import Callable, Sequence

from ftcgen.cli import check, design, generate, init, montecarlo, report, schema, simulate, sweep
from ftcgen.cli.common import Parser, add_limit, subparsers

# In the order of ``ftcgen --help``; each module has ``add_parser(sub)`` and ``run(args) -> exit code``.
MODULES = {"generate": generate, "check": check, "simulate": simulate, "report": report, "init": init,
           "schema": schema, "sweep": sweep, "montecarlo": montecarlo, "design": design}
COMMANDS = tuple(MODULES)
HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {name: m.run for name, m in MODULES.items()}


def build_parser() -> argparse.ArgumentParser:
    from ftcgen.version import __version__

    parser = Parser(prog="ftcgen", description="Generate and verify finite-time tracking controllers in C99.")
    parser.add_argument("--version", action="version", version=f"ftcgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in MODULES.values():
        module.add_parser(sub)
    for command in sub.choices.values():
        add_limit(command)
    return parser


def unknown_options(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """The options of ``argv`` that neither ftcgen nor its subcommand knows (nor abbreviate).

    argparse reports a missing required argument before an unknown option, so ``ftcgen --nope``
    said "the following arguments are required: command"; the option typed is the better news.
    """
    subs = subparsers(parser)
    command = next((a for a in argv if not a.startswith("-")), None)
    parsers = [parser] + ([subs.choices[command]] if subs is not None and command in subs.choices else [])
    known = [o for p in parsers for a in p._actions for o in a.option_strings]
    unknown = []
    for arg in argv:
        if arg == "--":
            break
        name = arg.split("=", 1)[0]
        if name.startswith("-") and name not in ("-", "") and not _is_number(name) and \
                not any(o.startswith(name) for o in known if name.startswith("--")) and name not in known:
            unknown.append(name)
    return unknown


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
