"""The bench itself: the RK4 plant against scipy, sensors, and the steady-error law of docs/mathematics.md."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import ROOT
from ftcgen.sim.closedloop import run
from ftcgen.sim.plant import Sensors, rk4_hold, true_rhs
from ftcgen.pipeline import load_model


def test_rk4_hold_matches_solve_ivp() -> None:
    """The flexible joint (nonlinear) under a held input, 10 substeps per 1 ms tick."""
    model = load_model(ROOT / "examples/flexible_joint.yaml")
    rhs = true_rhs(model)
    x0 = np.array([0.3, -0.2, 0.1, 0.5])
    inputs = np.sin(np.arange(200) * 0.05)
    x = x0.copy()
    states = [x]
    for u in inputs:
        x = rk4_hold(rhs, x, float(u), 1e-3, 10)
        states.append(x)
    exact = x0.copy()
    for k, u in enumerate(inputs):
        sol = solve_ivp(lambda t, s: rhs(s, float(u)), (0, 1e-3), exact, rtol=1e-12, atol=1e-14, method="DOP853")
        exact = sol.y[:, -1]
        # RK4 global error, O(h^4): about 1e-9 here, far below any effect on the loop
        assert np.max(np.abs(states[k + 1] - exact)) <= 1e-8 * (1 + np.max(np.abs(exact)))


def test_true_plant_applies_mismatch_and_disturbance() -> None:
    model = load_model(ROOT / "sea.yaml", ["simulation.parameters={k: 0.15}", "simulation.disturbance={dq_l: 7.0}"])
    nominal = load_model(ROOT / "sea.yaml", ["simulation.disturbance=null"])
    x = np.array([0.0, 0.0, 0.1, 0.0])
    d = true_rhs(model)(x, 0.0) - true_rhs(nominal)(x, 0.0)
    assert d[1] == pytest.approx(7.0 + (0.15 - 0.14) / 4e-6 * 0.1)
    assert d[3] == pytest.approx(-(0.15 - 0.14) * 0.1 / 2.2e-6)


def test_sensors_quantise_and_differentiate() -> None:
    model = load_model(ROOT / "sea.yaml", ["simulation.quantize={q_l: 0.01}",
                                           "simulation.estimate_velocity={dq_l: {of: q_l}}", "sensors=null"])
    sensors = Sensors(model)
    first = sensors.measure(np.array([0.123, 4.0, 0.0, 0.0]))
    assert first[0] == pytest.approx(0.12) and first[1] == 4.0  # k = 0: true velocity
    second = sensors.measure(np.array([0.138, 4.0, 0.0, 0.0]))
    assert second[0] == pytest.approx(0.14) and second[1] == pytest.approx((0.14 - 0.12) * 1000)


@pytest.mark.parametrize("tau, ell", [(0.0, 2.0), (-0.1, 3.0), (-0.2, 5.0)])
def test_constant_input_bias_gives_the_homogeneous_steady_error(tau: float, ell: float, build: Callable) -> None:
    """docs/mathematics.md, stability: e1 = sign(d) (|d| / (k1 ell^n))^(1 / (1 + n tau)) on a pure chain."""
    d = 0.5
    model, module = build(ROOT / "examples/double_integrator.yaml",
                          [f"controller.tau={tau}", f"controller.ell={ell}", f"simulation.input_bias={d}",
                           "simulation.duration=20"])
    trace = run(model, module.new())
    error = trace.y - trace.xstar[:, 0]
    steady = error[-len(error) // 10:].mean()
    n, k1 = model.n, model.controller.K[0]
    predicted = np.sign(d) * (abs(d) / (k1 * ell**n)) ** (1 / (1 + n * tau))
    assert steady == pytest.approx(predicted, rel=0.02)
