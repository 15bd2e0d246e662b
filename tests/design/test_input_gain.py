"""The largest stable input gain (design/input_gain.py) against python-control's ZOH loop.

The reference is built separately: ``control.c2d`` of the state-space plant with B
scaled by the gain, the feedback closed on the discrete matrices, eigenvalues by
NumPy. The bisection's answer must sit on the edge: stable just below, unstable
just above. Both SEA designs: the printed gains (unstable at 1 kHz at gain 1, so
the edge is below 1) and the chain design (stable at gain 1, so above).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.designs.check import check_design
from ftcgen.designs.input_gain import max_stable_input_gain, true_loop
from ftcgen.pipeline import load_model

control = pytest.importorskip("control")


def _control_radius(A: np.ndarray, B: np.ndarray, F: np.ndarray, gain: float, rate: float) -> float:
    n = A.shape[0]
    sysd = control.c2d(control.ss(A, gain * B.reshape(n, 1), np.eye(n), np.zeros((n, 1))), 1.0 / rate, method="zoh")
    return float(np.max(np.abs(np.linalg.eigvals(sysd.A - sysd.B @ F.reshape(1, n)))))


@pytest.mark.parametrize("path, overrides", [
    (ROOT / "examples" / "sea_paper.yaml", []),
    (ROOT / "sea.yaml", []),
    (ROOT / "sea.yaml", ["simulation.parameters={k: 0.2, m_m: 3.0e-6}"]),  # the true plant, not the nominal one
])
def test_edge_matches_python_control(path, overrides) -> None:
    model = load_model(path, overrides)
    A, B, F = true_loop(model)
    rate = model.controller.rate_hz
    g = max_stable_input_gain(model)
    assert 0 < g < math.inf
    assert _control_radius(A, B, F, g * (1 - 1e-6), rate) < 1.0 < _control_radius(A, B, F, g * (1 + 1e-6), rate)
    # At gain 1 the verdict is check's (same loop when there is no mismatch).
    unit = _control_radius(A, B, F, 1.0, rate)
    assert (g > 1.0) == (unit < 1.0)
    if not overrides:
        assert unit == pytest.approx(check_design(model).zoh_spectral_radius, rel=1e-9)


def test_rate_and_gains_are_arguments() -> None:
    """Faster sampling tolerates more gain; the function takes the rate and K given, not only the file's."""
    model = load_model(ROOT / "examples" / "sea_paper.yaml")
    g1, g5 = max_stable_input_gain(model), max_stable_input_gain(model, rate_hz=5000)
    assert g5 > g1
    A, B, F = true_loop(model, K=[0.25, 0.01, 0.1, 0.01])
    g = max_stable_input_gain(model, K=[0.25, 0.01, 0.1, 0.01])
    assert _control_radius(A, B, F, g * 0.999, 1000) < 1.0 < _control_radius(A, B, F, g * 1.001, 1000)
