"""``ftcgen schema``: the JSON Schema of the model file, on stdout or (``-o``, as ``make regen`` does) into a file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_OK, PRINTED_PATH_CHARS
from ftcgen.errors import clean


def add_parser(sub: Any) -> None:
    sch = sub.add_parser("schema", help="print the JSON Schema of the model file")
    sch.add_argument("--path", action="store_true", help="print where the shipped schema file is instead")
    sch.add_argument("-o", "--output", type=Path, metavar="FILE", help="write the schema here instead of stdout")


def run(args: argparse.Namespace) -> int:
    from ftcgen.util.writer import check_target, commit_files
    from ftcgen.frontend.schema import schema_path, schema_text

    if args.path:
        print(schema_path())
    elif args.output is not None:
        check_target(args.output, "-o")
        commit_files({args.output: schema_text()}, "-o")
        print(clean(str(args.output), PRINTED_PATH_CHARS))
    else:
        sys.stdout.write(schema_text())
    return EXIT_OK
