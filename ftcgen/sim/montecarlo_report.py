"""`ftcgen montecarlo`: the rows, the summary (stdout and ``--json``), the CSV/Parquet file and the plots.

    ftcgen montecarlo sea.yaml --samples 10000 --vary 'simulation.parameters.*=rel(0.2)' \\
        [--grid KEY=VALUES] [--scheduler local|tcp://HOST:PORT] [--workers N] [--seed S] \\
        [--out runs.csv|runs.parquet] [--json summary.json] [--plot hist.png] [--fail-if 'ise>1e-4']

One row per run: the design point's grid values, the sample index, the varied values,
the metrics of ``batch.summarize`` (its ``verdict`` too) and ``diverged`` (and ``failed`` with ``--fail-if``).
The summary, per design point: for each metric mean, std, p5/p50/p95/p99 over the
runs where it is defined and the worst run with the ``ftcgen simulate`` line that
reproduces it; the runs of each verdict; the failure fraction (a verdict other than ok,
or beyond a ``--fail-if`` rule) with its 95 % Wilson score interval. Exit 1 when a run fails;
interrupted (Ctrl-C), what finished is written, marked partial, and the exit is 128 + signal.
"""

from __future__ import annotations

import csv
import io
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ftcgen.codegen.lower_plant import SIM_METRICS, SIM_STATUS
from ftcgen.errors import InputError
from ftcgen.sim.batch import SimConfig, build_batch, make_cases, summarize
from ftcgen.sim.metric_table import metric_label, metric_unit
from ftcgen.sim.montecarlo_run import Outcome, check_scheduler, run_distributed
from ftcgen.sim.stiffness import tell
from ftcgen.pipeline import ModelFile
from ftcgen.sim.montecarlo_spec import FAIL_METRICS, Plan, plan
from ftcgen.sim.sweep_grid import point_label
from ftcgen.sim.verdict import Verdict

Z95 = 1.959963984540054  # the 97.5 % point of the standard normal
WORST_BY_MAGNITUDE = ("offset", "offset_pct", "e_final")  # signed: the worst is the largest |value|
PERCENTILES = (5, 50, 95, 99)
MAX_PROBE = 100_000  # runs per admissibility probe call (bounds the host's memory)


def wilson(failures: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = failures / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if failures == 0 else max(0.0, centre - half)  # exact ends, not rounding residue
    hi = 1.0 if failures == n else min(1.0, centre + half)
    return lo, hi


@dataclass(frozen=True)
class Result:
    plan: Plan
    outcome: Outcome
    table: dict[str, NDArray[np.float64]]  # metric -> value per run (NaN: undefined or not run)
    diverged: NDArray[np.bool_]
    failed: NDArray[np.bool_]  # the verdict is not ok, or a --fail-if rule holds
    exact_plant: bool
    verdicts: NDArray[np.str_] | None = None  # per run: ftcgen.sim.verdict's value ('' for a run not finished)


def collect(p: Plan, outcome: Outcome, exact_plant: bool = False) -> Result:
    """``summarize`` of every finished run, as columns; its verdict, diverged and failed flags."""
    table = {m: np.full(p.runs, np.nan) for m in FAIL_METRICS}
    verdicts = np.full(p.runs, "", dtype=object)
    for r in np.nonzero(outcome.done)[0]:
        row = summarize(p.model, p.config, outcome.metrics[r])
        verdicts[r] = row["verdict"]
        for m in FAIL_METRICS:
            value = row[m]
            if isinstance(value, float):
                table[m][r] = value
    diverged = outcome.done & (verdicts == Verdict.DIVERGED.value)
    failed = outcome.done & (verdicts != Verdict.OK.value)
    for rule in p.rules:
        failed |= outcome.done & rule.fails(table[rule.metric])
    return Result(p, outcome, table, diverged, failed, exact_plant, verdicts.astype(str))


def _stats(result: Result, runs: NDArray[np.int64], metric: str) -> dict[str, Any] | None:
    values = result.table[metric][runs]
    keep = np.isfinite(values)
    if not keep.any():
        return None
    v, where = values[keep], runs[keep]
    score = np.abs(v) if metric in WORST_BY_MAGNITUDE else v
    k = int(np.argmax(score))
    run = int(where[k])
    q = np.percentile(v, PERCENTILES)
    out: dict[str, Any] = {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0}
    out.update({f"p{p}": float(x) for p, x in zip(PERCENTILES, q)})
    out["worst"] = {"value": float(v[k]), "sample": run % result.plan.samples, "run": run,
                    "reproduce": result.plan.reproduce(run)}
    return out


def _counts(result: Result, runs: NDArray[np.int64]) -> dict[str, int]:
    """Runs of each verdict among ``runs`` (every verdict named)."""
    found = result.verdicts[runs] if result.verdicts is not None else np.array([], dtype=str)
    return {v.value: int(np.sum(found == v.value)) for v in Verdict}


def summary(result: Result) -> dict[str, Any]:
    """The JSON summary: the set-up, then per design point the failure fraction and every metric's statistics."""
    p, o = result.plan, result.outcome
    designs = []
    for d in range(p.points):
        runs = np.arange(d * p.samples, (d + 1) * p.samples)
        runs = runs[o.done[runs]]
        failures = int(result.failed[runs].sum())
        point = {} if p.grid is None else {a.key: a.labels[i] for a, i in zip(p.grid.axes, p.grid.points[d])}
        metrics = {m: s for m in FAIL_METRICS if (s := _stats(result, runs, m)) is not None}
        designs.append({"point": point, "runs": int(runs.size), "diverged": int(result.diverged[runs].sum()),
                        "verdicts": _counts(result, runs), "failures": failures, "failure_fraction": failures / runs.size if runs.size else None,
                        "wilson95": list(wilson(failures, int(runs.size))), "metrics": metrics})
    return {
        "file": str(p.path), "set": list(p.sets), "samples": p.samples, "seed": p.seed, "designs_count": p.points,
        "runs": p.runs, "finished": int(o.done.sum()), "partial": o.partial, "seconds": o.seconds, "startup_seconds": o.startup,
        "engine": o.engine, "workers": o.workers,
        "varied": [{"key": v.key, "dist": v.dist.text, "nominal": v.nominal} for v in p.varied],
        "fail_if": [r.text for r in p.rules],
        "plant": "exact" if result.exact_plant else "generic where a sample's true parameters differ from the file's",
        "units": {m: metric_unit(m, p.model) for m in FAIL_METRICS},
        "designs": designs,
    }


def summary_text(s: dict[str, Any]) -> str:
    """What stdout shows: one header, the failures, a table of the metrics and the worst runs' reproduce lines."""
    rate = s["finished"] / max(s["seconds"], 1e-9)
    lines = [f"{s['file']}: {s['finished']} of {s['runs']} runs ({s['samples']} samples x {s['designs_count']} "
             f"design(s)) in {s['seconds']:.1f} s on {s['engine']} ({rate:,.0f} runs/s; start-up "
             f"{s['startup_seconds']:.1f} s)"]
    if s["partial"]:
        lines.append(f"PARTIAL: interrupted; {s['runs'] - s['finished']} runs did not finish and are not in the results")
    lines.append("varied: " + ", ".join(f"{v['key']}={v['dist']}" for v in s["varied"]))
    for d in s["designs"]:
        head = f"design {', '.join(f'{k}={v}' for k, v in d['point'].items())}: " if d["point"] else ""
        lo, hi = d["wilson95"]
        frac = "n/a" if d["failure_fraction"] is None else f"{100 * d['failure_fraction']:.3g}%"
        counts = d.get("verdicts") or {"diverged": d["diverged"]}
        not_ok = sum(n for name, n in counts.items() if name != Verdict.OK.value)
        rules = f", {d['failures'] - not_ok} more beyond {' or '.join(s['fail_if'])}" if s["fail_if"] else ""
        lines.append(f"{head}failures {d['failures']} of {d['runs']} ({frac}; 95% Wilson {100 * lo:.3g}%..{100 * hi:.3g}%): "
                     + ", ".join(f"{n} {name}" for name, n in counts.items() if name != Verdict.OK.value) + rules)
        if s["designs_count"] > 1 or not d["metrics"]:
            continue
        units = s.get("units", {})
        width = max([4, *(len(units.get(m, "")) for m in d["metrics"])])
        lines.append(f"  {'metric':<14}" + "".join(f"{c:>12}" for c in ("mean", "std", "p5", "p50", "p95", "p99", "worst"))
                     + f"  {'unit':<{width}}  sample")
        for m, st in d["metrics"].items():
            lines.append(f"  {m:<14}" + "".join(f"{st[c]:>12.4g}" for c in ("mean", "std", "p5", "p50", "p95", "p99"))
                         + f"{st['worst']['value']:>12.4g}  {units.get(m, ''):<{width}}  {st['worst']['sample']}")
        for m in ("ise", "e_tail_max"):
            if m in d["metrics"]:
                lines.append(f"  worst {m}: {d['metrics'][m]['worst']['reproduce']}")
    if s["designs_count"] > 1:
        lines.append("per-design statistics and reproduce lines: --json FILE")
    return "\n".join(lines)


def columns(result: Result) -> dict[str, list[Any]]:
    """The per-run table of the finished runs, column by column."""
    p, o = result.plan, result.outcome
    runs = np.nonzero(o.done)[0]
    cols: dict[str, list[Any]] = {}
    if p.grid is not None:
        for axis_i, a in enumerate(p.grid.axes):
            cols[a.key] = [a.labels[p.grid.points[int(r) // p.samples][axis_i]] for r in runs]
    cols["sample"] = [int(r) % p.samples for r in runs]
    for j, v in enumerate(p.varied):
        cols[v.key] = [float(p.values[int(r) % p.samples, j]) for r in runs]
    if p.noisy:
        cols["noise_seed"] = [int(p.noise_seeds[int(r) % p.samples]) for r in runs]
    status = {v: k.lower() for k, v in SIM_STATUS.items()}
    cols["status"] = [status.get(int(o.metrics[r, 0]), "?") for r in runs]
    if result.verdicts is not None:
        cols["verdict"] = [str(result.verdicts[r]) for r in runs]
    for m in FAIL_METRICS:
        cols[m] = [None if math.isnan(x) else float(x) for x in result.table[m][runs]]
    cols["diverged"] = [bool(x) for x in result.diverged[runs]]
    if p.rules:
        cols["failed"] = [bool(x) for x in result.failed[runs]]
    return cols


def csv_text(cols: dict[str, list[Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in zip(*cols.values()):
        writer.writerow("" if x is None else repr(x) if isinstance(x, float) else str(x).lower()
                        if isinstance(x, bool) else x for x in row)
    return buf.getvalue()


def parquet_bytes(cols: dict[str, list[Any]]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf)
    return buf.getvalue()


def plot_files(result: Result, out: Path, tmp: Path) -> dict[Path, bytes]:
    """Histograms of every metric; with a 2-D grid also the failure fraction per design (``<out>_failures``)."""
    from ftcgen.sim.plots import plot_heatmap, plot_histograms
    from ftcgen.sim.sweep_run import SweepResult

    p = result.plan
    done = result.outcome.done
    staged = tmp / out.name
    title = f"{p.model.name}: {int(done.sum())} runs" + (" (partial)" if result.outcome.partial else "")
    plot_histograms({metric_label(m, p.model): v[done & np.isfinite(v)] for m, v in result.table.items()}, staged, title)
    files = {out: staged.read_bytes()}
    if p.grid is not None and len(p.grid.axes) == 2:
        designs = summary(result)["designs"]
        rows = tuple({"failure_fraction": d["failure_fraction"]} for d in designs)
        heat = out.with_name(f"{out.stem}_failures{out.suffix}")
        staged_heat = tmp / heat.name
        plot_heatmap(SweepResult(p.model, p.grid.axes, p.grid.points, rows, 0.0, 1), "failure_fraction", staged_heat)
        files[heat] = staged_heat.read_bytes()
    return files


def _probe(p: Plan, batch: Any) -> None:
    """One tick per run: _set_params must accept every sample of every design before any run."""
    one = SimConfig(ticks=1, r_from=0, ise_ticks=1, tail_ticks=1)
    for a in range(0, p.runs, MAX_PROBE):
        b = min(a + MAX_PROBE, p.runs)
        cases = make_cases(p.model, batch.spec, *p.rows(a, b), exact_all=False)
        status = batch.run(one, cases).metrics[:, SIM_METRICS.index("status")]
        bad = np.nonzero(status == SIM_STATUS["EPARAM"])[0]
        if bad.size:
            run = a + int(bad[0])
            where = (f" of design {point_label(p.grid.axes, p.grid.points[run // p.samples])}" if p.grid else "")
            raise InputError("--vary", f"sample {run % p.samples}{where} is rejected by {batch.spec.name}_set_params "
                                       f"(K, tau, ell and u_limits not admissible together): {p.reproduce(run)}")


def montecarlo(file: ModelFile, vary: Sequence[str], samples: int, seed: int = 0, sets: Sequence[str] = (),
               grid: Sequence[str] = (), fail_if: Sequence[str] = (), scheduler: str = "local",
               workers: int | None = None, chunk: int | None = None, exact_plant: bool = False,
               progress: bool = True, client: Any = None, on_chunk: Any = None) -> Result:
    """Validate, compile once on this host (strict check, admissibility probe), run everywhere, collect."""
    check_scheduler(scheduler, reach=client is None)  # a wrong or dead scheduler: exit 2 before any compile
    if workers is not None and workers < 1:
        raise InputError("--workers", f"must be >= 1, got {workers}")
    if chunk is not None and chunk < 1:
        raise InputError("--chunk", f"must be >= 1, got {chunk}")
    p = plan(file, vary, samples, seed, sets, grid, fail_if)
    with tempfile.TemporaryDirectory(prefix="ftcgen-mc-") as tmp:
        batch = build_batch(p.model, Path(tmp))
        _probe(p, batch)
    tell(p.note, file.source)
    assert batch.source is not None
    # Without a varied folded value (true parameter, disturbance scale) the distinct plants are the
    # designs': fold them exactly (cheap).
    exact = exact_plant or not any(v.target == "plant" and v.column < batch.spec.n_folded for v in p.varied)
    outcome = run_distributed(batch.source, p.config, p.model, p.runs, p.rows, exact, scheduler, workers,
                              chunk, progress, client, on_chunk)
    return collect(p, outcome, exact)


def failure_line(result: Result) -> str | None:
    """The one line of a Monte Carlo whose runs failed (their counts per verdict), None when none did."""
    failures = int(result.failed.sum())
    if not failures:
        return None
    counts = _counts(result, np.nonzero(result.outcome.done)[0])
    return (f"{failures} of {int(result.outcome.done.sum())} runs failed ("
            + ", ".join(f"{n} {k}" for k, n in counts.items()) + ")")
