"""ftcgen.sim.metrics on signals with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftcgen.sim import metrics

DT = 1e-3
T = np.arange(0, 10, DT)  # 10 000 ticks at 1 kHz


def second_order_step(zeta: float, wn: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), 0 < zeta < 1."""
    wd = wn * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T))


def test_first_order_step_settles_at_ln50_time_constants() -> None:
    tc = 0.5
    y = 1 - np.exp(-T / tc)
    # |y - 1| = exp(-t / tc) <= 0.02 from t = -ln(0.02) tc on; the samples resolve it to one tick.
    assert metrics.settling_time(T, y, 1.0, 0.0) == pytest.approx(-math.log(0.02) * tc, abs=DT)
    assert metrics.settling_time(T, y, 1.0, 0.0, band=0.05) == pytest.approx(-math.log(0.05) * tc, abs=DT)
    assert metrics.overshoot_pct(T, y, 1.0, 0.0) == 0.0


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.8])
def test_second_order_overshoot(zeta: float) -> None:
    y = second_order_step(zeta, 4.0)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert metrics.overshoot_pct(T, y, 1.0, 0.0) == pytest.approx(expected, rel=1e-4)


def test_negative_step_mirrors_the_positive_one() -> None:
    y0, r_final = 0.1, -1.9
    unit = second_order_step(0.3, 4.0)
    y = y0 + (r_final - y0) * unit
    assert metrics.overshoot_pct(T, y, r_final, y0) == pytest.approx(metrics.overshoot_pct(T, unit, 1.0, 0.0), rel=1e-12)
    assert metrics.settling_time(T, y, r_final, y0) == pytest.approx(metrics.settling_time(T, unit, 1.0, 0.0), abs=DT)
    # A monotone fall to the set-point has no overshoot; starting the wrong way is not overshoot either.
    assert metrics.overshoot_pct(T, y0 + (r_final - y0) * (1 - np.exp(-T)), r_final, y0) == 0.0
    assert metrics.overshoot_pct(T, y0 + 0.5 * np.sin(T) * np.exp(-T), r_final, y0) == 0.0
    # Ringing around -1.9 with amplitude 0.5: 25 % of the step of size 2, and it never settles.
    ringing = r_final + 0.5 * np.sin(T)
    assert metrics.overshoot_pct(T, ringing, r_final, y0) == pytest.approx(25.0, rel=1e-6)
    assert metrics.settling_time(T, ringing, r_final, y0) == math.inf


def test_settling_edge_cases() -> None:
    assert metrics.settling_time(T, np.full_like(T, 1.01), 1.0, 0.0) == 0.0  # starts in the band
    assert math.isnan(metrics.settling_time(T, np.ones_like(T), 1.0, 1.0))  # no step
    assert math.isnan(metrics.overshoot_pct(T, np.ones_like(T), 1.0, 1.0))
    # Measured from t[0], so a run that starts at t = 5 s gives the same number.
    y = 1 - np.exp(-T / 0.5)
    assert metrics.settling_time(T + 5.0, y, 1.0, 0.0) == pytest.approx(metrics.settling_time(T, y, 1.0, 0.0))


def test_ise_over_one_period_of_a_sine_error() -> None:
    zeros = np.zeros_like(T)
    period = 2 * math.pi / 5  # the paper's trajectory (docs/mathematics.md, stability): 1256.6 ticks, rounded to 1257
    e = 0.01 * np.sin(5 * T + 0.3)
    assert metrics.ise(T, zeros, e, period) == pytest.approx(0.01**2 * period / 2, rel=1e-3)
    # A whole number of ticks per period: the rectangle sum of sin^2 is exact.
    e = 0.01 * np.sin(2 * math.pi * T / 0.5 + 0.3)
    assert metrics.ise(T, zeros, e, 0.5) == pytest.approx(0.01**2 * 0.5 / 2, rel=1e-10)
    # Only the last period counts: an early transient is ignored.
    assert metrics.ise(T, zeros, e + 5.0 * (T < 9.0), 0.5) == pytest.approx(0.01**2 * 0.5 / 2, rel=1e-10)
    # No period: the last second; a constant error of 0.2 gives 0.04.
    assert metrics.ise(T, zeros, np.full_like(T, 0.2), None) == pytest.approx(0.04, rel=1e-12)
    # A run shorter than the window is integrated whole: 100 ticks of 0.2^2.
    assert metrics.ise(T[:100], zeros[:100], np.full(100, 0.2), 0.5) == pytest.approx(0.004, rel=1e-12)
    with pytest.raises(ValueError, match="period"):
        metrics.ise(T, zeros, zeros, 0.0)


def test_constant_offset() -> None:
    r = np.full_like(T, 0.5)
    y = r - 0.003
    assert metrics.offset(T, y, r) == pytest.approx(0.003, rel=1e-12)
    assert metrics.offset_pct(T, y, r, 0.5) == pytest.approx(0.6, rel=1e-10)
    # Short of a negative set-point is positive too.
    assert metrics.offset_pct(T, -y, -r, -0.5) == pytest.approx(0.6, rel=1e-10)
    assert math.isnan(metrics.offset_pct(T, y, r, 0.0))


def test_offset_uses_the_last_tenth() -> None:
    t = np.arange(11) * 0.1  # 11 samples: the last ceil(1.1) = 2
    y = np.arange(11.0)
    assert metrics.offset(t, y, np.zeros(11)) == pytest.approx(-9.5)
    # A decaying error: the mean over t >= 9 s of 0.001 + 0.02 exp(-t).
    y = 0.5 - 0.02 * np.exp(-T) - 0.001
    assert metrics.offset(T, y, np.full_like(T, 0.5)) == pytest.approx(np.mean(0.001 + 0.02 * np.exp(-T[-1000:])))


def test_u_peak() -> None:
    assert metrics.u_peak([0.1, -2.5, 2.0]) == 2.5


def test_signals_are_checked() -> None:
    with pytest.raises(ValueError, match="fixed step"):
        metrics.offset([0.0, 0.1, 0.3], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="does not match"):
        metrics.offset(T, T[:-1], T)


def test_compute_set_point() -> None:
    unit = second_order_step(0.5, 8.0)  # 16.3 % overshoot, transient gone by t = 9 s
    y = 0.5 * unit - 0.001  # settles 1 mrad short of 0.5
    u = 3.0 * np.sin(T)
    m = metrics.compute(T, y, np.full_like(T, 0.5), u, setpoint=0.5, period=None)
    assert m.overshoot_pct == pytest.approx(metrics.overshoot_pct(T, y, 0.5, float(y[0])))
    assert m.overshoot_pct is not None and 15 < m.overshoot_pct < 17  # 16.3 % less the offset
    assert m.offset == pytest.approx(0.001, rel=1e-6)
    assert m.offset_pct == pytest.approx(0.2, rel=1e-6)
    first = next(k for k in range(T.size) if abs(y[k] - 0.5) <= 0.02 * abs(0.5 - y[0]))
    assert m.ise == pytest.approx(sum((0.5 - y[k]) ** 2 for k in range(first, T.size)) * DT, rel=1e-12)
    assert m.settling_time == metrics.settling_time(T, y, 0.5, float(y[0]))
    assert m.u_peak == pytest.approx(3.0, rel=1e-6)
    d = m.as_dict()
    assert list(d) == ["overshoot_pct", "offset", "offset_pct", "ise", "settling_time", "u_peak"]
    json.dumps(d, allow_nan=False)


def test_compute_trajectory_and_degenerate_runs() -> None:
    r = 0.5 * np.sin(5 * T)
    y = r - 1e-3 * np.sin(5 * T + 1)
    m = metrics.compute(T, y, r, y, setpoint=None, period=2 * math.pi / 5)
    assert m.overshoot_pct is None and m.settling_time is None and m.offset_pct is None
    assert m.ise == pytest.approx(1e-6 * (2 * math.pi / 5) / 2, rel=1e-3)
    # Never settles, zero set-point, diverged: None, never NaN/inf.
    ringing = metrics.compute(T, 1 - np.cos(T), np.ones_like(T), T, setpoint=1.0, period=None)
    assert ringing.settling_time is None and ringing.overshoot_pct == pytest.approx(100.0, rel=1e-6)
    to_zero = metrics.compute(T, np.exp(-T), np.zeros_like(T), T, setpoint=0.0, period=None)
    assert to_zero.offset_pct is None and to_zero.settling_time == pytest.approx(-math.log(0.02), abs=DT)
    blown = np.where(T > 5, np.nan, y)
    bad = metrics.compute(T, blown, r, blown, setpoint=0.5, period=None).as_dict()
    assert bad["offset"] is None and bad["ise"] is None
    json.dumps(bad, allow_nan=False)


def test_set_point_ise_starts_at_the_first_sample_in_the_band() -> None:
    """The error before the first entry into the 2 % band does not count; what follows it all does."""
    y = np.minimum(T / 2.0, 1.0)  # a ramp to 1 reached at t = 2 s, then at rest
    y_late = np.where(T > 6.0, 1.05, y)  # leaves the band again later: that counts
    r = np.ones_like(T)
    enter = int(np.argmax(np.abs(y - 1.0) <= 0.02))  # first sample within 0.02 of the unit step
    assert 0 < enter < T.size
    inside = float(np.sum((1.0 - y[enter:]) ** 2) * DT)
    assert metrics.ise_setpoint(T, y, r, 1.0, 0.0) == pytest.approx(inside, rel=1e-12)
    later = float(np.sum((1.0 - y_late[enter:]) ** 2) * DT)
    assert metrics.ise_setpoint(T, y_late, r, 1.0, 0.0) == pytest.approx(later, rel=1e-12)
    assert later > inside + 0.05**2 * 3.9  # the late excursion of 0.05 over ~4 s is in it
    m = metrics.compute(T, y, r, y, setpoint=1.0, period=None)
    assert m.ise == pytest.approx(inside, rel=1e-12)
    never = metrics.compute(T, 0.5 * y, r, y, setpoint=1.0, period=None)  # stops at 0.5: never in the band
    assert never.ise is None
    at_rest = metrics.compute(T, np.full_like(T, 0.3), np.full_like(T, 0.3), y, setpoint=0.3, period=None)
    assert at_rest.ise == 0.0  # a zero step is in the band from the start: the whole run
    offset = metrics.compute(T, np.full_like(T, 0.3), np.full_like(T, 0.4), y, setpoint=0.3, period=None)
    assert offset.ise == pytest.approx(0.01 * (T.size * DT), rel=1e-12)
