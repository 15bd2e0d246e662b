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
from ftcgen.sim.estimators import MeasuredController, firmware_controller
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
        estimated = hasattr(getattr(self.raw, "lib"), f"{getattr(self.raw, 'name')}_disturbance")
        self.d.append(getattr(self.raw, "disturbance")() if estimated else 0.0)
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


def _tail_error(model: Model, module: object) -> float:
    """max |y - y_r| over the last second of the file's run, with the firmware's own step (_step_meas on sea)."""
    trace = run(model, firmware_controller(model, getattr(module, "new")()), None)
    assert np.all(trace.rc == 0)
    e = trace.y - trace.xstar[:, 0]
    return float(np.max(np.abs(e[-model.controller.rate_hz:])))


@pytest.fixture(scope="module")
def baselines(build: Callable) -> dict[str, float]:
    """The runs without an estimate: sea.yaml as it is, and loaded with the mismatched plant."""
    plain = _tail_error(*build(SEA))
    loaded = _tail_error(*build(SEA, [LOAD, MISMATCH]))
    assert loaded > 50 * plain  # the load really leaves an offset the law cannot remove
    return {"plain": plain, "loaded": loaded}


@pytest.mark.parametrize("option", OPTIONS)
def test_load_is_rejected_on_the_encoder_loop(option: str, baselines: dict[str, float], build: Callable) -> None:
    """0.2 N m on the motor shaft: tail max |e| at most 1/50 of the loaded run without the option, and (the
    matched plant for the observer, see docs/disturbance.md) at most 1.5 times the unloaded run's."""
    mismatched = _tail_error(*build(SEA, [LOAD, MISMATCH, f"controller.disturbance={option}"]))
    assert mismatched <= baselines["loaded"] / 50
    matched = _tail_error(*build(SEA, [LOAD, f"controller.disturbance={option}"]))
    assert matched <= 1.5 * baselines["plain"]
    if option == "integral":
        assert mismatched <= 1.5 * baselines["plain"]


STEP = 400.0  # rad: the loaded loop saturates u for about a second on its way there
STEP_SETS = [f"reference={STEP}", "simulation.duration=2.0"]


def _step_run(build: Callable, sets: list[str]) -> tuple[Trace, Recording, Model]:
    model, module = build(SEA, [*STEP_SETS, *sets])
    raw = module.new()
    rec = Recording(firmware_controller(model, raw), raw)
    trace = run(model, rec, None)
    assert np.all(trace.rc == 0)
    return trace, rec, model


@pytest.mark.parametrize("option", OPTIONS)
def test_saturated_step_does_not_wind_up(option: str, build: Callable) -> None:
    """A step that saturates u for about 1 s under the load: the overshoot stays within 10 % of the unloaded
    run's without an estimate (plus 0.1 % of the step: that run's is ~1e-8 %), the estimate is held while u
    sits at the limit, and u leaves the limit as the unloaded run's does."""
    plain, _, _ = _step_run(build, [])
    loaded, rec, model = _step_run(build, [LOAD, f"controller.disturbance={option}"])
    saturated = np.abs(loaded.u) >= 1.0
    assert 0.9 * model.controller.rate_hz <= np.count_nonzero(saturated) <= 1.2 * model.controller.rate_hz

    def overshoot_pct(trace: Trace) -> float:
        return float(100.0 * max(np.max(trace.y) - STEP, 0.0) / STEP)

    assert overshoot_pct(loaded) <= 1.1 * overshoot_pct(plain) + 0.1
    held = (np.array(rec.status) & _hold_bit(model)) != 0
    assert np.count_nonzero(held & saturated) >= 0.9 * np.count_nonzero(saturated)
    assert not np.any(held & ~saturated)  # only anti-windup holds it here: every update is finite
    leave = int(np.max(np.nonzero(saturated)[0]))
    first = int(np.min(np.nonzero(saturated)[0]))
    d = np.array(rec.d)
    assert np.all(d[first:leave] == d[first])  # no wind-up: the load's estimate would push u further up
    assert np.max(np.abs(d)) <= 3 * LOAD_NM / 2.2e-6  # bounded after the hand-over too
    assert abs(d[-1] * 2.2e-6 + LOAD_NM) <= 0.1 * LOAD_NM  # and it found the load
    plain_leave = int(np.max(np.nonzero(np.abs(plain.u) >= 1.0)[0]))
    jump, plain_jump = abs(loaded.u[leave + 1] - loaded.u[leave]), abs(plain.u[plain_leave + 1] - plain.u[plain_leave])
    assert jump <= 1.5 * plain_jump


@pytest.mark.parametrize("option", OPTIONS)
def test_step_ref_matches_reference(option: str, build: Callable) -> None:
    """_step_ref (r passed in) moves the estimate as _step does."""
    model, module = build(SEA, ["sensors=null", LOAD, MISMATCH, SATURATE, f"controller.disturbance={option}"])
    law = ReferenceLaw(model)
    raw = module.new()
    rec = Recording(raw, raw)
    trace = run(model, rec, law, ticks=800, use_step_ref=True)
    assert np.all(trace.rc == 0)
    _compare(model, law, trace.measured, trace, rec, RTOL["double"])


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
@pytest.mark.parametrize("option", OPTIONS)
def test_non_finite_input_leaves_the_estimate(option: str, bad: float, build: Callable) -> None:
    """A step that returns EINPUT (u_safe) does not move d_hat, and the next finite step carries on from it."""
    model, module = build(SEA, ["sensors=null", LOAD, f"controller.disturbance={option}"])
    ctrl = module.new()
    run(model, ctrl, None, ticks=200)
    before = ctrl.disturbance()
    assert before != 0.0
    rc, u = ctrl.step(np.array([bad, 0.0, 0.0, 0.0]))
    assert rc == 2 and u == 0.0
    assert ctrl.disturbance() == before
    assert ctrl.status() & _hold_bit(model) == 0
    rc, _ = ctrl.step(np.zeros(model.n))
    assert rc == 0 and ctrl.disturbance() != before


@pytest.mark.parametrize("option", ["integral", "observer"])
@pytest.mark.parametrize("drive", ["controller.u_rate_limit=20", "controller.following_error={limit: 0.05, time: 0.02}"])
def test_the_estimate_is_refused_with_a_drive_feature(option: str, drive: str) -> None:
    """The estimate moves with the law's saturated u; a slew limit or a trip changes the u applied after it,
    so the combination is refused at the edge (one line naming controller.disturbance) until it is mirrored."""
    from ftcgen.cli import main
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["check", str(SEA), "--set", f"controller.disturbance={option}", "--set", drive])
    lines = err.getvalue().strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "controller.disturbance" in lines[0], lines
    assert drive.split("=")[0] in lines[0]
