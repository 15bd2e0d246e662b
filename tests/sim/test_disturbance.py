"""controller.disturbance (docs/disturbance.md): the C's estimate against the NumPy reference, tick by tick,
and the load rejection it was built for.

The equality tests run the compiled C in closed loop on a loaded, mismatched sea.yaml
(so d_hat moves far from 0) through a stretch where u saturates (so anti-windup acts),
full-state (_step) and encoder-only (_step_meas), and compare u and d_hat at every tick
with ``ReferenceLaw.disturbed_run`` on the x the C's step got and the C's x*.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES, within
from ftcgen.model import Model
from ftcgen.sim.closedloop import Trace, run
from ftcgen.sim.estimators import MeasuredController
from ftcgen.sim.reference import Gains, ReferenceLaw

SEA = EXAMPLES[0]
RTOL = {"double": 1e-12, "float": 1e-4}
LOAD_NM = 0.2  # N m on the motor shaft, against 5 mN m of friction
FRICTION = "-0.005*tanh(dq_m/0.1)/m_m"
LOAD = f"simulation.disturbance={{dq_m: \"{FRICTION} - {LOAD_NM}/m_m\"}}"
# the true plant: m_m, k, b_m 10 % high, m_l, b_l 10 % low
MISMATCH = "simulation.parameters={m_m: 2.42e-6, k: 0.154, b_m: 1.1e-3, m_l: 3.6e-6, b_l: 0.9e-3}"
OPTIONS = ["integral", "observer"]


class Recording:
    """A step controller that records d_hat after every step (``_disturbance``) and the status."""

    def __init__(self, ctrl: object, raw: object) -> None:
        self.ctrl, self.raw = ctrl, raw
        self.dtype = getattr(ctrl, "dtype")
        self.d: list[float] = []
        self.status: list[int] = []

    @property
    def tick(self) -> int:
        return int(getattr(self.ctrl, "tick"))

    def reference(self) -> np.ndarray:
        return np.asarray(getattr(self.ctrl, "reference")())

    def step(self, x: np.ndarray) -> tuple[int, float]:
        return self._after(getattr(self.ctrl, "step")(x))

    def step_ref(self, x: np.ndarray, r: np.ndarray) -> tuple[int, float]:
        return self._after(getattr(self.ctrl, "step_ref")(x, r))

    def _after(self, result: tuple[int, float]) -> tuple[int, float]:
        self.d.append(getattr(self.raw, "disturbance")())
        self.status.append(getattr(self.raw, "status")())
        return result


def _hold_bit(model: Model) -> int:
    return 1 << (model.n + 6)


def _compare(model: Model, law: ReferenceLaw, xs: np.ndarray, trace: Trace, rec: Recording, rtol: float) -> None:
    ok, worst = within(trace.xstar, trace.xstar_ref, rtol)
    assert ok, f"_reference differs from the NumPy generators by {worst:.3g}"
    u_ref, scale, d_ref = law.disturbed_run(xs, trace.xstar, Gains.of(model))
    ok, worst = within(trace.u, u_ref, rtol, scale)
    assert ok, f"u differs from the NumPy law with the estimate by {worst:.3g} (relative)"
    d_scale = np.maximum(np.abs(d_ref), np.max(np.abs(d_ref)) * 1e-3)
    ok, worst = within(np.array(rec.d), d_ref, 10 * rtol, d_scale)
    assert ok, f"d_hat differs from the NumPy estimate by {worst:.3g} (relative)"


SATURATE = "controller.u_limits=[-0.21, 0.21]"  # below the load plus the sine's own input: u saturates every cycle


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("option", OPTIONS)
def test_full_state_step_matches_reference(option: str, scalar: str, build: Callable) -> None:
    model, module = build(SEA, ["sensors=null", LOAD, MISMATCH, SATURATE, f"controller.disturbance={option}",
                                f"controller.scalar={scalar}"])
    law = ReferenceLaw(model)
    raw = module.new()
    rec = Recording(raw, raw)
    trace = run(model, rec, law, ticks=1500)
    assert np.all(trace.rc == 0)
    _compare(model, law, trace.measured, trace, rec, RTOL[scalar])
    # the runner's own mirror (on its x*) agrees too, and the estimate moved to the load
    ok, worst = within(trace.u, trace.u_ref, RTOL[scalar], trace.u_scale)
    assert ok, worst
    assert abs(rec.d[-1] * 2.2e-6 + LOAD_NM) < 0.05 * LOAD_NM
    held = np.array(rec.status) & _hold_bit(model)
    assert 0 < np.count_nonzero(held) < len(held)  # anti-windup acted, and not always


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("option", OPTIONS)
def test_encoder_only_step_meas_matches_reference(option: str, scalar: str, build: Callable) -> None:
    model, module = build(SEA, [LOAD, MISMATCH, SATURATE, f"controller.disturbance={option}",
                                f"controller.scalar={scalar}"])
    law = ReferenceLaw(model)
    raw = module.new()
    measured = MeasuredController(raw)
    rec = Recording(measured, raw)
    trace = run(model, rec, law, ticks=1500)
    assert np.all(trace.rc == 0)
    _compare(model, law, np.array(measured.estimates), trace, rec, RTOL[scalar])
    assert np.count_nonzero(np.array(rec.status) & _hold_bit(model)) > 0


@pytest.mark.parametrize("option", OPTIONS)
def test_reset_restarts_the_estimate(option: str, build: Callable) -> None:
    model, module = build(SEA, ["sensors=null", LOAD, f"controller.disturbance={option}"])
    ctrl = module.new()
    trace = run(model, ctrl, ReferenceLaw(model), ticks=300)
    assert ctrl.disturbance() != 0.0 and np.all(trace.rc == 0)
    ctrl.reset_disturbance()
    assert ctrl.disturbance() == 0.0
    ctrl.init()
    assert ctrl.disturbance() == 0.0
