"""The true plant and the chain weights: one definition each, folded and evaluated as the later stages use them."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from conftest import ROOT
from ftcgen.errors import InputError
from ftcgen.model import symbol_values
from ftcgen.pipeline import load_model
from ftcgen.symbolic.plant import true_dynamics, true_plant
from ftcgen.symbolic.weights import chain_weights, nominal_chain_weights

SEA, PAPER = ROOT / "sea.yaml", ROOT / "examples" / "sea_paper.yaml"


def test_true_plant_folds_the_overrides_and_the_disturbance() -> None:
    model = load_model(SEA, ["simulation.parameters={b_m: 0.5}", "simulation.disturbance={dq_l: 0.25}"])
    assert model.true_parameters == {**model.parameters, "b_m": 0.5}
    plant = true_plant(model)
    values = model.true_parameters
    subs = symbol_values(values)
    extra = {"dq_l": sp.Float(0.25)}
    assert list(plant.exprs) == [(f + extra.get(s, 0)).xreplace(subs) for s, f in zip(model.states, model.dynamics)]
    assert all(e.free_symbols <= {*model.state_symbols, model.input_symbol} for e in plant.exprs)
    x, u = [0.1, -0.2, 0.3, 0.05], 1.5
    point = dict(zip([*model.state_symbols, model.input_symbol], [*x, u]))
    expected = [float(e.xreplace(point)) for e in plant.exprs]
    assert np.allclose(plant.function(x, u), expected, rtol=1e-13, atol=0.0)
    assert true_plant(model, values).source == plant.source and plant.source.startswith("return ")


def test_true_plant_refuses_time_in_a_disturbance() -> None:
    model = load_model(SEA, ["simulation.disturbance={dq_l: 0.1*t}"])
    with pytest.raises(InputError, match="simulation.disturbance.dq_l.*autonomous"):
        true_dynamics(model)


def test_chain_weights_are_products_of_the_gains() -> None:
    model = load_model(SEA)
    weights, G = chain_weights(model)
    expected = [sp.Integer(1)]
    for g in model.gains:
        expected.append(expected[-1] * g)
    assert list(weights) == expected[:-1] and G == expected[-1]
    c, G_value = nominal_chain_weights(model)
    values = model.parameter_values
    assert c.tolist() == [float(w.xreplace(values)) for w in weights]
    assert G_value == float(G.xreplace(values))


def test_physical_coordinates_have_unit_weights() -> None:
    model = load_model(PAPER)
    c, G = nominal_chain_weights(model)
    assert c.tolist() == [1.0] * model.n and G == 1.0
