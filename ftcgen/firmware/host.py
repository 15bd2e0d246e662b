"""The controller's C for one scalar type, and its closed loop recorded on the host bench.

What the firmware measurements replay on the target (``report``, ``meas_cost``, the PIL
tests and the benches): the generated files in a folder (through ``pipeline.emit`` and the
writer), and per tick what the C was given and what it returned while it ran the model's
loop compiled with cffi.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ftcgen.codegen.cunit import CUnit
from ftcgen.util.writer import write_scratch
from ftcgen.model import Model, Scalar
from ftcgen.pipeline import HOST_BENCH, EmitOptions, Emission, emit
from ftcgen.symbolic.derive import SymbolicSystem

LOOP_TICKS = 200          # closed loop recorded on the host (PIL tests, bench baselines)


@dataclass(frozen=True)
class Generated:
    """One scalar type of a model emitted into a build directory: the emission and its C file there."""

    emission: Emission
    c_file: Path

    @property
    def model(self) -> Model:
        return self.emission.model

    @property
    def unit(self) -> CUnit:
        return self.emission.unit

    @property
    def system(self) -> SymbolicSystem:
        return self.emission.system


def generate_system(model: Model, scalar: str, out_dir: Path, estimator: bool = True) -> Generated:
    """Emit ``model`` in ``scalar`` ("float" or "double") into ``out_dir`` (``estimator=False``: without
    ``sensors:``); the emission carries the cffi declarations for :func:`record_loop`."""
    emission = emit(model, EmitOptions(HOST_BENCH.artefacts, Scalar(scalar), estimator))
    write_scratch(Path(out_dir), emission.files)
    return Generated(emission, Path(out_dir) / emission.c_file)


@dataclass(frozen=True)
class Recording:
    """A host closed loop: what the C was given and what it returned, per tick."""

    start_tick: int
    x: np.ndarray         # measured states, in the controller's scalar type
    r: np.ndarray | None  # reference jets passed to _step_ref (None: _step was used)
    u: np.ndarray
    rc: np.ndarray
    xhat: np.ndarray | None = None  # meas: the estimate of each _step_meas (what _step would be given)
    counts: np.ndarray | None = None  # meas with integer encoders: the int32 counts _step_counts was given


def record_loop(generated: Generated, workdir: Path, ticks: int = LOOP_TICKS,
                start_tick: int = 0, step_ref: bool = False, meas: bool = False) -> Recording:
    """Run the model's closed loop on the host bench with the C compiled by cffi.

    ``meas`` runs it encoder-only (``_step_meas``): the recording holds the measured states y.
    """
    from ftcgen.sim import closedloop
    from ftcgen.sim.cbuild import compile_unit
    from ftcgen.sim.estimators import MeasuredController
    from ftcgen.sim.reference import ReferenceLaw

    model = generated.model
    module = compile_unit(generated.emission, Path(workdir))
    raw = module.new()
    raw.set_tick(start_tick)
    ctrl = MeasuredController(raw) if meas else raw
    law = ReferenceLaw(model) if step_ref else None
    trace = closedloop.run(model, ctrl, law, ticks=ticks, use_step_ref=step_ref)
    dtype = module.dtype
    r = None
    if law is not None:
        r = np.array([law.reference_jet(start_tick + k, exact_time=True) for k in range(ticks)])
        r = r.astype(dtype)
    x: np.ndarray = trace.measured.astype(dtype)
    xhat: np.ndarray | None = None
    counts: np.ndarray | None = None
    if isinstance(ctrl, MeasuredController):
        x, xhat = np.array(ctrl.samples).astype(dtype), np.array(ctrl.estimates).astype(dtype)
        counts = np.array(ctrl.counts, dtype=np.int64) if ctrl.counts else None
    return Recording(start_tick, x, r, trace.u.astype(dtype), trace.rc.astype(int), xhat, counts)
