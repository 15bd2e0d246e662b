"""`ftcgen sweep`: closed-loop runs over a grid of gains and plant mismatch, entirely in C.

    ftcgen sweep sea.yaml --grid controller.tau=-0.15:0:0.05 --grid controller.ell=100,200,300
                 [--jobs N] [--out results.csv] [--plot heatmap.png] [--metric ise] [--set key=value ...]

The grid syntax and its keys are ``sweep_grid``'s, the runs ``sweep_run``'s. This is
the output: the CSV has the grid keys, then ``SUMMARY_COLUMNS`` (status, the run's verdict
(``ftcgen.sim.verdict``: ok, diverged, limit-cycle or offset), ISE over the
last period or second, offset = mean error over the last 10 %, final and peak error
there, peak |u|, and overshoot / settling time for a set-point; the definitions of
``ftcgen.sim.metrics``), one row per point, first key slowest; a summary line counts
the points of each verdict and names the ok point with the lowest ``--metric``, and
``--plot`` draws it over a 2-D grid. Exit 1 when a point's verdict is not ok.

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
from typing import Mapping, Sequence

from ftcgen.codegen.writer import check_target, commit_files
from ftcgen.errors import CheckFailed, InputError, check_limit, clean, shown
from ftcgen.sim.batch import METRIC_COLUMNS, SUMMARY_COLUMNS
from ftcgen.sim.metric_table import metric_unit
from ftcgen.sim.plots import check_plot_target, plot_heatmap
from ftcgen.sim.sweep_grid import parse_grid, point_label
from ftcgen.sim.sweep_run import SweepResult, sweep
from ftcgen.sim.verdict import Verdict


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
    """The point with the lowest ``metric`` among those whose verdict is ok (a diverged run ranks nothing)."""
    scored = [(v, k) for k, r in enumerate(result.rows) if isinstance(v := r[metric], float) and r["verdict"] == "ok"]
    if not scored:
        return f"no ok run has a finite {metric}"
    value, k = min(scored)
    unit = metric_unit(metric, result.model)
    return f"lowest {metric}: {value:.6g}{' ' + unit if unit else ''} at {point_label(result.axes, result.points[k])}"


def verdict_counts(rows: Sequence[Mapping[str, object]]) -> dict[str, int]:
    """Runs per verdict, every verdict named (0 included), in the order of ``Verdict``."""
    return {v.value: sum(1 for r in rows if r["verdict"] == v.value) for v in Verdict}


def verdict_counts_text(counts: Mapping[str, int]) -> str:
    return "verdicts: " + ", ".join(f"{n} {name}" for name, n in counts.items())


def summary_line(result: SweepResult, metric: str) -> str:
    """Runs, time, rate and the best point; ``PARTIAL: ...`` first when interrupted."""
    runs = len(result.rows)
    line = (f"{runs} runs in {result.seconds:.2f} s ({runs / max(result.seconds, 1e-9):,.0f} runs/s, "
            f"{result.jobs} job(s)); {verdict_counts_text(verdict_counts(result.rows))}; {best_line(result, metric)}")
    if not result.partial:
        return line
    name = signal.Signals(result.signum).name if result.signum else "a signal"
    return (f"PARTIAL: interrupted by {name}: {runs} of {result.planned} runs finished; "
            f"the other {result.planned - runs} are not in the results. {line}")


def sweep_main(path: Path, grid: Sequence[str], sets: Sequence[str], jobs: int, out: Path | None,
               plot: Path | None, metric: str, scheduler: str | None = None) -> int:
    """The CLI; the exit code (0, or 128 + signal when interrupted: the finished rows are written)."""
    # Outputs are checked first, then the runs, then the CSV (file or stdout) and the heatmap as one transaction.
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
    failing = not result.partial and any(r["verdict"] != Verdict.OK.value for r in result.rows)
    if out is not None:
        print(clean(str(out), 4096))
        print(summary)
    else:
        sys.stdout.write(text)
        if not failing:  # else the summary is the failure's one line
            print(summary, file=sys.stderr)
    if plot is not None:
        print(clean(str(plot), 4096))
    if result.partial and result.signum:
        return 128 + result.signum
    if failing:  # exit 1: some point ran, but not ok
        raise CheckFailed("sweep", f"not every point is ok: {summary}")
    return 0
