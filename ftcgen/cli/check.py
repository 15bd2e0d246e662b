"""``ftcgen check FILE``: the design analysis and a closed-loop run; exit 1 when a check fails."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_set, require_compiler


def add_parser(sub: Any) -> None:
    chk = sub.add_parser("check", help="validate and analyse the design (exit 1 if a check fails)")
    chk.add_argument("file", type=Path)
    chk.add_argument("--json", action="store_true", help="print the analysis as JSON")
    add_set(chk)


def run(args: argparse.Namespace) -> int:
    from ftcgen.loopcheck import checked
    from ftcgen.model import ReferenceKind
    from ftcgen.pipeline import load_model
    from ftcgen.sim.simulate import json_text

    model = load_model(args.file, args.set)
    if model.reference.kind is not ReferenceKind.EXTERNAL:
        require_compiler("check")  # "passed" needs the closed-loop run of the C
    report = checked(model)
    print(json_text(report.as_dict(), indent=2) if args.json else report.text())
    return EXIT_OK if report.ok else EXIT_CHECK_FAILED
