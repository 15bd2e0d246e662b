"""One closed-loop run per (condition, design, reference), two at a time (the machine has 2 cores).

PD and predictive runs are `ftcgen simulate`'s (NumPy baselines on the NumPy RK4
plant); an FTC run is the sweep's C batch (the generated controller and the C plant
twin, one build per file, reference and rate, reused for every gain, input gain and
delay), which is bit-identical to `simulate` on noise-free runs (tests/sim/test_sweep.py)
and ten times faster. The substeps are the stiffness guard's. A run that diverges
is a row with ``diverged`` set, not an exception.
"""

from __future__ import annotations

import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ftcgen.codegen.lower_plant import SIM_METRICS, SIM_STATUS
from ftcgen.errors import CheckFailed
from ftcgen.model import Law, Model, ReferenceKind
from ftcgen.pipeline import load_model
from ftcgen.sim import metrics
from ftcgen.sim.batch import Batch, build_batch, default_rows, make_cases, sim_config
from ftcgen.sim.reference import ReferenceLaw
from ftcgen.sim.simulate import simulate_model, trace_metrics
from ftcgen.sim.stiffness import resolved

from paper.conditions import DURATION, SETPOINT, Condition
from paper.designs import Design

WORKERS = 2


@dataclass(frozen=True)
class Task:
    condition: Condition
    design: Design
    reference: str

    def overrides(self) -> list[str]:
        return [*self.condition.overrides(), f"reference={self.reference}",
                f"simulation.duration={DURATION[self.reference]}", *self.design.overrides]


@dataclass(frozen=True)
class Run:
    task: Task
    metrics: dict[str, Any]  # ftcgen.sim.metrics by name, plus "ripple"; empty if diverged
    t: np.ndarray
    y: np.ndarray
    r: np.ndarray
    u: np.ndarray
    x: np.ndarray  # true state per tick (rows of t)
    diverged: bool
    substeps: int

    @property
    def setpoint(self) -> bool:
        return self.task.reference == SETPOINT


def ripple(y: np.ndarray) -> float:
    """Peak-to-peak output over the last 10 % of the run: a limit cycle the mean offset hides."""
    tail = y[-max(1, len(y) // 10):]
    return float(tail.max() - tail.min())


_BATCHES: dict[tuple[object, ...], Batch] = {}  # per worker process
_TMP = tempfile.TemporaryDirectory(prefix="ftcgen-paper-")


def _batch(task: Task, model: Model) -> Batch:
    c = task.condition
    # what is compiled in: the file, rate, sensors, reference, substeps and the law's discretisation
    key = (c.setting, c.rate_hz, c.sensors, task.reference, model.simulation.substeps, model.controller.discretisation)
    if key not in _BATCHES:
        work = Path(_TMP.name) / f"{os.getpid()}-{len(_BATCHES)}"  # forked workers share _TMP
        work.mkdir()
        _BATCHES[key] = build_batch(model, work)
    return _BATCHES[key]


def execute_c(task: Task, model: Model) -> Run:
    """One FTC run in the C batch, with its trace; metrics as ``ftcgen.sim.metrics`` defines them."""
    batch = _batch(task, model)
    gains, plant, seed = default_rows(model)
    cases = make_cases(model, batch.spec, gains[None, :], plant[None, :], np.array([seed], dtype=np.uint64))
    result = batch.run(sim_config(model), cases, record=True)
    substeps = int(model.simulation.substeps or 0)
    if int(result.metrics[0, SIM_METRICS.index("status")]) != SIM_STATUS["OK"]:
        empty = np.zeros(0)
        return Run(task, {}, empty, empty, empty, empty, empty, True, substeps)
    assert result.trace is not None
    n = model.n
    trace = result.trace[0]
    law = ReferenceLaw(model)
    ticks = trace.shape[0]
    t = np.arange(ticks) / model.controller.rate_hz
    r = np.array([law.reference_jet(k)[0] for k in range(ticks)])
    y, u = trace[:, 0], trace[:, 2 * n]
    setpoint = float(r[-1]) if model.reference.kind is ReferenceKind.CONSTANT else None
    m = metrics.compute(t, y, r, u, setpoint=setpoint, period=metrics.reference_period(model)).as_dict()
    m["ripple"] = ripple(y)
    return Run(task, m, t, y, r, u, trace[:, :n], False, substeps)


def execute(task: Task) -> Run:
    model = resolved(load_model(task.condition.path, task.overrides()))
    assert model.simulation.substeps is not None
    if model.baseline.law is Law.FTC:
        return execute_c(task, model)
    try:
        trace = simulate_model(model)
    except CheckFailed:
        empty = np.zeros(0)
        return Run(task, {}, empty, empty, empty, empty, empty, True, model.simulation.substeps)
    metrics = trace_metrics(model, trace)
    metrics["ripple"] = ripple(trace.y)
    return Run(task, metrics, trace.t, trace.y, trace.xstar[:, 0], trace.u, trace.x, False, model.simulation.substeps)


def run_all(tasks: Sequence[Task], workers: int = WORKERS) -> dict[Task, Run]:
    """Every task once (duplicates are run once), with a progress line per finished run."""
    unique = list(dict.fromkeys(tasks))
    start = time.perf_counter()
    out: dict[Task, Run] = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for i, run in enumerate(pool.map(execute, unique), 1):
            out[run.task] = run
            kind = "set-point" if run.setpoint else "trajectory"
            print(f"[{i:3d}/{len(unique)}] {time.perf_counter() - start:6.1f} s  {run.task.condition.key} "
                  f"{run.task.design.block} {run.task.design.label} ({kind})", flush=True)
    return out
