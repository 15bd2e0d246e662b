"""The controller's C for one scalar type, and its closed loop recorded on the host bench.

What the firmware measurements replay on the target (``report``, ``meas_cost``, the PIL
tests and the benches): the generated files in a folder, and per tick what the C was
given and what it returned while it ran the model's loop compiled with cffi.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ftcgen.codegen.cunit import CUnit
from ftcgen.model import Model
from ftcgen.pipeline import generate_sources, load_model
from ftcgen.symbolic.derive import SymbolicSystem

LOOP_TICKS = 200          # closed loop recorded on the host (PIL tests, bench baselines)


def generate_c(model_path: str | Path, scalar: str, out_dir: Path,
               overrides: Sequence[str] = ()) -> tuple[Model, CUnit, Path]:
    """Generate the model's files in ``scalar`` into ``out_dir``; returns the .c path too."""
    model, _, unit, c_file = generate_system(model_path, scalar, out_dir, overrides)
    return model, unit, c_file


def generate_system(model_path: str | Path, scalar: str, out_dir: Path,
                    overrides: Sequence[str] = ()) -> tuple[Model, SymbolicSystem, CUnit, Path]:
    """``generate_c`` that also returns the derived system (for the reference period)."""
    model = load_model(model_path, [*overrides, f"controller.scalar={scalar}"])
    system, unit, files = generate_sources(model)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out_dir / name).write_text(text, encoding="utf-8")
    return model, system, unit, out_dir / f"{unit.name}.c"


@dataclass(frozen=True)
class Recording:
    """A host closed loop: what the C was given and what it returned, per tick."""

    start_tick: int
    x: np.ndarray         # measured states, in the controller's scalar type
    r: np.ndarray | None  # reference jets passed to _step_ref (None: _step was used)
    u: np.ndarray
    rc: np.ndarray
    xhat: np.ndarray | None = None  # meas: the estimate of each _step_meas (what _step would be given)


def record_loop(model: Model, unit: CUnit, c_file: Path, workdir: Path, ticks: int = LOOP_TICKS,
                start_tick: int = 0, step_ref: bool = False, meas: bool = False) -> Recording:
    """Run the model's closed loop on the host bench with the C compiled by cffi.

    ``meas`` runs it encoder-only (``_step_meas``): the recording holds the measured states y.
    """
    from ftcgen.sim import closedloop
    from ftcgen.sim.cbuild import compile_unit
    from ftcgen.sim.estimators import MeasuredController
    from ftcgen.sim.reference import ReferenceLaw

    c_file = Path(c_file)
    files = {p.name: p.read_text(encoding="utf-8") for p in (c_file.with_suffix(".h"), c_file)}
    module = compile_unit(unit, files, Path(workdir))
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
    if isinstance(ctrl, MeasuredController):
        x, xhat = np.array(ctrl.samples).astype(dtype), np.array(ctrl.estimates).astype(dtype)
    return Recording(start_tick, x, r, trace.u.astype(dtype), trace.rc.astype(int), xhat)
