"""A set-point sweep ranks designs by the ISE after the first entry into the band (sim/metrics.ise_setpoint)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ftcgen
from ftcgen.pipeline import read_file
from ftcgen.sim import metrics
from ftcgen.sim.simulate import simulate_model
from ftcgen.sim.sweep_run import sweep

ROOT = Path(__file__).resolve().parents[2]
SEA = ROOT / "sea.yaml"
SETPOINT = ["reference=0.5", "sensors=null"]  # full state, 4 s: every design is at rest long before the end
ELLS = (120.0, 200.0, 320.0)


def test_set_point_ise_separates_designs_and_agrees_with_simulate() -> None:
    result = sweep(read_file(SEA), [f"controller.ell={','.join(str(e) for e in ELLS)}"], SETPOINT, progress=False)
    swept = [row["ise"] for row in result.rows]
    assert all(isinstance(v, float) for v in swept)
    for ell, value in zip(ELLS, swept):
        model = ftcgen.load(SEA, set=[*SETPOINT, f"controller.ell={ell}"])
        trace = simulate_model(model)
        y0 = float(trace.y[0])
        reference = metrics.ise_setpoint(trace.t, trace.y, trace.xstar[:, 0], 0.5, y0)
        assert value == reference or abs(value - reference) <= 1e-12 * reference  # summation order only
        # The old definition, the ISE of the last second, is what is left at rest: orders smaller.
        last = metrics.ise(trace.t, trace.y, trace.xstar[:, 0], None)
        assert last < 1e-3 * value, (last, value)
    # Distinct designs, distinct numbers: the ranking is not rounding noise.
    spread = np.ptp(np.log10(swept))
    assert spread > 0.1, swept
