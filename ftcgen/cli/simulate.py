"""``ftcgen simulate FILE``: the closed loop of the generated C against the true plant; metrics, JSON, plot."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

from ftcgen.cli.common import EXIT_OK, add_set, require_compiler
from ftcgen.errors import InputError


def add_parser(sub: Any) -> None:
    sim = sub.add_parser("simulate", help="closed loop with the true plant of the simulation: section")
    sim.add_argument("file", type=Path)
    sim.add_argument("--json", type=Path, metavar="OUT", help="write config, metrics and signals")
    sim.add_argument("--plot", type=Path, metavar="OUT.png", help="output and reference, error, u with its limits")
    sim.add_argument("--plot-states", action="store_true",
                     help="with --plot: a panel per further state x2..xn against its generator x*_i")
    add_set(sim)


def _check_outputs(args: argparse.Namespace) -> None:
    """Targets writable, the plot's format known: bad input before, not after, the run."""
    from ftcgen.util.writer import check_target

    for flag, target in (("--json", args.json), ("--plot", args.plot)):
        if target is not None:
            check_target(target, flag)
    if args.plot_states and args.plot is None:
        raise InputError("--plot-states", "draws panels of --plot: give --plot OUT.png too")
    if args.plot is not None:
        from ftcgen.sim.plots import check_plot_target

        check_plot_target(args.plot)  # a missing matplotlib or an unknown format


def run(args: argparse.Namespace) -> int:
    from ftcgen.util.writer import commit_files
    from ftcgen.model import Law
    from ftcgen.pipeline import load_model
    from ftcgen.sim.metric_table import metric_table
    from ftcgen.sim.simulate import json_text, result_json, run_judgement, simulate_run, verdict_failure
    from ftcgen.sim.stiffness import tell

    _check_outputs(args)
    model = load_model(args.file, args.set)
    if model.baseline.law is Law.FTC:
        require_compiler("simulate")
    trace, line = simulate_run(model, progress=True)
    judgement = run_judgement(model, trace)
    data = result_json(model, trace, args.set)
    outputs: dict[Path, str | bytes] = {}
    if args.json:
        outputs[args.json] = json_text(data)
    if args.plot:
        from ftcgen.sim.plots import law_label, plot_runs

        with tempfile.TemporaryDirectory(prefix="ftcgen-plot-") as tmp:
            staged = Path(tmp) / args.plot.name  # the same suffix: matplotlib picks the format from it
            plot_runs([(law_label(model), trace)], staged, title=model.name, model=model, states=args.plot_states)
            outputs[args.plot] = staged.read_bytes()
    commit_files(outputs, "--json" if args.json else "--plot")
    print(judgement.line())  # first: the metrics below mean little for a run that is not ok
    print(metric_table(model, data["metrics"]))
    if not judgement.ok:
        raise verdict_failure("simulate", judgement, line)  # exit 1, one line on stderr
    tell(line, str(args.file))
    return EXIT_OK
