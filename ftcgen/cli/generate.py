"""``ftcgen generate FILE`` (also plain ``ftcgen FILE``): write the controller's C and build fragments."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_OK, PRINTED_PATH_CHARS, add_set, say
from ftcgen.errors import MAX_SOURCE_CHARS, clean


def add_parser(sub: Any) -> None:
    gen = sub.add_parser("generate", help="write <name>.h and <name>.c")
    gen.add_argument("file", type=Path)
    gen.add_argument("-o", "--output", type=Path, default=Path("generated"), help="output directory (default: generated)")
    add_set(gen, "override a YAML value")


def run(args: argparse.Namespace) -> int:
    from ftcgen.util.writer import check_directory, write_files
    from ftcgen.pipeline import generate_file

    check_directory(args.output, "-o")
    notes: list[str] = []
    files = generate_file(args.file, args.set, notes)
    for path in write_files(args.output, files):
        print(clean(str(path), PRINTED_PATH_CHARS))  # a path with control characters is shown escaped
    for note in notes:  # after the writes: a failed write is then its one line alone
        say(f"ftcgen: {clean(str(args.file), MAX_SOURCE_CHARS)}: {note}")
    return EXIT_OK
