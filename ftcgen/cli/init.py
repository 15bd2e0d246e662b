"""``ftcgen init NAME --states a,b --input u``: a commented model file to fill in."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_OK, PRINTED_PATH_CHARS
from ftcgen.errors import InputError, clean


def add_parser(sub: Any) -> None:
    ini = sub.add_parser("init", help="write a commented model file to fill in (every key, its default and values)")
    ini.add_argument("name", metavar="NAME", help="model name: lowercase C identifier, the prefix of the C")
    ini.add_argument("--states", required=True, metavar="a,b,c", help="state names x1..xn, comma-separated")
    ini.add_argument("--input", required=True, metavar="u", help="name of the control input")
    ini.add_argument("-o", "--output", type=Path, metavar="FILE", help="where to write it (default: NAME.yaml)")
    ini.add_argument("--force", action="store_true", help="replace FILE if it exists")
    ini.add_argument("--schema", metavar="PATH|URL", help="$schema of the first line (default: the shipped schema file)")


def run(args: argparse.Namespace) -> int:
    from ftcgen.util.writer import check_target, commit_files
    from ftcgen.frontend.scaffold import init_text, next_steps

    target = args.output if args.output is not None else Path(f"{args.name}.yaml")
    text = init_text(args.name, args.states.split(","), args.input, args.schema, target.name)
    check_target(target, "-o")
    if target.exists() and not args.force:
        raise InputError("-o", f"{target} exists; --force replaces it")
    commit_files({target: text}, "-o")
    print(clean(str(target), PRINTED_PATH_CHARS))
    print(next_steps(target, args.name))
    return EXIT_OK
