"""The estimator's C API (docs/mathematics.md, the estimator): _step_meas, _step_meas_ref, _estimate, _reset_estimator.

On compiled controllers with ``sensors:`` (sea's two encoders, both estimators; the
pendulum's current estimated through a nonlinear phi), in double and float, with
libm and the fast power, exact and recurrence trig.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT, within
from ftcgen.sim.estimators import EstimatorReference

OK, EPARAM, EINPUT = 0, 1, 2
SEA, PENDULUM = ROOT / "sea.yaml", ROOT / "examples" / "pendulum_drive.yaml"
DIFFERENCE = ["sensors.cutoff_hz={q_l: 50, q_m: 0}"]  # sea.yaml ships difference at 50 Hz on both
LEVANT = ["sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}"]
VARIANTS = {
    "sea_levant": (SEA, LEVANT),
    "sea_levant_float": (SEA, [*LEVANT, "controller.scalar=float"]),
    "sea_difference": (SEA, DIFFERENCE),
    "sea_difference_float": (SEA, ["controller.scalar=float"]),
    "sea_difference_float_fast_recurrence": (SEA, [*DIFFERENCE, "controller.scalar=float", "controller.spow=fast",
                                                   "controller.trig=recurrence"]),
    "sea_levant_fast": (SEA, [*LEVANT, "controller.spow=fast"]),
    "pendulum_levant": (PENDULUM, ["sensors.lipschitz=200"]),
    "pendulum_difference_float": (PENDULUM, ["sensors.estimator=difference", "sensors.lipschitz=null",
                                             "controller.scalar=float"]),
}


@pytest.fixture(params=list(VARIANTS), ids=list(VARIANTS))
def unit(request: pytest.FixtureRequest, build: Callable):
    path, sets = VARIANTS[request.param]
    return build(path, sets)


def _samples(model, ticks: int, seed: int = 1) -> np.ndarray:
    """y: the measured states moving smoothly with random kicks (both Levant branches, filter transients)."""
    rng = np.random.default_rng(seed)
    assert model.sensors is not None
    t = np.arange(ticks)[:, None] / model.controller.rate_hz
    m = len(model.sensors.measured)
    y = 0.3 * np.sin(5.0 * t + np.arange(m)) + 0.02 * rng.standard_normal((ticks, m)).cumsum(axis=0) / 10
    y[ticks // 2] += 0.05  # a step of the encoder
    return y


def _dtype(module) -> type:
    return np.float32 if module.unit.real == "float" else np.float64


def test_step_meas_is_step_on_the_estimate(unit) -> None:
    """Two instances in lockstep: _step with the estimate gives bit for bit what _step_meas gave."""
    model, module = unit
    meas, full = module.new(), module.new()
    for y in _samples(model, 300).astype(_dtype(module)):
        rc, u = meas.step_meas(y)
        xhat = meas.estimate()
        rc_full, u_full = full.step(xhat)
        assert (rc, u, meas.status()) == (rc_full, u_full, full.status())
        assert np.array_equal(xhat[list(meas.measured)], y.astype(np.float64))  # measured states as given


def test_step_meas_ref_is_step_ref_on_the_estimate(unit) -> None:
    model, module = unit
    meas, full = module.new(), module.new()
    rng = np.random.default_rng(3)
    for y in _samples(model, 200).astype(_dtype(module)):
        r = rng.normal(0.0, 1.0, model.n + 1) * 0.1
        rc, u = meas.step_meas_ref(y, r)
        rc_full, u_full = full.step_ref(meas.estimate(), r)
        assert (rc, u, meas.status()) == (rc_full, u_full, full.status())


def test_estimate_matches_numpy_on_kicked_samples(unit) -> None:
    """The C estimator alone against EstimatorReference, on samples no closed loop would produce."""
    model, module = unit
    ctrl = module.new()
    reference = EstimatorReference(model)
    got, want, scale = [], [], []
    for y in _samples(model, 400, seed=7).astype(_dtype(module)):
        ctrl.step_meas(y)
        got.append(ctrl.estimate())
        xr, sc = reference.observe(y)
        want.append(xr)
        scale.append(sc)
    rtol = 1e-4 if module.unit.real == "float" else 1e-12
    ok, worst = within(np.array(got), np.array(want), rtol, np.array(scale))
    assert ok, worst
    if reference.levant:
        assert reference.outside > 0  # the square-root branch ran


def test_estimate_is_zero_after_init_and_first_sample_has_zero_derivative(unit) -> None:
    model, module = unit
    ctrl = module.new()
    assert np.array_equal(ctrl.estimate(), np.zeros(model.n))
    y = _samples(model, 1)[0]
    ctrl.step_meas(y)
    reference = EstimatorReference(model)
    xr, _ = reference.observe(y)  # k = 0: D = 0, so xhat_{i+1} = -phi_i / g_i
    ok, worst = within(ctrl.estimate(), xr, 1e-6)
    assert ok, worst


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_y_gives_einput_and_leaves_the_estimator(unit, bad: float) -> None:
    model, module = unit
    hit, clean = module.new(), module.new()
    assert model.sensors is not None
    ys = _samples(model, 60).astype(_dtype(module))
    safe = 0.25
    for c in (hit, clean):
        assert c.call("set_params", c.c, c.params(u_safe=safe)) == OK  # inside both models' limits
    for k, y in enumerate(ys):
        if k == 30:
            for j in range(len(y)):
                before, tick = hit.estimate(), hit.tick
                y_bad = y.copy()
                y_bad[j] = bad
                rc, u = hit.step_meas(y_bad)
                assert rc == EINPUT and u == safe
                assert hit.status() == 1 << hit.measured[j]  # the bit of the state y[j] measures
                assert hit.tick == tick + 1
                assert np.array_equal(hit.estimate(), before)
                rc, u = hit.step_meas_ref(y_bad, np.zeros(model.n + 1))
                assert rc == EINPUT and u == safe and np.array_equal(hit.estimate(), before)
        hit.step_meas(y)
        clean.step_meas(y)
        # The rejected samples left no trace: the same estimates as the instance that never saw them.
        assert np.array_equal(hit.estimate(), clean.estimate())


def test_non_finite_r_with_finite_y_still_advances_the_estimator(unit) -> None:
    model, module = unit
    hit, clean = module.new(), module.new()
    for k, y in enumerate(_samples(model, 40).astype(_dtype(module))):
        r = np.zeros(model.n + 1)
        if k == 20:
            r[1] = math.nan
        rc, _ = hit.step_meas_ref(y, r)
        assert rc == (EINPUT if k == 20 else OK)
        if k == 20:
            assert hit.status() & (1 << model.n)  # _S_R
        clean.step_meas_ref(y, np.zeros(model.n + 1))
        assert np.array_equal(hit.estimate(), clean.estimate())


def test_overflow_from_finite_y_is_refused_and_leaves_the_estimator(unit) -> None:
    model, module = unit
    ctrl = module.new()
    big = float(np.finfo(_dtype(module)).max) / 2
    m = len(ctrl.measured)
    ctrl.step_meas(np.full(m, big))
    before = ctrl.estimate()
    rc, u = ctrl.step_meas(np.full(m, -big))  # (y_k - y_{k-1}) / h overflows
    assert rc == EINPUT and u == 0.0  # the default safe value
    assert ctrl.status() & (1 << (model.n + 1))  # _S_OVERFLOW
    assert np.array_equal(ctrl.estimate(), before)
    rc, _ = ctrl.step_meas(np.full(m, big))  # the estimator still holds the sample before
    assert np.array_equal(ctrl.estimate()[list(ctrl.measured)], np.full(m, big))


def test_reset_estimator_makes_the_next_sample_k0(unit) -> None:
    model, module = unit
    ctrl, fresh = module.new(), module.new()
    ys = _samples(model, 50).astype(_dtype(module))
    for y in ys[:30]:
        ctrl.step_meas(y)
    last = ctrl.estimate()
    ctrl.reset_estimator()
    assert np.array_equal(ctrl.estimate(), last)  # _estimate still reports the last step's xhat
    for y in ys[30:]:
        ctrl.step_meas(y)
        fresh.step_meas(y)
        assert np.array_equal(ctrl.estimate(), fresh.estimate())


def test_uninitialised_instance_returns_eparam_and_changes_nothing(unit) -> None:
    model, module = unit
    ffi, lib = module.ffi, module.lib
    name = module.unit.name
    c = ffi.new(f"{name}_ctrl *")  # zero-filled: never saw _init
    before = bytes(ffi.buffer(c))
    m = len(module.unit.measured)
    y = ffi.new(f"{name}_real[{m}]", [0.1] * m)
    r = ffi.new(f"{name}_real[{model.n + 1}]")
    u = ffi.new(f"{name}_real *", 7.0)
    assert getattr(lib, f"{name}_step_meas")(c, y, u) == EPARAM and u[0] == 0.0
    u[0] = 7.0
    assert getattr(lib, f"{name}_step_meas_ref")(c, y, r, u) == EPARAM and u[0] == 0.0
    assert bytes(ffi.buffer(c)) == before


@pytest.mark.parametrize("estimator", ["difference", "levant"])
def test_all_states_measured_is_step_on_y(estimator: str, build: Callable) -> None:
    """Nothing to estimate (m = n): _step_meas is _step on y itself, and no tuning key is needed."""
    model, module = build(SEA, ["sensors.measured=[q_l, dq_l, q_m, dq_m]", f"sensors.estimator={estimator}",
                                "sensors.cutoff_hz=null", "sensors.lipschitz=null"])
    assert model.sensors is not None and model.sensors.differentiated(model.states) == ()
    meas, full = module.new(), module.new()
    rng = np.random.default_rng(5)
    for _ in range(50):
        y = rng.normal(0.0, 0.1, model.n)
        assert meas.step_meas(y) == full.step(y)
        assert np.array_equal(meas.estimate(), y)
