"""What `ftcgen sweep` writes (the command is ``ftcgen.cli.sweep``): closed-loop runs over a grid of gains and plant mismatch, entirely in C.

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

Interrupted (Ctrl-C, SIGTERM, SIGHUP), the runs that finished are written as on success (the
CSV holds their rows only, the heatmap shows the rest as not run) and the summary line
starts with ``PARTIAL``; the exit code is 128 + the signal, as ``montecarlo`` does.
"""

from __future__ import annotations

import csv
import io
import signal
from typing import Mapping, Sequence

from ftcgen.sim.batch import SUMMARY_COLUMNS
from ftcgen.sim.metric_table import metric_unit
from ftcgen.sim.sweep_grid import point_label
from ftcgen.sim.sweep_run import SweepResult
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
