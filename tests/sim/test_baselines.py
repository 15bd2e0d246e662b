"""Baselines: the predictive law's kappa, its equivalence with the tau = 0 chain law, PD."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.sim.baselines import PD, Predictive, predictive_kappa
from ftcgen.errors import InputError
from ftcgen.pipeline import load_model

CHAIN3 = ROOT / "tests" / "models" / "pure_chain3.yaml"


def test_kappa_for_rho_4_matches_spec() -> None:
    np.testing.assert_allclose(predictive_kappa(4), [43.2, 36.0, 108 / 7, 4.5])


def test_predictive_equals_tau0_chain_law_when_phi_is_zero(build: Callable, tmp_path: Path) -> None:
    """docs/simulation.md, baselines: with phi cancelled, predictive = tau = 0 chain law, ell = 1/T, K = kappa."""
    T = 0.5
    kappa = predictive_kappa(3)
    gains = f"controller.K=[{', '.join(map(str, kappa))}]"
    _, module = build(CHAIN3, ["controller.poles=null", gains, "controller.tau=0", f"controller.ell={1 / T}"])
    text = CHAIN3.read_text().replace("  poles: [-1, -2, -3]", f"  poles: [-1, -2, -3]\n  law: predictive\n  horizon: {T}")
    pred_path = tmp_path / "pred.yaml"
    pred_path.write_text(text)
    pred = Predictive(load_model(pred_path))
    ctrl = module.new()
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.normal(size=3)
        r = np.concatenate([rng.normal(size=1), np.zeros(3)])  # constant set-point jet
        _, u_c = ctrl.step_ref(x, r)
        _, u_p = pred.step_ref(x, r)
        assert u_p == pytest.approx(u_c, rel=1e-12, abs=1e-12)


def test_pd_is_the_papers_form() -> None:
    model = load_model(ROOT / "sea.yaml", ["controller.law=pd", "controller.kp=0.5", "controller.kd=0.01",
                                           "controller.u_limits=[-100, 100]"])
    pd = PD(model)
    rc, u = pd.step_ref([0.1, 0.2, 0.0, 0.0], [0.5, 1.0, 0, 0, 0])
    assert rc == 0 and u == pytest.approx(0.5 * 0.4 + 0.01 * 0.8)
    assert pd.tick == 1


@pytest.mark.parametrize("sets, key", [
    (["controller.law=pd", "controller.kp=0.5"], "controller.kd"),
    (["controller.law=predictive"], "controller.horizon"),
    (["controller.law=pd", "controller.kp=-1", "controller.kd=0.01"], "controller.kp"),
    (["controller.law=lqr"], "controller.law"),
])
def test_baseline_options_are_validated(sets: list[str], key: str) -> None:
    with pytest.raises(InputError) as info:
        load_model(ROOT / "sea.yaml", sets)
    assert info.value.path.endswith(key)


def test_predictive_refuses_relative_degree_above_4() -> None:
    with pytest.raises(InputError, match="up to relative degree 4"):
        load_model(ROOT / "tests/models/chain6.yaml", ["controller.law=predictive", "controller.horizon=0.1"])
