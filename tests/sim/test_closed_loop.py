"""Closed loop, tick by tick: the compiled C against the independent NumPy reference.

The plant is the NumPy RK4 plant under zero-order hold; at every tick _reference from
the C must match the NumPy generators, and u the NumPy law evaluated on the same state
(``conftest.assert_matches_reference``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, assert_matches_reference, within
from ftcgen.sim.closedloop import run
from ftcgen.sim.reference import ReferenceLaw

RTOL = {"double": 1e-12, "float": 1e-4}
TICKS = 1500  # 1.5 s at 1 kHz: transient plus a steady stretch for every example


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_step_matches_reference(path: Path, scalar: str, build: Callable) -> None:
    model, module = build(path, [f"controller.scalar={scalar}"])
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=TICKS)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])
    # The loop really ran: u moved and the plant followed the input.
    assert np.ptp(trace.u) > 0 and np.ptp(trace.y) > 0


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_step_ref_matches_reference(scalar: str, build: Callable) -> None:
    path = EXAMPLES[0]
    model, module = build(path, [f"controller.scalar={scalar}"])
    trace = run(model, module.new(), ReferenceLaw(model), ticks=TICKS, use_step_ref=True)
    assert np.all(trace.rc == 0)
    ok, worst = within(trace.u, trace.u_ref, RTOL[scalar], trace.u_scale)
    assert ok, worst


def test_sea_tracks_the_sine(build: Callable) -> None:
    """sea.yaml is a design that works at 1 kHz: small error after the transient."""
    model, module = build(EXAMPLES[0])
    trace = run(model, module.new(), ReferenceLaw(model))
    error = trace.y - trace.xstar[:, 0]
    assert np.max(np.abs(error[-1000:])) < 5e-3
    assert np.max(np.abs(trace.u)) <= 1.0


def test_external_reference(build: Callable, tmp_path: Path) -> None:
    """reference: external: _step uses the r last passed to _step_ref."""
    text = EXAMPLES[0].read_text().replace("reference: 0.5*sin(5*t)", "reference: external")
    src = tmp_path / "ext.yaml"
    src.write_text(text)
    model, module = build(src)
    ctrl = module.new()
    np.testing.assert_array_equal(ctrl.reference(), np.zeros(model.n + 1))
    sine_model, _ = build(EXAMPLES[0])
    law = ReferenceLaw(sine_model)
    x = np.array([0.01, -0.02, 0.03, 0.1])
    r = law.reference_jet(123, exact_time=True)
    rc, u_ref = ctrl.step_ref(x, r)
    rc2, u = ctrl.step(x)  # same r, same x: same u
    assert rc == rc2 == 0 and u == u_ref
    xs = law.generators(r)
    ok, worst = within(ctrl.reference(), xs, 1e-12)
    assert ok, worst


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_six_state_nonlinear_chain(scalar: str, build: Callable) -> None:
    """n >= 6 with nonlinear phi_i: generated, compiled and run in closed loop."""
    path = ROOT / "tests" / "models" / "chain6.yaml"
    model, module = build(path, [f"controller.scalar={scalar}"])
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=800)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("option", ["integral", "observer"])
def test_disturbance_estimate_on_a_nonlinear_chain(option: str, scalar: str, build: Callable) -> None:
    """controller.disturbance on n = 6 with a nonlinear phi_n (the observer prints it): the C against the NumPy
    law with its estimate, under an input disturbance the true plant adds (docs/disturbance.md)."""
    path = ROOT / "tests" / "models" / "chain6.yaml"
    model, module = build(path, [f"controller.scalar={scalar}", f"controller.disturbance={option}",
                                 "simulation.disturbance={x6: -0.5}"])
    law = ReferenceLaw(model)
    ctrl = module.new()
    trace = run(model, ctrl, law, ticks=800)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])
    assert ctrl.disturbance() < -0.05  # it moved toward the -0.5 the plant adds


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path", [EXAMPLES[0], ROOT / "tests" / "models" / "chain6.yaml"], ids=["sea", "chain6"])
@pytest.mark.parametrize("options", [["controller.spow=fast"], ["controller.trig=recurrence"],
                                     ["controller.spow=fast", "controller.trig=recurrence"],
                                     ["controller.spow=fast16", "controller.trig=recurrence"]],
                         ids=["fast", "recurrence", "fast+recurrence", "fast16+recurrence"])
def test_lean_options_stay_within_tolerance(path: Path, scalar: str, options: list[str], build: Callable) -> None:
    """spow: fast (fast16) and trig: recurrence keep the closed loop within the core bench tolerance."""
    model, module = build(path, [f"controller.scalar={scalar}", *options])
    fast = any(o.startswith("controller.spow=fast") for o in options)
    assert any("fast_spow_prepared" in line for line in module.unit.power.law_body) == fast
    # recurrence: sin/cos from the table of the phase's top bits, no libm sin/cos per tick
    assert ("_sine_table[" in "\n".join((*module.unit.reference_function, *module.unit.xstar_body))) == ("controller.trig=recurrence" in options)
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=TICKS)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])
