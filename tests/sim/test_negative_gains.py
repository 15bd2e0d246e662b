"""Negative constant gains g_i (docs/mathematics.md, the signs): generated, checked, accepted by the C, closed loop.

tests/models/neg_input.yaml has g_4 < 0 (dq_m' = (-F_m - ...)/m_m), neg_chain.yaml
g_1 < 0 (q_l' = -dq_l): G and the chain weights carry the sign, the law is the same
formula, and the C tracks the reference tick by tick with the NumPy reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT, assert_matches_reference
from ftcgen.designs.check import check_design
from ftcgen.errors import InputError
from ftcgen.pipeline import generate_file, load_model
from ftcgen.sim.closedloop import run
from ftcgen.sim.reference import ReferenceLaw
from ftcgen.symbolic.acceptance import SetParamsRule
from ftcgen.symbolic.weights import nominal_chain_weights

MODELS = [ROOT / "tests" / "models" / "neg_input.yaml", ROOT / "tests" / "models" / "neg_chain.yaml"]
IDS = [p.stem for p in MODELS]
RTOL = {"double": 1e-12, "float": 1e-4}
PAPER_K = [0.5, 0.01, 0.1, 0.01]


@pytest.mark.parametrize("path", MODELS, ids=IDS)
def test_signs_reach_the_weights(path: Path) -> None:
    model = load_model(path)
    weights, G = nominal_chain_weights(model)
    assert G < 0
    if model.name == "neg_chain":
        assert weights[0] > 0 and np.all(weights[1:] < 0)
    else:
        assert np.all(weights > 0)


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path", MODELS, ids=IDS)
def test_generates_and_passes_check(path: Path, scalar: str) -> None:
    files = generate_file(path, [f"controller.scalar={scalar}"])
    assert {f"{load_model(path).name}.{ext}" for ext in ("h", "c")} <= set(files)
    report = check_design(load_model(path, [f"controller.scalar={scalar}"]))
    assert report.ok, report.text()


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path", MODELS, ids=IDS)
def test_closed_loop_matches_reference(path: Path, scalar: str, build: Callable) -> None:
    model, module = build(path, [f"controller.scalar={scalar}"])
    ctrl = module.new()
    assert ctrl.init_rc == 0  # the C accepts its defaults
    law = ReferenceLaw(model)
    trace = run(model, ctrl, law, ticks=1500)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])
    # It tracks: the output follows the sine after the transient, with u of the sign the plant needs.
    error = trace.y - trace.xstar[:, 0]
    assert np.max(np.abs(error[-500:])) < 5e-3
    assert np.ptp(trace.u) > 0


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_physical_coordinates_with_a_negative_input_gain(scalar: str, build: Callable) -> None:
    """Physical coordinates (c_i = 1, G = 1) carry no sign: the closed-loop rule refuses the paper's K
    on the inverted plant and accepts -K, in Python (load) and in the C alike."""
    physical = ["controller.coordinates=physical", "controller.poles=null", "controller.ell=1",
                "reference=0.5", f"controller.scalar={scalar}"]
    with pytest.raises(InputError, match="unstable linearised closed loop"):
        load_model(MODELS[0], [*physical, f"controller.K={PAPER_K}"])
    flipped = [-k for k in PAPER_K]
    model, module = build(MODELS[0], [*physical, f"controller.K={flipped}"])
    ctrl = module.new()
    assert ctrl.init_rc == 0
    rule = SetParamsRule(model)
    for K, verdict in ((flipped, True), (PAPER_K, False)):
        assert rule.accepts(K, -0.1, 1.0, -0.5, 0.5) is verdict
        assert (ctrl.set_params(K, -0.1, 1.0, -0.5, 0.5) == 0) is verdict
