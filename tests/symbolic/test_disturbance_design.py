"""The gains of controller.disturbance (ftcgen.symbolic.disturbance, docs/disturbance.md), checked from their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLES
from ftcgen.pipeline import load_model
from ftcgen.symbolic.disturbance import disturbance_design, loop_bandwidth
from ftcgen.symbolic.weights import nominal_chain_weights

SEA = EXAMPLES[0]


@pytest.mark.parametrize("b", [None, 10.0, 30.0])
def test_integral_corner_is_b_and_the_loop_stays_hurwitz(b: float | None) -> None:
    """Written back from d_hat' = (ki_h / h) e_1 into the scaled chain (w = c_n d / ell^n, s = ell t): the
    integral's corner kI / k_1 is b / ell (b in real time), and s^(n+1) + k_n s^n + ... + k_1 s + kI is Hurwitz."""
    sets = ["controller.disturbance=integral"] + ([f"controller.disturbance_bandwidth={b}"] if b else [])
    model = load_model(SEA, sets)
    de = disturbance_design(model)
    n, ell, K = model.n, model.controller.ell, np.asarray(model.controller.K)
    c_n = nominal_chain_weights(model)[0][n - 1]
    kI = de.ki_h / de.h * c_n / ell ** (n + 1)
    expected = b if b else 0.25 * loop_bandwidth(model)
    assert kI / K[0] * ell == pytest.approx(expected, rel=1e-12) and de.bandwidth == pytest.approx(expected)
    roots = np.roots(np.concatenate(([1.0], K[::-1], [kI])))
    assert np.all(roots.real < 0)


def test_observer_error_map_has_the_double_eigenvalue() -> None:
    """e_(k+1), (d - d_hat)_(k+1) of the Euler observer: the map [[1 - l1_h, h], [-l2_h, 1]] has eigenvalue 1 - h w twice."""
    model = load_model(SEA, ["controller.disturbance=observer"])
    de = disturbance_design(model)
    M = np.array([[1 - de.l1_h, de.h], [-de.l2_h, 1.0]])
    eig = np.linalg.eigvals(M)
    assert np.allclose(eig, 1 - de.h * de.bandwidth, atol=1e-6)
    assert de.bandwidth == pytest.approx(2.5 * loop_bandwidth(model))
    assert de.inv_g_n == pytest.approx(model.parameters["m_m"])  # g_n = 1/m_m on sea.yaml


def test_loop_bandwidth_is_the_poles_geometric_mean() -> None:
    """ell k_1^(1/n) against the roots of K's polynomial, on poles that are distinct (well conditioned)."""
    model = load_model(SEA, ["controller.poles=[-1, -2, -3, -4]"])
    roots = np.roots(np.concatenate(([1.0], np.asarray(model.controller.K)[::-1])))
    assert loop_bandwidth(model) == pytest.approx(model.controller.ell * float(np.prod(np.abs(roots))) ** 0.25)
    assert loop_bandwidth(load_model(SEA)) == 200.0  # (s + 1)^4 at ell = 200: exactly, no root finding
