"""`ftcgen sweep`: closed-loop runs over a grid of gains and plant mismatch, entirely in C.

    ftcgen sweep sea.yaml --grid controller.tau=-0.15:0:0.05 --grid controller.ell=100,200,300
                 [--jobs N] [--out results.csv] [--plot heatmap.png] [--metric ise] [--set key=value ...]

The grid syntax and its keys are ``sweep_grid``'s, the runs ``sweep_run``'s. This is
the output: the CSV has the grid keys, then ``SUMMARY_COLUMNS`` (status, ISE over the
last period or second, offset = mean error over the last 10 %, final and peak error
there, peak |u|, and overshoot / settling time for a set-point; the definitions of
``ftcgen.sim.metrics``), one row per point, first key slowest; a summary line names
the point with the lowest ``--metric``, and ``--plot`` draws it over a 2-D grid.

Interrupted (Ctrl-C, SIGTERM), the runs that finished are written as on success (the
CSV holds their rows only, the heatmap shows the rest as not run) and the summary line
starts with ``PARTIAL``; the exit code is 128 + the signal, as ``montecarlo`` does.
"""

from __future__ import annotations

import csv
import io
import signal
import sys
import tempfile
from pathlib import Path
from typing import Sequence

from ftcgen.codegen.writer import check_target, commit_files
from ftcgen.errors import InputError, check_limit, clean, shown
from ftcgen.sim.batch import SUMMARY_COLUMNS
from ftcgen.sim.metric_table import metric_unit
from ftcgen.sim.plots import check_plot_target, plot_heatmap
from ftcgen.sim.sweep_grid import parse_grid, point_label
from ftcgen.sim.sweep_run import SweepResult, sweep


def csv_text(result: SweepResult) -> str:
    """The grid keys' labels and the summary of each point, one row per point."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([a.key for a in result.axes] + list(SUMMARY_COLUMNS))
    for point, row in zip(result.points, result.rows):
        labels = [a.labels[i] for a, i in zip(result.axes, point)]
        writer.writerow(labels + ["" if row[c] is None else _cell(row[c]) for c in SUMMARY_COLUMNS])
    return buf.getvalue()


def _cell(value: float | str | None) -> str:
    return value if isinstance(value, str) else repr(float(value))  # type: ignore[arg-type]


def best_line(result: SweepResult, metric: str) -> str:
    scored = [(v, k) for k, r in enumerate(result.rows) if isinstance(v := r[metric], float)]
    if not scored:
        return f"no run has a finite {metric}"
    value, k = min(scored)
    unit = metric_unit(metric, result.model)
    return f"lowest {metric}: {value:.6g}{' ' + unit if unit else ''} at {point_label(result.axes, result.points[k])}"


def summary_line(result: SweepResult, metric: str) -> str:
    """Runs, time, rate and the best point; ``PARTIAL: ...`` first when interrupted."""
    runs = len(result.rows)
    line = (f"{runs} runs in {result.seconds:.2f} s ({runs / max(result.seconds, 1e-9):,.0f} runs/s, "
            f"{result.jobs} job(s)); {best_line(result, metric)}")
    if not result.partial:
        return line
    name = signal.Signals(result.signum).name if result.signum else "a signal"
    return (f"PARTIAL: interrupted by {name}: {runs} of {result.planned} runs finished; "
            f"the other {result.planned - runs} are not in the results. {line}")


def sweep_main(path: Path, grid: Sequence[str], sets: Sequence[str], jobs: int, out: Path | None,
               plot: Path | None, metric: str, scheduler: str | None = None) -> int:
    """The CLI; the exit code (0, or 128 + signal when interrupted: the finished rows are written)."""
    # Outputs are checked first, then the runs, then the CSV (file or stdout) and the heatmap as one transaction.
    if metric not in SUMMARY_COLUMNS or metric == "status":
        raise InputError("--metric", f"must be one of {', '.join(c for c in SUMMARY_COLUMNS if c != 'status')}, got {shown(metric)}")
    for flag, target in (("--out", out), ("--plot", plot)):
        if target is not None:
            check_target(target, flag)
    if plot is not None:
        check_plot_target(plot)  # a missing matplotlib or an unknown format: bad input before, not after, the runs
        if len(grid) != 2:
            raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(grid)}")
        for item in grid:
            check_limit("plot_values", len(parse_grid(item)[1]), "--plot")
    result = sweep(path, grid, sets, jobs, scheduler=scheduler)
    text = csv_text(result)
    summary = summary_line(result, metric)
    outputs: dict[Path, str | bytes] = {}
    if out is not None:
        outputs[out] = text
    if plot is not None:
        with tempfile.TemporaryDirectory(prefix="ftcgen-plot-") as tmp:
            staged = Path(tmp) / plot.name  # the same suffix: matplotlib picks the format from it
            plot_heatmap(result, metric, staged)
            outputs[plot] = staged.read_bytes()
    commit_files(outputs, "--out" if out is not None else "--plot")
    if out is not None:
        print(clean(str(out), 4096))
        print(summary)
    else:
        sys.stdout.write(text)
        print(summary, file=sys.stderr)
    if plot is not None:
        print(clean(str(plot), 4096))
    return 128 + result.signum if result.partial and result.signum else 0
