"""`ftcgen simulate`: a controller in closed loop with the true plant of ``simulation:``.

The FTC is the compiled C; ``controller.law: pd | predictive`` runs the NumPy
baselines on the same plant, sensors and rate.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ftcgen.errors import CheckFailed, InputError, limit, over_limit
from ftcgen.model import Law, Model, ReferenceKind
from ftcgen.pipeline import HOST_BENCH, emit
from ftcgen.sim import metrics
from ftcgen.sim.baselines import BASELINES
from ftcgen.sim.cbuild import compile_unit
from ftcgen.sim.closedloop import Trace, run
from ftcgen.sim.metric_table import metric_unit
from ftcgen.sim.progress import TickProgress
from ftcgen.sim.stiffness import MIN_AUTO, recheck, resolve, tell
from ftcgen.sim.batch import reference_samples, run_bounds
from ftcgen.sim.verdict import Judgement, judge, reference_size, tolerance_of
from ftcgen.sim.estimators import firmware_controller


def run_ticks(model: Model, runs: int = 1) -> int:
    """Control ticks of one run of ``model``, within ``limit("sim_steps")`` (ticks x substeps) per run
    and, for ``runs`` > 1 (a sweep), ``limit("sweep_steps")`` in all; at least 2.

    Call it before and after resolving ``substeps: auto`` (``ftcgen.sim.stiffness``)."""
    sim = model.simulation
    ticks = sim.duration * model.controller.rate_hz
    # auto counts at its floor: the budget is checked before the guard runs (it samples the whole run)
    steps = ticks * (sim.substeps if sim.substeps is not None else MIN_AUTO)
    if not steps <= limit("sim_steps"):
        raise over_limit("sim_steps", "simulation.duration", _count(steps))
    if runs > 1 and not steps * runs <= limit("sweep_steps"):
        raise over_limit("sweep_steps", "--grid", _count(steps * runs))
    count = int(round(ticks))
    if count < 2:
        raise InputError("simulation.duration", f"must cover at least 2 control ticks, got {count}")
    return count


def _count(steps: float) -> str:
    return f"{steps:,.0f}" if steps < 1e15 else f"{steps:.3g}"


def simulate_model(model: Model, source: str = "", progress: bool = False) -> Trace:
    """Run the model's ``simulation:`` section with the controller its ``law`` selects.

    Within the budget of :func:`run_ticks`. A run whose true state stops being finite
    ends there (``Trace.diverged_at``; its verdict is diverged, ``ftcgen.sim.verdict``),
    never with NaN in the output. The substeps are resolved first (``ftcgen.sim.stiffness``);
    its note or warning goes to stderr (naming ``source``). ``progress``: a bar with ETA
    on a terminal's stderr once the run is projected past two seconds (``sim.progress.TickProgress``).
    """
    trace, line = simulate_run(model, progress)
    tell(line, source or model.name)
    return trace


def simulate_run(model: Model, progress: bool = False) -> tuple[Trace, str | None]:
    """:func:`simulate_model` without telling: the run and the stiffness guard's line (or None)."""
    if model.reference.kind is ReferenceKind.EXTERNAL:
        raise InputError("reference", "simulate needs the reference in the file, not external")
    run_ticks(model)
    model, line = resolve(model)
    ticks = run_ticks(model)
    bar = TickProgress(ticks) if progress else None
    try:
        if model.baseline.law is not Law.FTC:
            trace = run(model, BASELINES[model.baseline.law](model), ticks=ticks, on_tick=bar)
        else:
            emission = emit(model, HOST_BENCH)
            with tempfile.TemporaryDirectory(prefix="ftcgen-sim-") as tmp:
                module = compile_unit(emission, Path(tmp))
                trace = run(model, firmware_controller(model, module.new()), ticks=ticks, on_tick=bar)
    finally:
        if bar is not None:
            bar.close()
    if line is None and len(trace.x):  # the states the run visited, which neither x0 nor x*(t) may have touched
        line = recheck(model, trace.x, trace.acting)
    return trace, line


def run_judgement(model: Model, trace: Trace) -> Judgement:
    """The verdict of a run of ``model`` with the thresholds of its ``simulation:`` section.

    Its state bounds are the batch runner's (``batch.run_bounds``: the file's reference, x0 and
    gains), so the run gets the verdict a sweep point or a Monte Carlo sample of it gets.
    """
    thresholds = model.simulation.verdict
    r = reference_samples(model, len(trace.t))
    if not len(trace.x) or not np.all(np.isfinite(r)):
        return judge(trace, thresholds)  # not finite: diverged before any bound counts
    size = reference_size(r, float(r[0]) - (model.simulation.x0[0] if model.simulation.x0 is not None else 0.0))
    bounds = run_bounds(model, len(trace.t), size, tolerance_of(thresholds, size))
    value, i = bounds.excess(trace.x)
    return judge(trace, thresholds, (value, model.states[i]))


def verdict_failure(command: str, judgement: Judgement, line: str | None = None) -> CheckFailed:
    """The one-line failure (exit 1) of a run whose verdict is not ok; the stiffness guard's line goes with it."""
    hint = "" if line is None else f" ({line})"
    return CheckFailed(command, f"verdict {judgement.verdict.value}: {judgement.reason}{hint}")


def trace_metrics(model: Model, trace: Trace) -> dict[str, Any]:
    """The indexes of ``ftcgen.sim.metrics`` of a recorded run, by name (None for a run of fewer than 2 ticks)."""
    if len(trace.t) < 2:  # diverged at once: no index has a number
        return {k: None for k in metrics.Metrics.__dataclass_fields__}
    setpoint = float(trace.xstar[-1, 0]) if model.reference.kind is ReferenceKind.CONSTANT else None
    result = metrics.compute(trace.t, trace.y, trace.xstar[:, 0], trace.u, setpoint=setpoint,
                             period=metrics.reference_period(model))
    return result.as_dict()


def result_json(model: Model, trace: Trace, overrides: Sequence[str]) -> dict[str, Any]:
    c = model.controller
    return {
        "config": {"name": model.name, "law": model.baseline.law.value, "coordinates": c.coordinates.value,
                   "K": list(c.K), "tau": c.tau, "ell": c.ell, "rate_hz": c.rate_hz, "scalar": model.codegen.scalar.value,
                   "u_limits": list(c.u_limits) if c.u_limits else None, "u_rate_limit": c.u_rate_limit,
                   "following_error": None if c.following_error is None else
                   {"limit": c.following_error.limit, "time": c.following_error.time},
                   "kp": model.baseline.kp, "kd": model.baseline.kd,
                   "horizon": model.baseline.horizon, "duration": model.simulation.duration, "overrides": list(overrides),
                   "units": {"metrics": {k: metric_unit(k, model) for k in metrics.Metrics.__dataclass_fields__},
                             "t": model.units.time, "y": model.units.unit(model.states[0]),
                             "u": model.units.unit(model.input)}},
        "verdict": run_judgement(model, trace).as_dict(),
        "metrics": trace_metrics(model, trace),
        "t": trace.t.tolist(),
        "y": trace.y.tolist(),
        "u": trace.u.tolist(),
        "r": trace.xstar[:, 0].tolist(),
    }


def finite_json(data: Any) -> Any:
    """``data`` with every non-finite float as None: NaN and Infinity are not JSON."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: finite_json(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite_json(v) for v in data]
    return data


def json_text(data: dict[str, Any], indent: int | None = None) -> str:
    """Strict JSON (non-finite numbers written as null)."""
    return json.dumps(finite_json(data), allow_nan=False, indent=indent)
