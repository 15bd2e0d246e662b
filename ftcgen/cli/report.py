"""``ftcgen report FILE``: Cortex-M4F flash, RAM, stack and instructions per step (markdown), or one HTML page.

The text report follows the closed-loop verdict of the file's run; ``--markdown OUT.md``
writes the markdown alone into a file (``make regen`` keeps generated/REPORT.md so).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_OK, PRINTED_PATH_CHARS
from ftcgen.errors import CheckFailed, InputError, clean
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ, checked_clock


def add_parser(sub: Any) -> None:
    rep = sub.add_parser("report", help="Cortex-M4F flash, RAM, stack and instructions per step")
    rep.add_argument("file", type=Path)
    out = rep.add_mutually_exclusive_group()
    out.add_argument("--html", type=Path, metavar="OUT.html",
                     help="one self-contained page: model, generators, design check, simulation, firmware, C API")
    out.add_argument("--markdown", type=Path, metavar="OUT.md",
                     help="write the firmware report (markdown) into OUT.md instead of stdout")
    rep.add_argument("--clock-mhz", type=float, default=None, metavar="MHZ",
                     help=f"core clock for the time per step and its share of the tick (default {DEFAULT_CLOCK_MHZ:g})")


def run(args: argparse.Namespace) -> int:
    from ftcgen.pipeline import load_model

    if args.html is not None:
        return _html(args)
    clock = checked_clock(args.clock_mhz)
    if args.markdown is not None:
        from ftcgen.util.writer import check_target

        check_target(args.markdown, "--markdown")
    model = load_model(args.file)  # bad input is reported as such before any tool runs
    text = _firmware_text(model, args.file, clock)
    if args.markdown is None:
        return _print_with_verdict(model, text, str(args.file))
    from ftcgen.util.writer import commit_files

    commit_files({args.markdown: text}, "--markdown")
    print(clean(str(args.markdown), PRINTED_PATH_CHARS))
    return EXIT_OK


def _html(args: argparse.Namespace) -> int:
    from ftcgen.util.writer import check_target
    from ftcgen.htmlreport import html_report_command
    from ftcgen.pipeline import load_model

    check_target(args.html, "--html")  # a bad target or clock before the file is read
    checked_clock(args.clock_mhz)
    lines, banner = html_report_command(load_model(args.file), args.file, args.html, clock_mhz=args.clock_mhz)
    print(lines)
    if not banner["ok"]:  # the page is written, its first line in red; exit 1 with one line
        raise CheckFailed("report", banner["text"])
    return EXIT_OK


def _firmware_text(model: Any, path: Path, clock: float) -> str:
    from ftcgen.firmware.report import report_text  # looked up now: tests replace it
    from ftcgen.firmware.toolchain import FirmwareError

    try:
        return report_text(model, str(path), clock)
    except FirmwareError as exc:
        raise InputError("report", str(exc).splitlines()[0]) from None


def _print_with_verdict(model: Any, text: str, source: str) -> int:
    """The text report after the closed-loop verdict of the file's run (none for an external reference)."""
    from ftcgen.model import ReferenceKind
    from ftcgen.sim.simulate import run_judgement, simulate_run, verdict_failure
    from ftcgen.sim.stiffness import tell

    if model.reference.kind is ReferenceKind.EXTERNAL:
        print("closed-loop verdict: no run (the reference is external)")
        print(text)
        return EXIT_OK
    trace, line = simulate_run(model)
    judgement = run_judgement(model, trace)
    print(f"closed-loop {judgement.line()}")
    print(text)
    if not judgement.ok:
        raise verdict_failure("report", judgement, line)
    tell(line, source)
    return EXIT_OK
