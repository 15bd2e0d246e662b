"""`ftcgen sweep`: closed-loop runs over a grid of gains and plant mismatch, entirely in C.

    ftcgen sweep sea.yaml --grid controller.tau=-0.15:0:0.05 --grid controller.ell=100,200,300
                 [--jobs N] [--out results.csv] [--plot heatmap.png] [--metric ise] [--set key=value ...]

A grid value list is ``start:stop:step`` (decimal arithmetic, stop included) or a
comma list of YAML values (``[1, 4, 6, 4],[1, 6, 12, 8]`` for a vector key). Every
value is validated as the YAML would be (``load_model`` with the value as a
``--set`` override, once per value); what only fails in combination (u_min > u_max,
a K not admissible with this ell in physical coordinates) is caught by the C
``_set_params`` on every point before any run. All runs share the file's noise seed
(common random numbers: grid points differ by their parameters, not their noise).

The CSV has the grid keys, then ``SUMMARY_COLUMNS`` (status, ISE over the last
period or second, offset = mean error over the last 10 %, final and peak error
there, peak |u|, and overshoot / settling time for a set-point), one row per point,
first key slowest. A noise-free point runs the trajectory of ``ftcgen simulate``
with the same values bit for bit; its metrics agree to summation order (about
1e-15; NumPy's dot product sums pairwise). See tests/test_sweep.py.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import multiprocessing
import re
import sys
import tempfile
import time
from dataclasses import dataclass
from decimal import ROUND_FLOOR, Decimal, InvalidOperation
from pathlib import Path
from typing import Callable, Sequence, TextIO

import numpy as np

from ftcgen.sim.batch import (SUMMARY_COLUMNS, Batch, BatchSpec, Cases, SimConfig, build_batch, default_rows, make_cases,
                          sim_config, summarize)
from ftcgen.errors import InputError
from ftcgen.codegen.lower_plant import SIM_METRICS, SIM_STATUS
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.frontend.yamlload import load_yaml

MAX_VALUES = 10_000  # per axis: a mistyped step should fail, not run for a day
MAX_POINTS = 1_000_000
KEYS = ("controller.K", "controller.K[i]", "controller.poles", "controller.tau", "controller.ell",
        "controller.u_limits", "controller.u_limits[i]", "simulation.parameters.<name>")
_INDEXED = re.compile(r"controller\.(K|u_limits)\[(\d+)\]\Z")
_PARAM = re.compile(r"simulation\.parameters\.([A-Za-z][A-Za-z0-9_]*)\Z")


@dataclass(frozen=True)
class Axis:
    """One --grid key: the validated numbers it writes into the gains or plant row, per value."""

    key: str
    labels: tuple[str, ...]  # CSV text of each value
    target: str  # "gains" (k1..kn, tau, ell, u_min, u_max) or "plant" (true parameters)
    columns: tuple[int, ...]
    values: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class SweepResult:
    model: Model
    axes: tuple[Axis, ...]
    points: tuple[tuple[int, ...], ...]  # value index per axis, first axis slowest
    rows: tuple[dict[str, float | str | None], ...]  # summarize() of each point
    seconds: float
    jobs: int

    def csv_text(self) -> str:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow([a.key for a in self.axes] + list(SUMMARY_COLUMNS))
        for point, row in zip(self.points, self.rows):
            labels = [a.labels[i] for a, i in zip(self.axes, point)]
            writer.writerow(labels + ["" if row[c] is None else _cell(row[c]) for c in SUMMARY_COLUMNS])
        return buf.getvalue()


def _cell(value: float | str | None) -> str:
    return value if isinstance(value, str) else repr(float(value))  # type: ignore[arg-type]


# ------------------------------------------------------------------ grid syntax


def parse_grid(item: str) -> tuple[str, list[str]]:
    """``key=values`` -> (key, value texts as YAML)."""
    key, sep, spec = item.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise InputError("--grid", f"expected key=values, got {item!r}")
    where = f"--grid {key}"
    if ":" in spec and "[" not in spec:
        values = _expand_range(where, spec)
    else:
        values = _split_items(where, spec)
    if len(values) > MAX_VALUES:
        raise InputError(where, f"{len(values)} values; at most {MAX_VALUES} per key")
    return key, values


def _expand_range(where: str, spec: str) -> list[str]:
    parts = spec.split(":")
    try:
        start, stop, step = (Decimal(p.strip()) for p in parts) if len(parts) == 3 else (None, None, None)
    except InvalidOperation:
        start = None
    if start is None or stop is None or step is None or not all(d.is_finite() for d in (start, stop, step)):
        raise InputError(where, f"expected start:stop:step with three numbers, got {spec!r}")
    if step == 0:
        raise InputError(where, "step must not be 0")
    span = (stop - start) / step
    if span < 0:
        raise InputError(where, f"step {step} goes away from stop {stop}")
    # Decimal arithmetic is exact for decimal inputs, so stop is included without
    # the float drift that makes -0.15 + 3 * 0.05 a positive tau.
    count = int(span.to_integral_value(rounding=ROUND_FLOOR)) + 1
    if count > MAX_VALUES:
        raise InputError(where, f"{count} values; at most {MAX_VALUES} per key")
    return [str(start + i * step) for i in range(count)]


def _split_items(where: str, spec: str) -> list[str]:
    """Split at commas outside brackets: ``[1, 2],[3, 4]`` is two items."""
    items: list[str] = []
    current: list[str] = []
    depth = 0
    for ch in spec:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
            if depth < 0:
                raise InputError(where, f"unbalanced ']' in {spec!r}")
        if ch == "," and depth == 0:
            items.append("".join(current).strip())
            current = []
        else:
            current.append(ch)
    if depth != 0:
        raise InputError(where, f"unbalanced '[' in {spec!r}")
    items.append("".join(current).strip())
    if any(not i for i in items):
        raise InputError(where, f"empty value in {spec!r}")
    return items


# ------------------------------------------------------------------ validation


def build_axis(path: Path, sets: Sequence[str], base: Model, key: str, items: Sequence[str]) -> Axis:
    """Validate every value of one key through ``load_model`` and read back the numbers it means."""
    n = base.n
    overrides: Callable[[str], list[str]]
    extract: Callable[[Model], tuple[float, ...]]
    target = "gains"
    indexed, param = _INDEXED.match(key), _PARAM.match(key)
    scalar = True
    if key in ("controller.tau", "controller.ell"):
        attr = key.split(".")[1]
        columns: tuple[int, ...] = (n if attr == "tau" else n + 1,)
        overrides = lambda v: [f"{key}={v}"]  # noqa: E731
        extract = lambda m: (float(getattr(m.controller, attr)),)  # noqa: E731
    elif key in ("controller.K", "controller.poles"):
        other = "controller.poles" if key == "controller.K" else "controller.K"
        columns, scalar = tuple(range(n)), False
        overrides = lambda v: [f"{key}={v}", f"{other}=null"]  # noqa: E731
        extract = lambda m: tuple(m.controller.K)  # noqa: E731
    elif key == "controller.u_limits":
        columns, scalar = (n + 2, n + 3), False
        overrides = lambda v: [f"{key}={v}"]  # noqa: E731
        extract = _limits
    elif indexed and indexed.group(1) == "K":
        i = int(indexed.group(2))
        if i >= n:
            raise InputError(f"--grid {key}", f"K has {n} entries, k1..k{n} are K[0]..K[{n - 1}]")
        K = [repr(k) for k in base.controller.K]
        columns = (i,)
        overrides = lambda v: [f"controller.K=[{', '.join(K[:i] + [v] + K[i + 1:])}]", "controller.poles=null"]  # noqa: E731
        extract = lambda m: (float(m.controller.K[i]),)  # noqa: E731
    elif indexed:
        i = int(indexed.group(2))
        if base.controller.u_limits is None:
            raise InputError(f"--grid {key}", "the model has no u_limits; grid controller.u_limits=[lo, hi],... instead")
        if i > 1:
            raise InputError(f"--grid {key}", "u_limits has two entries, [0] (lower) and [1] (upper)")
        lim = [repr(v) for v in base.controller.u_limits]
        columns = (n + 2 + i,)
        overrides = lambda v: [f"controller.u_limits=[{', '.join(lim[:i] + [v] + lim[i + 1:])}]"]  # noqa: E731
        extract = lambda m: (_limits(m)[i],)  # noqa: E731
    elif param:
        name = param.group(1)
        if name not in base.parameters:
            raise InputError(f"--grid {key}", f"unknown parameter {name!r}; the model has {', '.join(base.parameters) or 'none'}")
        target, columns = "plant", (list(base.parameters).index(name),)
        overrides = lambda v: [f"{key}={v}"]  # noqa: E731
        extract = lambda m: (float(m.simulation.parameters[name]),)  # noqa: E731
    else:
        raise InputError("--grid", f"unknown key {key!r}; one of {', '.join(KEYS)}")
    values, labels = [], []
    for item in items:
        values.append(extract(load_model(path, [*sets, *overrides(item)])))
        labels.append(repr(values[-1][0]) if scalar else json.dumps(load_yaml(item, f"--grid {key}")))
    return Axis(key, tuple(labels), target, columns, tuple(values))


def _limits(m: Model) -> tuple[float, float]:
    return m.controller.u_limits if m.controller.u_limits is not None else (-math.inf, math.inf)


def _check_overlap(axes: Sequence[Axis]) -> None:
    seen: dict[tuple[str, int], str] = {}
    for a in axes:
        for c in a.columns:
            if (a.target, c) in seen:
                raise InputError(f"--grid {a.key}", f"overlaps --grid {seen[(a.target, c)]}")
            seen[(a.target, c)] = a.key


# ------------------------------------------------------------------ running


class Progress:
    """A one-line progress bar on stderr (a line per 10 % when stderr is not a terminal)."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30) -> None:
        self.total, self.width = total, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self.shown = -1

    def update(self, done: int) -> None:
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        frac = done / self.total if self.total else 1.0
        if not self.tty and int(10 * frac) == self.shown and done < self.total:
            return
        self.shown = int(10 * frac)
        bar = "#" * int(self.width * frac) + "-" * (self.width - int(self.width * frac))
        text = f"sweep [{bar}] {done}/{self.total} runs, {done / elapsed:,.0f} runs/s"
        self.stream.write(("\r" + text) if self.tty else (text + "\n"))
        if self.tty and done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


_WORKER: Batch | None = None


def _worker_init(spec: BatchSpec) -> None:
    global _WORKER
    _WORKER = Batch(spec)  # load the compiled module once per worker process


def _worker_run(task: tuple[SimConfig, Cases]) -> np.ndarray:
    assert _WORKER is not None
    return _WORKER.run(*task).metrics


def run_cases(batch: Batch, config: SimConfig, cases: Cases, jobs: int = 1,
              progress: Callable[[int], None] | None = None) -> np.ndarray:
    """Metrics rows of every case, in order; ``jobs`` worker processes when > 1."""
    count = len(cases)
    # Chunks of a few lane groups: small enough for a live progress bar and load balance.
    chunk = max(4, min(64, 4 * math.ceil(count / (4 * 8 * max(jobs, 1)))))
    tasks = [(config, cases.part(i, min(i + chunk, count))) for i in range(0, count, chunk)]
    parts, done = [], 0
    if jobs <= 1:
        results = (batch.run(*t).metrics for t in tasks)
        for part in results:
            parts.append(part)
            done += len(part)
            if progress:
                progress(done)
    else:
        with multiprocessing.get_context().Pool(jobs, initializer=_worker_init, initargs=(batch.spec,)) as pool:
            for part in pool.imap(_worker_run, tasks):
                parts.append(part)
                done += len(part)
                if progress:
                    progress(done)
    return np.concatenate(parts) if parts else np.zeros((0, len(SIM_METRICS)))


def sweep(path: Path, grid: Sequence[str], sets: Sequence[str] = (), jobs: int = 1,
          progress: bool = True, workdir: Path | None = None) -> SweepResult:
    """Validate the grid, build controller + plant once, run every point in C."""
    if jobs < 1:
        raise InputError("--jobs", f"must be >= 1, got {jobs}")
    if not grid:
        raise InputError("--grid", "give at least one --grid key=values")
    base = load_model(path, sets)
    axes = tuple(build_axis(path, sets, base, *parse_grid(item)) for item in grid)
    keys = [a.key for a in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise InputError(f"--grid {k}", "given twice")
    _check_overlap(axes)
    total = math.prod(len(a.values) for a in axes)
    if total > MAX_POINTS:
        raise InputError("--grid", f"{total} points; at most {MAX_POINTS}")
    config = sim_config(base)
    points = tuple(itertools.product(*(range(len(a.values)) for a in axes)))
    g0, p0, seed = default_rows(base)
    gains, plant = np.tile(g0, (total, 1)), np.tile(p0, (total, 1))
    for j, point in enumerate(points):
        for a, i in zip(axes, point):
            (gains if a.target == "gains" else plant)[j, list(a.columns)] = a.values[i]
    with tempfile.TemporaryDirectory(prefix="ftcgen-sweep-") as tmp:
        batch = build_batch(base, workdir or Path(tmp))
        cases = make_cases(base, batch.spec, gains, plant, np.full(total, seed, dtype=np.uint64))
        _check_admissible(batch, cases, axes, points)
        bar = Progress(total) if progress else None
        start = time.perf_counter()
        metrics = run_cases(batch, config, cases, jobs, bar.update if bar else None)
        seconds = time.perf_counter() - start
    rows = tuple(summarize(base, config, m) for m in metrics)
    return SweepResult(base, axes, points, rows, seconds, jobs)


def _check_admissible(batch: Batch, cases: Cases, axes: Sequence[Axis], points: Sequence[tuple[int, ...]]) -> None:
    """One tick per point: _set_params must accept every combination, as the YAML would."""
    probe = batch.run(SimConfig(ticks=1, r_from=0, ise_ticks=1, tail_ticks=1), cases).metrics
    bad = np.nonzero(probe[:, SIM_METRICS.index("status")] == SIM_STATUS["EPARAM"])[0]
    if bad.size:
        point = points[int(bad[0])]
        where = ", ".join(f"{a.key}={a.labels[i]}" for a, i in zip(axes, point))
        raise InputError("--grid", f"{where}: rejected by {batch.spec.name}_set_params (K, tau, ell and u_limits "
                                   f"are not admissible together); {bad.size} point(s) in all")


# ------------------------------------------------------------------ output


def plot_heatmap(result: SweepResult, metric: str, out: Path) -> Path:
    """A 2-D grid as an image of one metric (log colour scale when it spans decades)."""
    from ftcgen.sim.plots import _pyplot

    if len(result.axes) != 2:
        raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(result.axes)}")
    plt = _pyplot()
    from matplotlib.colors import LogNorm

    ya, xa = result.axes
    image = np.full((len(ya.values), len(xa.values)), np.nan)
    for (i, j), row in zip(result.points, result.rows):
        value = row[metric]
        image[i, j] = float(value) if isinstance(value, (int, float)) else np.nan
    finite = image[np.isfinite(image)]
    norm = LogNorm() if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min() else None
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(xa.values), 1.2 + 0.6 * len(ya.values)))
    shown = ax.imshow(image, origin="lower", aspect="auto", norm=norm, cmap="viridis")
    ax.set_xticks(range(len(xa.labels)), xa.labels, rotation=45 if len(xa.labels) > 6 else 0)
    ax.set_yticks(range(len(ya.labels)), ya.labels)
    ax.set_xlabel(xa.key)
    ax.set_ylabel(ya.key)
    ax.set_title(f"{result.model.name}: {metric}")
    fig.colorbar(shown, ax=ax, label=metric)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def best_line(result: SweepResult, metric: str) -> str:
    scored = [(v, k) for k, r in enumerate(result.rows) if isinstance(v := r[metric], float)]
    if not scored:
        return f"no run has a finite {metric}"
    value, k = min(scored)
    where = ", ".join(f"{a.key}={a.labels[i]}" for a, i in zip(result.axes, result.points[k]))
    return f"lowest {metric}: {value:.6g} at {where}"


def sweep_main(path: Path, grid: Sequence[str], sets: Sequence[str], jobs: int, out: Path | None,
               plot: Path | None, metric: str) -> None:
    """The CLI: check outputs first, run, then write CSV (file or stdout) and the heatmap."""
    from ftcgen.codegen.writer import write_files

    if metric not in SUMMARY_COLUMNS or metric == "status":
        raise InputError("--metric", f"must be one of {', '.join(c for c in SUMMARY_COLUMNS if c != 'status')}, got {metric!r}")
    for flag, target in (("--out", out), ("--plot", plot)):
        if target is not None and not target.parent.is_dir():
            raise InputError(flag, f"directory {target.parent} does not exist")
    if plot is not None:
        from ftcgen.sim.plots import _pyplot

        _pyplot()  # a missing matplotlib is bad input before, not after, the runs
        if len(grid) != 2:
            raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(grid)}")
    result = sweep(path, grid, sets, jobs)
    text = result.csv_text()
    summary = (f"{len(result.rows)} runs in {result.seconds:.2f} s ({len(result.rows) / max(result.seconds, 1e-9):,.0f} "
               f"runs/s, {result.jobs} job(s)); {best_line(result, metric)}")
    if out is not None:
        write_files(out.parent, {out.name: text})
        print(out)
        print(summary)
    else:
        sys.stdout.write(text)
        print(summary, file=sys.stderr)
    if plot is not None:
        print(plot_heatmap(result, metric, plot))

