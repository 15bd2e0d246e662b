"""`ftcgen simulate`: a controller in closed loop with the true plant of ``simulation:``.

The FTC is the compiled C; ``controller.law: pd | predictive`` runs the NumPy
baselines on the same plant, sensors and rate.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any, Sequence

from ftcgen.errors import InputError
from ftcgen.model import Law, Model, ReferenceKind
from ftcgen.pipeline import generate_sources
from ftcgen.sim import metrics
from ftcgen.sim.baselines import BASELINES
from ftcgen.sim.cbuild import compile_unit
from ftcgen.sim.closedloop import Trace, run


def simulate_model(model: Model) -> Trace:
    """Run the model's ``simulation:`` section with the controller its ``law`` selects."""
    if model.reference.kind is ReferenceKind.EXTERNAL:
        raise InputError("reference", "simulate needs the reference in the file, not external")
    if model.baseline.law is not Law.FTC:
        return run(model, BASELINES[model.baseline.law](model))
    _, unit, files = generate_sources(model)
    with tempfile.TemporaryDirectory(prefix="ftcgen-sim-") as tmp:
        module = compile_unit(unit, files, Path(tmp))
        return run(model, module.new())


def trace_metrics(model: Model, trace: Trace) -> dict[str, Any]:
    """The indexes of ``ftcgen.sim.metrics`` of a recorded run, by name."""
    setpoint = float(trace.xstar[-1, 0]) if model.reference.kind is ReferenceKind.CONSTANT else None
    result = metrics.compute(trace.t, trace.y, trace.xstar[:, 0], trace.u, setpoint=setpoint,
                             period=metrics.reference_period(model))
    return result.as_dict()


def result_json(model: Model, trace: Trace, overrides: Sequence[str]) -> dict[str, Any]:
    c = model.controller
    return {
        "config": {"name": model.name, "law": model.baseline.law.value, "coordinates": c.coordinates.value,
                   "K": list(c.K), "tau": c.tau, "ell": c.ell, "rate_hz": c.rate_hz, "scalar": model.codegen.scalar.value,
                   "u_limits": list(c.u_limits) if c.u_limits else None, "kp": model.baseline.kp, "kd": model.baseline.kd,
                   "horizon": model.baseline.horizon, "duration": model.simulation.duration, "overrides": list(overrides)},
        "metrics": trace_metrics(model, trace),
        "t": trace.t.tolist(),
        "y": trace.y.tolist(),
        "u": trace.u.tolist(),
        "r": trace.xstar[:, 0].tolist(),
    }


def json_text(data: dict[str, Any]) -> str:
    return json.dumps(data, allow_nan=False)
