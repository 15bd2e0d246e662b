"""Metrics on signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftcgen import metrics

DT = 1e-3
T = np.arange(0, 10, DT)


def test_first_order_step_settles_at_ln50_time_constants() -> None:
    tc = 0.5
    y = 1 - np.exp(-T / tc)
    assert metrics.settling_time(T, y, 1.0, 0.0) == pytest.approx(-math.log(0.02) * tc, abs=DT)
    assert metrics.overshoot_pct(y, 1.0, 0.0) == 0.0


def test_second_order_overshoot() -> None:
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T))
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert metrics.overshoot_pct(y, 1.0, 0.0) == pytest.approx(expected, rel=1e-4)


def test_negative_step_and_never_settling() -> None:
    y = -2 * (1 - np.exp(-T)) + 0.1  # from 0.1 towards -1.9
    assert metrics.overshoot_pct(y, -1.9, 0.1) == 0.0
    ringing = -1.9 + 0.5 * np.sin(T)
    assert metrics.settling_time(T, ringing, -1.9, 0.1) is None
    assert metrics.overshoot_pct(ringing, -1.9, 0.1) == pytest.approx(25.0, rel=1e-6)


def test_ise_over_one_period_of_a_sine_error() -> None:
    period = 2 * math.pi / 5
    e = 0.01 * np.sin(5 * T)
    assert metrics.ise(T, np.zeros_like(T), e, period) == pytest.approx(0.01**2 * period / 2, rel=1e-3)
    assert metrics.ise(T, np.zeros_like(T), np.full_like(T, 0.2), None) == pytest.approx(0.04, rel=1e-9)


def test_offset_and_compute() -> None:
    y = 0.5 - 0.02 * np.exp(-T) - 0.001
    m = metrics.compute(T, y, np.full_like(T, 0.5), np.sin(T) * 3, setpoint=0.5, period=None)
    tail = T >= 9.0  # the last 10%: error 0.001 + 0.02 exp(-t)
    assert m.offset == pytest.approx(np.mean(0.001 + 0.02 * np.exp(-T[tail])), rel=1e-9)
    assert m.offset_pct == pytest.approx(m.offset / 0.5 * 100, rel=1e-12)
    assert m.u_peak == pytest.approx(3.0, rel=1e-6)
    trajectory = metrics.compute(T, y, np.full_like(T, 0.5), y, setpoint=None, period=1.0).as_dict()
    assert trajectory["overshoot_pct"] is None and trajectory["settling_time"] is None
    assert set(trajectory) == {"overshoot_pct", "offset", "offset_pct", "ise", "settling_time", "u_peak"}
