"""Encoder-only closed loop (docs/mathematics.md, the estimator): the C's _step_meas against the independent NumPy estimator.

For every example with ``sensors:``, each estimator, each scalar type: the plant
runs in NumPy, the C sees only the measured (quantised) states, and at every tick
the C's ``_estimate`` must match ``EstimatorReference`` on the same samples and u the
NumPy law on the C's estimate and x* (as the core bench, ``conftest.assert_matches_reference``).

Levant runs at a tenth of the file's L: outside its boundary layer often, yet
contracting. Far below that (L/100 on sea) the differentiator stays in its outer
branch, where z1 moves by a fixed step and nothing pulls a rounding error back, so a
float C and a float64 reference follow different trajectories of a non-contracting
map: no comparison of float against float64 is meaningful there.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES, assert_estimated_loop_matches, within
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.closedloop import run
from ftcgen.sim.estimators import EstimatorReference, MeasuredController
from ftcgen.sim.reference import Gains, ReferenceLaw

RTOL = {"double": 1e-12, "float": 1e-4}
TICKS = 1500
WITH_SENSORS = [p for p in EXAMPLES if load_model(p).sensors is not None]
CUTOFF_HZ = 50.0  # exercises the low-pass (a < 1)
# L of the examples that ship difference, as a levant file would give it (bounds on |x_i''|).
LEVANT_L = {"sea": {"q_l": 1000.0, "q_m": 10000.0}}
COUNTS = {"q_l": 4096 / (2 * np.pi), "q_m": 8192 / (2 * np.pi)}  # sea's encoders: 1024 and 2048 lines, x4
LEVANT_SCALE = 0.1  # L below the file's: the differentiator leaves its boundary layer, yet contracts


def _estimator_sets(model: Model, estimator: str) -> list[str]:
    """Overrides selecting ``estimator``, with settings that exercise its every branch, and quantised encoders."""
    assert model.sensors is not None
    quantize = "{" + ", ".join(f"{s}: 7.67e-4" for s in model.sensors.measured) + "}"
    common = [f"simulation.quantize={quantize}", f"sensors.estimator={estimator}"]
    if estimator == "difference":
        return [*common, "sensors.lipschitz=null", f"sensors.cutoff_hz={CUTOFF_HZ}"]
    base = dict(model.sensors.tuning) if model.sensors.estimator.value == "levant" else LEVANT_L[model.name]
    L = {s: LEVANT_SCALE * base[s] for s in model.sensors.tuning}
    return [*common, "sensors.cutoff_hz=null", "sensors.lipschitz={" + ", ".join(f"{s}: {v!r}" for s, v in L.items()) + "}"]


def _counts_sets(model: Model, estimator: str) -> list[str]:
    """As ``_estimator_sets``, with sea's two encoders as integer counts (the counts set the bench's quantisation)."""
    sets = [s for s in _estimator_sets(model, estimator) if not s.startswith("simulation.quantize=")]
    return [*sets, "sensors.counts_per_unit={" + ", ".join(f"{s}: {c!r}" for s, c in COUNTS.items()) + "}"]


def test_examples_include_sensors_and_a_nonlinear_estimate() -> None:
    """sea.yaml is encoder-only, and one example with n >= 3 estimates a state after a nonlinear phi_i."""
    assert EXAMPLES[0].name == "sea.yaml" and EXAMPLES[0] in WITH_SENSORS
    found = False
    for path in WITH_SENSORS:
        model = load_model(path)
        assert model.sensors is not None
        for i in model.sensors.differentiated(model.states):
            free = model.phis[i].free_symbols & set(model.state_symbols)
            nonlinear = any(not model.phis[i].diff(s).free_symbols.isdisjoint(model.state_symbols) for s in free)
            found |= model.n >= 3 and nonlinear
    assert found


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("estimator", ["difference", "levant"])
@pytest.mark.parametrize("path", WITH_SENSORS, ids=[p.stem for p in WITH_SENSORS])
def test_step_meas_matches_numpy_estimator(path: Path, estimator: str, scalar: str, build: Callable) -> None:
    sets = [*_estimator_sets(load_model(path), estimator), f"controller.scalar={scalar}"]
    model, module = build(path, sets)
    law = ReferenceLaw(model)
    ctrl = MeasuredController(module.new())
    trace = run(model, ctrl, law, ticks=TICKS)
    reference = assert_estimated_loop_matches(model, ctrl, law, trace, RTOL[scalar])
    xhat = np.array(ctrl.estimates)
    if estimator == "levant":
        assert 0 < reference.outside < TICKS * len(reference.sources)  # both branches of the update ran
    ok, worst = within(trace.xstar, trace.xstar_ref, RTOL[scalar])
    assert ok, f"_reference differs from the NumPy generators by {worst:.3g}"
    # Only the measured states reached the C, and the estimated ones are not the truth.
    unmeasured = [i for i in range(model.n) if i not in ctrl.index]
    assert np.max(np.abs(xhat[1:, unmeasured] - trace.x[1:, unmeasured])) > 0
    assert np.ptp(trace.u) > 0 and np.ptp(trace.y) > 0


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("estimator", ["difference", "levant"])
def test_step_counts_matches_numpy_estimator(estimator: str, scalar: str, build: Callable) -> None:
    """Integer encoders (sensors.counts_per_unit): the bench quantises to whole counts and feeds _step_counts."""
    path = WITH_SENSORS[0]
    model, module = build(path, [*_counts_sets(load_model(path), estimator), f"controller.scalar={scalar}"])
    assert model.sensors is not None and model.simulation.quantize == {s: 1.0 / c for s, c in COUNTS.items()}
    law = ReferenceLaw(model)
    ctrl = MeasuredController(module.new())
    trace = run(model, ctrl, law, ticks=TICKS)
    counts = np.array(ctrl.counts)
    assert counts.dtype.kind == "i" and np.ptp(counts[:, 0]) > 100  # whole counts, and the link moved
    # the bench's quantised y is whole counts (its quantisation is the count; float y rounds it by <= 1 ulp)
    assert np.max(np.abs(np.array(ctrl.samples) * np.array(model.sensors.counts()) - counts)) < 1e-3
    reference = assert_estimated_loop_matches(model, ctrl, law, trace, RTOL[scalar])
    if estimator == "levant":
        assert 0 < reference.outside < TICKS * len(reference.sources)
    assert np.ptp(trace.u) > 0


@pytest.mark.parametrize("counts", [False, True], ids=["real", "counts"])
@pytest.mark.parametrize("scalar", ["double", "float"])
def test_step_meas_ref_matches_numpy_estimator(scalar: str, counts: bool, build: Callable) -> None:
    path = WITH_SENSORS[0]
    sets = _counts_sets(load_model(path), "levant") if counts else _estimator_sets(load_model(path), "levant")
    model, module = build(path, [*sets, f"controller.scalar={scalar}"])
    law = ReferenceLaw(model)
    ctrl = MeasuredController(module.new())
    trace = run(model, ctrl, law, ticks=TICKS, use_step_ref=True)
    assert np.all(trace.rc == 0)
    xhat = np.array(ctrl.estimates)
    reference = EstimatorReference(model)
    xr, scale = map(np.array, zip(*(reference.observe(y) for y in ctrl.observed)))
    ok, worst = within(xhat, xr, RTOL[scalar], scale)
    assert ok, worst
    gains = Gains.of(model)
    u_ref, u_scale = np.array([law.control(x, law.generators(law.reference_jet(k, exact_time=True)), gains)
                               for k, x in enumerate(xhat)]).T
    ok, worst = within(trace.u, u_ref, RTOL[scalar], u_scale)
    assert ok, worst
