"""_step tests x only when the law's result is not finite (templates/controller.c.jinja, _step_finish).

The promise of docs/c-api.md is unchanged by that: a non-finite x[i] gives EINPUT, u_safe
clamped into the limits, and exactly the bits of the non-finite entries in _status, for
every accepted parameter set, tick and mix of NaN, +inf and -inf (+inf and -inf in two
terms cancel to NaN, which must still be reported as x, not as an overflow); and a result
that overflows from finite x still reports the overflow, never an x bit.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import EXAMPLES

OK, EPARAM, EINPUT = 0, 1, 2
N = 4
BAD = (math.nan, math.inf, -math.inf)
S_OVERFLOW = 1 << (N + 1)


@pytest.fixture(scope="module", params=[("double", "libm"), ("float", "libm"), ("double", "fast"), ("float", "fast")],
                ids=lambda p: "-".join(p))
def sea(request: pytest.FixtureRequest, build: Callable):
    scalar, spow = request.param
    return build(EXAMPLES[0], [f"controller.scalar={scalar}", f"controller.spow={spow}"])


def _clamp(v: float, lo: float, hi: float, dtype: type) -> float:
    return float(dtype(min(max(v, lo), hi)))


@st.composite
def parameter_sets(draw: st.DrawFn) -> dict:
    """K with real poles in [-3, -0.2] (Hurwitz), tau in [-0.2, 0], ell in [1, 500], limits finite or not."""
    poles = draw(st.lists(st.floats(0.2, 3.0), min_size=N, max_size=N))
    K = list(np.poly(-np.array(poles))[::-1][:N])
    lo = draw(st.sampled_from([-1.0, -5.0, -math.inf]))
    hi = draw(st.sampled_from([1.0, 2.0, math.inf]))
    return dict(K=K, tau=draw(st.floats(-0.2, 0.0)), ell=draw(st.floats(1.0, 500.0)), u_min=lo, u_max=hi,
                u_safe=draw(st.floats(-3.0, 3.0)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(params=parameter_sets(), tick=st.integers(0, 2**40), mask=st.integers(1, 2**N - 1),
       kinds=st.lists(st.sampled_from(BAD), min_size=N, max_size=N),
       finite=st.lists(st.floats(-1e30, 1e30), min_size=N, max_size=N))
def test_non_finite_x_is_einput_with_exactly_its_bits(sea, params: dict, tick: int, mask: int, kinds: list,
                                                      finite: list) -> None:
    _, module = sea
    ctrl = module.new()
    assume(ctrl.set_params(**params) == OK)
    ctrl.set_tick(tick)
    x = [kinds[i] if mask >> i & 1 else finite[i] for i in range(N)]
    rc, u = ctrl.step(x)
    dtype = module.dtype
    assert rc == EINPUT
    assert u == _clamp(params["u_safe"], params["u_min"], params["u_max"], dtype)
    assert ctrl.status() == mask
    assert ctrl.tick == tick + 1
    rc_ref, u_ref = ctrl.step_ref(x, [0.0] * (N + 1))  # tests x first: the same verdict
    assert (rc_ref, u_ref, ctrl.status()) == (rc, u, mask)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_overflow_from_finite_x_is_not_an_x_bit(sea, sign: float) -> None:
    _, module = sea
    ctrl = module.new()
    # tau = 0, ell = 1: u is linear in x, x3 and x4 weigh 35000 each, so the largest finite x3 overflows
    assert ctrl.set_params(K=[1.0, 4.0, 6.0, 4.0], tau=0.0, ell=1.0, u_min=-1.0, u_max=1.0) == OK
    big = sign * float(np.finfo(module.dtype).max)
    rc, u = ctrl.step([0.0, 0.0, big, 0.0])
    status = ctrl.status()
    assert status & ((1 << N) - 1) == 0, "a finite x must not be reported as non-finite"
    assert status & S_OVERFLOW
    assert rc == OK and u == -sign  # saturated toward the result's sign (v = -K z)
