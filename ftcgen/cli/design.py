"""``ftcgen design FILE``: gains from closed-loop poles or a pole pattern, each candidate judged by a run."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ftcgen.cli.common import EXIT_OK, add_set, require_compiler
from ftcgen.errors import InputError

if TYPE_CHECKING:  # the parser is built without NumPy or SciPy
    from ftcgen.designs.synthesis import Design, RunJudge

DESCRIPTION = ("Compute K so that the tau = 0 law, linearised where `check` linearises, has the given closed-loop "
               "poles (docs/design-and-checks.md, pole placement). -o writes the whole model file with the new K "
               "(YAML comments of the input are not kept).")


def add_parser(sub: Any) -> None:
    dsg = sub.add_parser("design", help="gains from closed-loop poles or a pole pattern; prints the controller: block",
                         description=DESCRIPTION)
    dsg.add_argument("file", type=Path)
    dsg.add_argument("--closed-loop-poles", metavar="LIST", help="YAML list, e.g. '[-20, [-15, 5], [-15, -5]]' (rad/s)")
    dsg.add_argument("--pattern", choices=("repeated", "butterworth", "bessel"), help="pole pattern of --bandwidth")
    dsg.add_argument("--bandwidth", metavar="W|max", help="pattern bandwidth in rad/s, or max: the fastest the rate allows")
    dsg.add_argument("--max-radius", type=float, default=0.9, metavar="R",
                     help="largest ZOH spectral radius for --bandwidth max (default 0.9)")
    dsg.add_argument("-o", "--output", type=Path, metavar="NEW.yaml", help="write the model file with the new K")
    add_set(dsg)


def run(args: argparse.Namespace) -> int:
    from ftcgen.loopcheck import run_judgement

    require_compiler("design")  # every candidate is judged by its closed-loop run of the C
    print(design_command(args.file, args.set, args.closed_loop_poles, args.pattern, args.bandwidth,
                         args.max_radius, args.output, judge=run_judgement))
    return EXIT_OK


def design_command(path: Path, sets: Sequence[str], closed_loop_poles: str | None, pattern: str | None,
                   bandwidth: str | None, max_radius: float, output: Path | None,
                   judge: RunJudge | None = None) -> str:
    """What ``ftcgen design`` prints (and, with ``output``, the model file it writes)."""
    from ftcgen.designs.synthesis import Pattern, at_bandwidth, design, fastest_design, judged_poles
    from ftcgen.pipeline import load_model

    if (closed_loop_poles is None) == (pattern is None):
        raise InputError("design", "give exactly one of --closed-loop-poles or --pattern (with --bandwidth)")
    if closed_loop_poles is not None:
        overrides = [*sets, "controller.K=null", "controller.poles=null",
                     f"controller.closed_loop_poles={closed_loop_poles}"]
        try:
            model = load_model(path, overrides)
        except InputError as exc:  # name the option the user typed, not the override it became
            for typed in ("--set controller.closed_loop_poles", "controller.closed_loop_poles"):
                if exc.path.startswith(typed):
                    raise InputError("--closed-loop-poles" + exc.path[len(typed):], exc.problem) from None
            raise
        result = judged_poles(design(model, model.controller.poles), judge)
    else:
        if bandwidth is None:
            raise InputError("--bandwidth", "needed with --pattern: a number of rad/s or max")
        model = load_model(path, sets)
        shape = Pattern(pattern)
        if bandwidth == "max":
            result = fastest_design(model, shape, max_radius, judge)
        else:
            result = at_bandwidth(model, shape, _bandwidth(bandwidth), judge)
    if output is not None:
        _write_model(path, sets, result, output)
    return result.controller_yaml()


def _bandwidth(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError("--bandwidth", f"expected a number of rad/s or max, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise InputError("--bandwidth", f"must be a positive finite number, got {text!r}")
    return value


def _write_model(path: Path, sets: Sequence[str], result: Design, output: Path) -> None:
    import yaml

    from ftcgen.util.writer import write_files
    from ftcgen.designs.synthesis import _pole_text  # the poles as the controller: block prints them
    from ftcgen.frontend.parse import read_tree

    tree = read_tree(path, sets)
    controller = {k: v for k, v in tree["controller"].items() if k not in ("K", "poles", "closed_loop_poles")}
    tree["controller"] = {"K": [float(k) for k in result.K], **controller}
    header = (f"# Written by ftcgen design from {path.name}: K places the closed-loop poles "
              f"{[_pole_text(p) for p in result.poles]} (rad/s). Comments of the input are not kept.\n")
    write_files(output.parent, {output.name: header + yaml.safe_dump(tree, sort_keys=False)})
