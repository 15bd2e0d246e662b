"""Running `ftcgen sweep`: one C batch module, every grid point a run, optionally in worker processes.

The grid is validated key by key first (``sweep_grid``); what only fails in
combination (u_min > u_max, a K not admissible with this ell in physical
coordinates) is caught by the C ``_set_params`` on every point before any run.
A noise-free point runs the trajectory of ``ftcgen simulate`` with the same
values bit for bit; its metrics agree to summation order (about 1e-15; NumPy's
dot product sums pairwise). See tests/sim/test_sweep.py.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence, TextIO

import numpy as np

from ftcgen.codegen.lower_plant import SIM_METRICS, SIM_STATUS
from ftcgen.errors import InputError, stage
from ftcgen.frontend.parse import apply_overrides, read_tree
from ftcgen.model import Model
from ftcgen.pipeline import model_from_tree
from ftcgen.sim.batch import Batch, BatchSpec, Cases, SimConfig, build_batch, make_cases, sim_config, summarize
from ftcgen.sim.simulate import run_ticks
from ftcgen.sim.stiffness import resolve, tell
from ftcgen.sim.sweep_grid import Axis, Grid, build_grid, point_label


@dataclass(frozen=True)
class SweepResult:
    model: Model
    axes: tuple[Axis, ...]
    points: tuple[tuple[int, ...], ...]  # value index per axis, first axis slowest
    rows: tuple[dict[str, float | str | None], ...]  # summarize() of each point
    seconds: float
    jobs: int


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
    # Only the parent handles an interrupt (it ends the pool); a worker that raised too would print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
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


def worker_count(jobs: int, points: int) -> int:
    """``--jobs`` as used: never more workers than points or CPUs."""
    return max(1, min(jobs, points, os.cpu_count() or 1))


def sweep(path: Path, grid: Sequence[str], sets: Sequence[str] = (), jobs: int = 1,
          progress: bool = True, workdir: Path | None = None, scheduler: str | None = None) -> SweepResult:
    """Validate the grid, build controller + plant once, run every point in C.

    The file is read once; the grid's size and the whole sweep's RK4 steps are checked
    against their budgets before any value is validated or anything compiled.
    """
    if jobs < 1:
        raise InputError("--jobs", f"must be >= 1, got {jobs}")
    if not grid:
        raise InputError("--grid", "give at least one --grid key=values")
    tree = read_tree(path)
    raw = model_from_tree(apply_overrides(tree, sets), str(path))
    with stage("", str(path)):
        run_ticks(raw)  # a run too long for the budget never reaches the stiffness guard
    base, note = resolve(raw)
    built = build_grid(path, sets, base, grid, tree, budget=lambda points: run_ticks(base, runs=points))
    with stage("", str(path)):
        config = sim_config(base)
    jobs = worker_count(jobs, len(built.points))
    gains, plant, seeds = built.rows(base)
    with tempfile.TemporaryDirectory(prefix="ftcgen-sweep-") as tmp:
        batch = build_batch(base, workdir or Path(tmp))
        cases = make_cases(base, batch.spec, gains, plant, seeds)
        _check_admissible(batch, cases, built)
        tell(note, str(path))
        bar = Progress(len(cases)) if progress and scheduler is None else None
        start = time.perf_counter()
        if scheduler is None:
            metrics = run_cases(batch, config, cases, jobs, bar.update if bar else None)
        else:
            metrics = _run_on(scheduler, batch, config, base, cases, jobs, progress)
        seconds = time.perf_counter() - start
    rows = tuple(summarize(base, config, m) for m in metrics)
    return SweepResult(base, built.axes, built.points, rows, seconds, jobs)


def _run_on(scheduler: str, batch: Batch, config: SimConfig, model: Model, cases: Cases, jobs: int,
            progress: bool) -> np.ndarray:
    """``--scheduler``: the same runs on Dask (``montecarlo_run``; local: a LocalCluster of ``jobs`` workers)."""
    from ftcgen.codegen.writer import Interrupted
    from ftcgen.sim.montecarlo_run import run_distributed

    assert batch.source is not None
    outcome = run_distributed(batch.source, config, model, len(cases), cases.part, scheduler=scheduler,
                              workers=jobs, progress=progress)
    if outcome.partial:
        raise Interrupted(outcome.signum or 2)
    return outcome.metrics


def _check_admissible(batch: Batch, cases: Cases, grid: Grid) -> None:
    """One tick per point: _set_params must accept every combination, as the YAML would."""
    probe = batch.run(SimConfig(ticks=1, r_from=0, ise_ticks=1, tail_ticks=1), cases).metrics
    bad = np.nonzero(probe[:, SIM_METRICS.index("status")] == SIM_STATUS["EPARAM"])[0]
    if bad.size:
        where = point_label(grid.axes, grid.points[int(bad[0])])
        raise InputError("--grid", f"{where}: rejected by {batch.spec.name}_set_params (K, tau, ell and u_limits "
                                   f"are not admissible together); {bad.size} point(s) in all")
