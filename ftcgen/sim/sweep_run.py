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
import signal
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ftcgen.codegen.lower_plant import LANES, SIM_METRICS, SIM_STATUS
from ftcgen.codegen.plant_row import plant_row
from ftcgen.util.writer import SignalRecord, signals_to
from ftcgen.errors import InputError, stage
from ftcgen.model import Model
from ftcgen.pipeline import ModelFile
from ftcgen.sim.progress import Progress
from ftcgen.sim.batch import Batch, BatchSpec, Cases, SimConfig, build_batch, make_cases, sim_config, summarize
from ftcgen.sim.montecarlo_run import POLL_S, check_scheduler
from ftcgen.sim.parallel import cap_workers
from ftcgen.sim.simulate import run_ticks
from ftcgen.sim.stiffness import resolve, resolve_runs, tell
from ftcgen.sim.sweep_grid import Axis, Grid, build_grid, point_label, swept_base


@dataclass(frozen=True)
class SweepResult:
    model: Model
    axes: tuple[Axis, ...]
    points: tuple[tuple[int, ...], ...]  # value index per axis, first axis slowest
    rows: tuple[dict[str, float | str | None], ...]  # summarize() of each point
    seconds: float
    jobs: int
    partial: bool = False  # interrupted: only the finished points are in points and rows
    signum: int | None = None  # the signal that interrupted it
    planned: int = 0  # points of the whole grid (0: as many as rows)


_WORKER: Batch | None = None


def _worker_init(spec: BatchSpec) -> None:
    global _WORKER
    # Only the parent handles an interrupt (it ends the pool); a worker that raised too would print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    _WORKER = Batch(spec)  # load the compiled module once per worker process


def _worker_run(task: tuple[SimConfig, Cases]) -> np.ndarray:
    assert _WORKER is not None
    return _WORKER.run(*task).metrics


def run_cases(batch: Batch, config: SimConfig, cases: Cases, jobs: int = 1,
              progress: Callable[[int], None] | None = None, stop: SignalRecord | None = None) -> np.ndarray:
    """Metrics rows of the cases, in order; ``jobs`` worker processes when > 1.

    ``stop``: once it records a signal (SIGINT, SIGTERM, SIGHUP), no further chunk is started or
    awaited and the rows of the chunks finished so far are returned: a prefix of the cases
    (``imap`` keeps their order), shorter than ``cases`` when interrupted.
    """
    count = len(cases)
    # Chunks of whole lane groups (the C runs LANES side by side; a short group wastes its empty
    # lanes' arithmetic and overlaps fewer libm calls): small enough for a live progress bar and load balance.
    chunk = max(LANES, min(8 * LANES, LANES * math.ceil(count / (LANES * 8 * max(jobs, 1)))))
    tasks = [(config, cases.part(i, min(i + chunk, count))) for i in range(0, count, chunk)]
    parts: list[np.ndarray] = []
    stopped = (lambda: stop.signum is not None) if stop is not None else (lambda: False)

    def record(part: np.ndarray) -> None:
        parts.append(part)
        if progress:
            progress(sum(len(p) for p in parts))

    if jobs <= 1:
        for task in tasks:
            if stopped():
                break
            record(batch.run(*task).metrics)
    else:
        with multiprocessing.get_context().Pool(jobs, initializer=_worker_init, initargs=(batch.spec,)) as pool:
            results = pool.imap(_worker_run, tasks)
            while len(parts) < len(tasks) and not stopped():
                try:
                    record(results.next(timeout=POLL_S))
                except multiprocessing.TimeoutError:  # look at stop again
                    continue
    return np.concatenate(parts) if parts else np.zeros((0, len(SIM_METRICS)))


def worker_count(jobs: int, points: int, say: bool = True) -> int:
    """``--jobs`` as used: never more workers than points, usable cores or memory (a line when the last two bind)."""
    return cap_workers(jobs, "--jobs", work=points, say=say)


def sweep(file: ModelFile, grid: Sequence[str], sets: Sequence[str] = (), jobs: int = 1,
          progress: bool = True, workdir: Path | None = None, scheduler: str | None = None) -> SweepResult:
    """Validate the grid, build controller + plant once, run every point in C.

    The file was read once, by the caller (``file``); the grid's size and the whole sweep's RK4 steps are checked
    against their budgets before any value is validated or anything compiled.
    """
    if jobs < 1:
        raise InputError("--jobs", f"must be >= 1, got {jobs}")
    if not grid:
        raise InputError("--grid", "give at least one --grid key=values")
    if scheduler is not None:
        check_scheduler(scheduler, reach=True)  # a wrong or dead scheduler: exit 2 before any compile
    raw, base, note = swept_base(file, sets)

    def budget(points: int) -> None:  # before any grid value is validated
        run_ticks(base, runs=points)

    built = build_grid(file, sets, base, grid, budget=budget)
    gains, plant, seeds = built.rows(base)
    # one substep count for every point: the stiffest point's (a grid over the plant can stiffen it)
    base, note = resolve_runs(raw, plant[:, :len(plant_row(base).folded)], "grid point")
    budget(len(built.points))
    with stage("", file.source):
        config = sim_config(base, gains)  # the state bounds' loop speed: the fastest point's
    jobs = worker_count(jobs, len(built.points), say=scheduler in (None, "local"))
    with tempfile.TemporaryDirectory(prefix="ftcgen-sweep-") as tmp:
        batch = build_batch(base, workdir or Path(tmp))
        cases = make_cases(base, batch.spec, gains, plant, seeds)
        _check_admissible(batch, cases, built)
        tell(note, file.source)
        bar = Progress(len(cases)) if progress and scheduler is None else None
        start = time.perf_counter()
        stop = SignalRecord()
        with signals_to(stop):  # Ctrl-C: keep what finished (sweep_output writes it, marked partial)
            if scheduler is None:
                metrics = run_cases(batch, config, cases, jobs, bar.update if bar else None, stop)
                done = np.arange(len(cases)) < len(metrics)
                metrics = np.concatenate([metrics, np.full((len(cases) - len(metrics), len(SIM_METRICS)), np.nan)])
            else:
                metrics, done, signum = _run_on(scheduler, batch, config, base, cases, jobs, progress)
                stop.signum = stop.signum or signum
        if bar is not None:
            bar.close()
        seconds = time.perf_counter() - start
    finished = np.nonzero(done)[0]
    rows = tuple(summarize(base, config, metrics[k]) for k in finished)
    points = tuple(built.points[int(k)] for k in finished)
    partial = stop.signum is not None and len(finished) < len(cases)
    return SweepResult(base, built.axes, points, rows, seconds, jobs, partial, stop.signum if partial else None,
                       len(cases))


def _run_on(scheduler: str, batch: Batch, config: SimConfig, model: Model, cases: Cases, jobs: int,
            progress: bool) -> tuple[np.ndarray, np.ndarray, int | None]:
    """``--scheduler``: the same runs on Dask (``montecarlo_run``; local: a LocalCluster of ``jobs`` workers).

    Metrics of every case (NaN where not finished), which finished, and the signal that stopped it.
    """
    from ftcgen.sim.montecarlo_run import run_distributed

    assert batch.source is not None
    outcome = run_distributed(batch.source, config, model, len(cases), cases.part, scheduler=scheduler,
                              workers=jobs, progress=progress, option="--jobs")
    return outcome.metrics, outcome.done, outcome.signum if outcome.partial else None


def _check_admissible(batch: Batch, cases: Cases, grid: Grid) -> None:
    """One tick per point: _set_params must accept every combination, as the YAML would."""
    probe = batch.run(SimConfig(ticks=1, r_from=0, ise_ticks=1, tail_ticks=1), cases).metrics
    bad = np.nonzero(probe[:, SIM_METRICS.index("status")] == SIM_STATUS["EPARAM"])[0]
    if bad.size:
        where = point_label(grid.axes, grid.points[int(bad[0])])
        raise InputError("--grid", f"{where}: rejected by {batch.spec.name}_set_params (K, tau, ell and u_limits "
                                   f"are not admissible together); {bad.size} point(s) in all")
