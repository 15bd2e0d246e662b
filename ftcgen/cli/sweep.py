"""``ftcgen sweep FILE --grid KEY=VALUES``: closed-loop runs in C over a grid; the CSV, its summary, a heatmap.

Outputs are checked first, then the runs, then the CSV (file or stdout) and the heatmap as
one transaction. Interrupted, what finished is written and the exit is 128 + the signal.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ftcgen.cli.common import EXIT_OK, PRINTED_PATH_CHARS, add_set, require_compiler
from ftcgen.errors import CheckFailed, InputError, check_limit, clean, shown

if TYPE_CHECKING:  # the parser is built without NumPy
    from ftcgen.sim.sweep_run import SweepResult


def add_parser(sub: Any) -> None:
    swp = sub.add_parser("sweep", help="closed-loop runs in C over a grid of gains and plant mismatch")
    swp.add_argument("file", type=Path)
    swp.add_argument("--grid", action="append", default=[], required=True, metavar="KEY=VALUES",
                     help="start:stop:step or a comma list; keys controller.K, K[i], poles, tau, ell, u_limits, "
                          "u_limits[i], simulation.parameters.<name>")
    swp.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    swp.add_argument("--out", type=Path, metavar="results.csv", help="write the CSV here (default: stdout)")
    swp.add_argument("--plot", type=Path, metavar="heatmap.png", help="heatmap of --metric over a 2-D grid")
    swp.add_argument("--metric", default="ise", help="metric of the heatmap and the summary (default ise)")
    add_set(swp)
    swp.add_argument("--scheduler", metavar="local|tcp://HOST:PORT",
                     help="run on Dask: local = a LocalCluster of --jobs workers, or a running `dask scheduler`")


def run(args: argparse.Namespace) -> int:
    require_compiler("sweep")
    return sweep_main(args.file, args.grid, args.set, args.jobs, args.out, args.plot, args.metric, args.scheduler)


def _check_outputs(grid: Sequence[str], out: Path | None, plot: Path | None, metric: str) -> None:
    from ftcgen.util.writer import check_target
    from ftcgen.sim.batch import METRIC_COLUMNS
    from ftcgen.sim.plots import check_plot_target
    from ftcgen.sim.sweep_grid import parse_grid

    if metric not in METRIC_COLUMNS:
        raise InputError("--metric", f"must be one of {', '.join(METRIC_COLUMNS)}, got {shown(metric)}")
    for flag, target in (("--out", out), ("--plot", plot)):
        if target is not None:
            check_target(target, flag)
    if plot is not None:
        check_plot_target(plot)  # a missing matplotlib or an unknown format: bad input before, not after, the runs
        if len(grid) != 2:
            raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(grid)}")
        for item in grid:
            check_limit("plot_values", len(parse_grid(item)[1]), "--plot")


def _write(result: SweepResult, text: str, out: Path | None, plot: Path | None, metric: str) -> None:
    """The CSV file and the heatmap, all or nothing."""
    from ftcgen.util.writer import commit_files
    from ftcgen.sim.plots import plot_heatmap

    outputs: dict[Path, str | bytes] = {}
    if out is not None:
        outputs[out] = text
    if plot is not None:
        with tempfile.TemporaryDirectory(prefix="ftcgen-plot-") as tmp:
            staged = Path(tmp) / plot.name  # the same suffix: matplotlib picks the format from it
            plot_heatmap(result, metric, staged)
            outputs[plot] = staged.read_bytes()
    commit_files(outputs, "--out" if out is not None else "--plot")


def sweep_main(path: Path, grid: Sequence[str], sets: Sequence[str], jobs: int, out: Path | None,
               plot: Path | None, metric: str, scheduler: str | None = None) -> int:
    """The exit code (0, or 128 + signal when interrupted: the finished rows are written)."""
    from ftcgen.sim.sweep_output import csv_text, summary_line
    from ftcgen.sim.sweep_run import sweep
    from ftcgen.sim.verdict import Verdict

    _check_outputs(grid, out, plot, metric)
    from ftcgen.pipeline import read_file

    result = sweep(read_file(path), grid, sets, jobs, scheduler=scheduler)
    text = csv_text(result)
    summary = summary_line(result, metric)
    _write(result, text, out, plot, metric)
    failing = not result.partial and any(r["verdict"] != Verdict.OK.value for r in result.rows)
    if out is not None:
        print(clean(str(out), PRINTED_PATH_CHARS))
        print(summary)
    else:
        sys.stdout.write(text)
        if not failing:  # else the summary is the failure's one line
            print(summary, file=sys.stderr)
    if plot is not None:
        print(clean(str(plot), PRINTED_PATH_CHARS))
    if result.partial and result.signum:
        return 128 + result.signum
    if failing:  # exit 1: some point ran, but not ok
        raise CheckFailed("sweep", f"not every point is ok: {summary}")
    return EXIT_OK
