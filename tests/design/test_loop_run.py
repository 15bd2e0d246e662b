"""ftcgen.designs.loop: the sampled loop as the bench and the firmware run it (estimators, delay, input gain)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ftcgen.designs.linear import zoh_discretize, zoh_spectral_radius
from ftcgen.designs.loop import RunLoop, Velocity, min_stable_rate, run_loop
from ftcgen.pipeline import load_model

PAPER = ROOT / "examples" / "sea_paper.yaml"
VELOCITIES = "simulation.estimate_velocity={dq_l: {of: q_l}, dq_m: {of: q_m}}"


@pytest.mark.parametrize(("sets", "radius"), [
    ([], 3.03),  # the ideal sampled loop: exact states, u at once, nominal actuator
    ([VELOCITIES], 1.31),  # the bench's backward-difference velocities
    (["simulation.delay_ticks=1"], 1.91),  # one tick of measurement delay
])
def test_the_papers_loop_as_run(sets: list[str], radius: float) -> None:
    loop = run_loop(load_model(PAPER, sets))
    assert loop.radius(1000) == pytest.approx(radius, abs=0.005)


def test_the_ideal_loop_is_the_zoh_loop() -> None:
    """Without estimators, delay or gain the augmented loop is Phi - Gamma Kx itself."""
    loop = run_loop(load_model(ROOT / "examples" / "flexible_joint.yaml"))
    assert loop.ideal and loop.matrix(1000).shape == (4, 4)
    assert loop.radius(1000) == pytest.approx(zoh_spectral_radius(loop.A, loop.B, loop.Kx, 1000), rel=1e-12)


def _by_hand(loop: RunLoop, x0: np.ndarray, h: float, ticks: int) -> list[np.ndarray]:
    """The loop tick by tick as closedloop.run orders it, written out without the augmented matrix."""
    phi, gamma = zoh_discretize(loop.A, loop.B, h)
    x, prev, est = x0.copy(), [0.0] * len(loop.velocities), [0.0] * len(loop.velocities)
    line = [0.0] * loop.delay_ticks
    out = [x.copy()]
    for _ in range(ticks):
        xhat = x.copy()
        for j, v in enumerate(loop.velocities):
            est[j] += v.alpha(h) * ((x[v.source] - prev[j]) / h - est[j])
            prev[j] = x[v.source]
        for j, v in sorted(enumerate(loop.velocities), key=lambda item: item[1].target):
            if v.inverted:
                s = v.source
                xhat[v.target] = (est[j] - loop.A_est[s, :s + 1] @ xhat[:s + 1]) / loop.A_est[s, v.target]
            else:
                xhat[v.target] = est[j]
        u = -float(loop.Kx @ xhat)
        line.append(u)
        acting = loop.input_gain * line.pop(0)
        x = phi @ x + gamma[:, 0] * acting
        out.append(x.copy())
    return out


@settings(max_examples=25, deadline=None)
@given(delay=st.integers(0, 3), gain=st.floats(0.3, 2.0), cutoff=st.sampled_from([0.0, 20.0, 200.0]),
       inverted=st.booleans())
def test_matrix_is_the_tick_recursion(delay: int, gain: float, cutoff: float, inverted: bool) -> None:
    """The augmented matrix reproduces an explicit tick-by-tick recursion of the same loop."""
    A = np.array([[0.0, 1.0], [-4.0, -0.5]])
    B = np.array([[0.0], [2.0]])
    loop = RunLoop(A=A, B=B, A_est=A * 1.1, Kx=np.array([30.0, 4.0]),
                   velocities=(Velocity(1, 0, cutoff, inverted),), delay_ticks=delay, input_gain=gain)
    h = 1e-2
    x0 = np.array([0.3, -0.2])
    state = np.zeros(2 + 2 + delay)
    state[:2] = x0
    M = loop.matrix(1.0 / h)
    for k, expected in enumerate(_by_hand(loop, x0, h, 30)):
        assert np.allclose(state[:2], expected, rtol=1e-9, atol=1e-12), k
        state = M @ state


def test_lowest_stable_rate_of_the_loop_as_run() -> None:
    """Estimated velocities and a delay each need a faster loop than the ideal one."""
    ideal = min_stable_rate(run_loop(load_model(PAPER)))
    delayed = min_stable_rate(run_loop(load_model(PAPER, ["simulation.delay_ticks=1"])))
    assert 1000 < ideal < delayed < math.inf
    assert run_loop(load_model(PAPER)).radius(ideal * 1.01) < 1 <= run_loop(load_model(PAPER)).radius(ideal * 0.99)


LINEAR_SEA = ["controller.tau=0", "controller.u_limits=null", "simulation.disturbance=null", "reference=0",
              "simulation.x0=[1e-3, 0, 1e-3, 0]", "simulation.duration=0.5"]  # tau = 0: the law is linear


@pytest.mark.parametrize("sets", [
    ["controller.rate_hz=300"],  # the C's difference estimator, 50 Hz low-pass: stable, the ideal loop is not
    ["sensors=null", "simulation.delay_ticks=1", "controller.rate_hz=600"],  # unstable, the ideal loop is stable
    ["sensors=null", "simulation.estimate_velocity={dq_l: {of: q_l, cutoff_hz: 100}, dq_m: {of: q_m}}",
     "simulation.input_gain=1.3", "controller.rate_hz=500"],
    # Levant inside its boundary layer |w| <= h^2 1.1 L (a wide one: L = 1e6) is the plain backward difference
    ["sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz=1e6", "controller.rate_hz=300"],
], ids=["c-estimator", "delay", "bench-estimates-and-gain", "c-levant"])
def test_the_simulated_c_loop_moves_at_the_radius_of_the_loop_as_run(sets: list[str]) -> None:
    """The compiled C against the plant (tau = 0, no limits): its per-tick growth is the radius of the loop as run."""
    from ftcgen.sim.simulate import simulate_model

    model = load_model(ROOT / "sea.yaml", [*LINEAR_SEA, *sets])
    rate = model.controller.rate_hz
    loop = run_loop(model)
    trace = simulate_model(model)
    size = np.abs(trace.x).max(axis=1)
    k = len(size)
    early, late = size[k // 2:k // 2 + 20].max(), size[-20:].max()
    growth = (late / early) ** (1.0 / (k - 20 - k // 2))
    assert growth == pytest.approx(loop.radius(rate), rel=3e-3)
    ideal = zoh_spectral_radius(loop.A, loop.B, loop.Kx, rate)
    assert (ideal < 1) != (loop.radius(rate) < 1) or abs(ideal - growth) > 0.1
