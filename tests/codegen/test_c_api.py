"""The C API (docs/c-api.md) on the compiled sea.yaml controller, double and float.

tests/codegen/test_c_safety.py has the amended guarantees (never silently dead,
u_safe, _status bits); test_acceptance.py the acceptance rule against Python.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, within
from ftcgen.sim.reference import Gains, ReferenceLaw

OK, EPARAM, EINPUT = 0, 1, 2
SCALARS = ["double", "float"]
GOOD = dict(K=[1.0, 4.0, 6.0, 4.0], tau=-0.1, ell=200.0, u_min=-1.0, u_max=1.0)


@pytest.fixture(params=SCALARS)
def sea(request: pytest.FixtureRequest, build: Callable):
    return build(EXAMPLES[0], [f"controller.scalar={request.param}"])


def test_init_uses_yaml_defaults_and_tick_zero(sea) -> None:
    model, module = sea
    ctrl = module.new()
    assert ctrl.init_rc == OK and ctrl.tick == 0
    d = ctrl.default_params()
    assert d["K"] == pytest.approx(model.controller.K)
    assert (d["tau"], d["ell"], d["u_min"], d["u_max"], d["u_safe"]) == pytest.approx((-0.1, 200.0, -1.0, 1.0, 0.0))
    act = ctrl.c.act  # the set in use
    assert list(act.k) == pytest.approx(model.controller.K)
    assert (act.u_min, act.u_max, act.u_safe) == (-1.0, 1.0, 0.0)
    assert ctrl.status() == 0


def test_set_params_accepts_and_applies(sea) -> None:
    model, module = sea
    ctrl = module.new()
    x = [0.01, 0.0, 0.0, 0.0]
    _, u_before = ctrl.step(x)
    ctrl.set_tick(0)
    assert ctrl.set_params(**{**GOOD, "tau": 0.0, "ell": 150.0}) == OK
    rc, u_after = ctrl.step(x)
    assert rc == OK and u_after != u_before
    law = ReferenceLaw(model)
    xs = law.generators(law.reference_jet(0, exact_time=True))
    u_ref, scale = law.control(np.array(x, dtype=module.dtype), xs, Gains((1.0, 4.0, 6.0, 4.0), 0.0, 150.0, -1.0, 1.0))
    ok, worst = within(np.array([u_after]), np.array([u_ref]), 1e-12 if module.unit.real == "double" else 1e-4, np.array([scale]))
    assert ok, worst


@pytest.mark.parametrize(
    "change",
    [
        {"tau": -0.25}, {"tau": -0.3}, {"tau": 0.01}, {"tau": math.nan}, {"tau": math.inf},
        {"ell": 0.99}, {"ell": math.nan}, {"ell": math.inf}, {"ell": 1e200},
        {"K": [1.0, 4.0, 6.0, -1.0]}, {"K": [1.0, 1.0, 1.0, 1.0]}, {"K": [math.nan, 4.0, 6.0, 4.0]},
        {"K": [1.0, 4.0, math.inf, 4.0]}, {"K": [0.0, 4.0, 6.0, 4.0]},
        {"u_min": 1.0, "u_max": -1.0}, {"u_min": math.nan}, {"u_max": math.nan},
        {"u_safe": math.nan}, {"u_safe": math.inf}, {"u_safe": -math.inf},
    ],
    ids=lambda d: ",".join(f"{k}={v}" for k, v in d.items()),
)
def test_set_params_rejects_and_changes_nothing(sea, change: dict) -> None:
    _, module = sea
    ctrl = module.new()
    before = bytes(module.ffi.buffer(ctrl.c))
    assert ctrl.set_params(**{**GOOD, **change}) == EPARAM
    assert bytes(module.ffi.buffer(ctrl.c)) == before


def test_infinite_limits_mean_no_saturation(sea) -> None:
    _, module = sea
    ctrl = module.new()
    assert ctrl.set_params(**{**GOOD, "u_min": -math.inf, "u_max": math.inf}) == OK
    rc, u = ctrl.step([1000.0, 0.0, 0.0, 0.0])  # a large error: far beyond +-1
    assert rc == OK and abs(u) > 1.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_einput_on_non_finite_state(sea, bad: float) -> None:
    _, module = sea
    ctrl = module.new()
    assert ctrl.set_params(**{**GOOD, "u_min": 0.25, "u_max": 1.0}) == OK
    for i in range(4):
        x = [0.0] * 4
        x[i] = bad
        tick = ctrl.tick
        rc, u = ctrl.step(x)
        assert rc == EINPUT and u == 0.25  # 0 clamped into [u_min, u_max]
        assert ctrl.tick == tick + 1
        rc, u = ctrl.step_ref(x, [0.0] * 5)
        assert rc == EINPUT and u == 0.25
    rc, u = ctrl.step_ref([0.0] * 4, [0.0, bad, 0.0, 0.0, 0.0])
    assert rc == EINPUT and u == 0.25


def test_saturation(sea) -> None:
    _, module = sea
    ctrl = module.new()
    rc, u = ctrl.step([-1000.0, 0.0, 0.0, 0.0])
    assert rc == OK and u == 1.0
    rc, u = ctrl.step([1000.0, 0.0, 0.0, 0.0])
    assert rc == OK and u == -1.0


def test_tick_advances_and_set_tick(sea) -> None:
    _, module = sea
    ctrl = module.new()
    for k in range(3):
        assert ctrl.tick == k
        ctrl.step([0.0] * 4)
    ctrl.step_ref([0.0] * 4, [0.0] * 5)
    assert ctrl.tick == 4
    ctrl.set_tick(2**64 - 1)
    ctrl.step([0.0] * 4)
    assert ctrl.tick == 0  # wraps like the uint64_t it is


THIRTY_DAYS = 30 * 24 * 3600 * 1000
RECURRENCE_BOUND = {"double": 1e-12, "float": 2e-5}
CHAIN6 = ROOT / "tests" / "models" / "chain6.yaml"


@pytest.mark.parametrize("start", [2**32 - 3, THIRTY_DAYS, THIRTY_DAYS + 2**32 + 17, 10 * THIRTY_DAYS])
def test_reference_stays_exact_over_long_runs(sea, start: int) -> None:
    """docs/mathematics.md, the time base: 30 days at 1 kHz in float, no jump at tick 2^32."""
    model, module = sea
    ctrl = module.new()
    law = ReferenceLaw(model)
    rtol = 1e-12 if module.unit.real == "double" else 1e-5
    got, want = [], []
    for k in range(start, start + 6):
        ctrl.set_tick(k)
        got.append(ctrl.reference())
        want.append(law.generators(law.reference_jet(k, exact_time=True)))
    ok, worst = within(np.array(got), np.array(want), rtol)
    assert ok, f"reference at tick {start} off by {worst:.3g}"


def test_plain_float_time_would_fail() -> None:
    """The reason for the integer phase: (float)tick * dt loses the millisecond."""
    t = np.float32(THIRTY_DAYS) * np.float32(1e-3)
    t_next = np.float32(THIRTY_DAYS + 1) * np.float32(1e-3)
    assert t == t_next


@pytest.mark.parametrize("limits", [(math.inf, math.inf), (-math.inf, -math.inf), (math.inf, 1.0)])
def test_set_params_rejects_limits_that_leave_no_finite_u(sea, limits: tuple[float, float]) -> None:
    _, module = sea
    ctrl = module.new()
    assert ctrl.set_params(**{**GOOD, "u_min": limits[0], "u_max": limits[1]}) == EPARAM


def test_c_hurwitz_test_agrees_with_python(build: Callable) -> None:
    """The C Routh reduction in _set_params accepts exactly the Hurwitz K (chain coordinates)."""
    from ftcgen.symbolic.poly import is_hurwitz

    _, module = build(EXAMPLES[0])
    ctrl = module.new()
    rng = np.random.default_rng(11)
    accepted = 0
    for _ in range(3000):
        K = list(np.round(rng.uniform(-1, 8, 4), 3))
        rc = ctrl.set_params(**{**GOOD, "K": K})
        assert (rc == OK) == is_hurwitz(K), K
        accepted += rc == OK
    assert 300 < accepted < 2700  # both branches exercised


@pytest.mark.parametrize("start", [0, 2**32 - 70, THIRTY_DAYS, THIRTY_DAYS + 2**32 + 17])
@pytest.mark.parametrize("scalar", SCALARS)
@pytest.mark.parametrize("path", [EXAMPLES[0], CHAIN6], ids=["sea", "chain6-two-phases"])
def test_rotation_recurrence_error_bound(path: Path, scalar: str, start: int, build: Callable) -> None:
    """controller.trig: recurrence: no sin/cos per tick, error bounded for any uptime.

    The exact integer phase picks a row of the sin/cos table (reanchor_ticks = 64 rows),
    Taylor polynomials of the remainder and one angle addition give the pair: a few
    roundings that never accumulate, so the bound holds at 30 days as at tick 0.
    """
    _assert_recurrence_bound(path, scalar, start, build, 64)


@pytest.mark.parametrize("rows", [1, 2, 4096])
@pytest.mark.parametrize("scalar", SCALARS)
def test_recurrence_bound_holds_for_every_table_size(scalar: str, rows: int, build: Callable) -> None:
    """The Taylor lengths follow the table: one row (|x| <= pi) to the largest table allowed."""
    _assert_recurrence_bound(EXAMPLES[0], scalar, THIRTY_DAYS + 3, build, rows)


def _assert_recurrence_bound(path: Path, scalar: str, start: int, build: Callable, rows: int) -> None:
    model, module = build(path, [f"controller.scalar={scalar}", "controller.trig=recurrence",
                                 f"controller.reanchor_ticks={rows}"])
    law = ReferenceLaw(model)
    ctrl = module.new()
    ctrl.set_tick(start)
    got, want = [], []
    for k in range(start, start + 3 * 64 + 5):
        got.append(ctrl.reference())
        want.append(law.generators(law.reference_jet(k, exact_time=True)))
        ctrl.step([0.0] * model.n)
    bound = RECURRENCE_BOUND[scalar]
    ok, worst = within(np.array(got), np.array(want), bound)
    assert ok, f"recurrence error {worst:.3g} above {bound:g} at tick {start}"



