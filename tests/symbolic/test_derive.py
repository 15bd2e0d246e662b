"""The derivation: the paper's closed forms, the generator identity, tau = 0, chain poles."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import sympy as sp

from conftest import EXAMPLES, ROOT
from ftcgen.symbolic.derive import SymbolicSystem, derive
from ftcgen.symbolic.jets import expand
from ftcgen.symbolic.linearize import linearize
from ftcgen.pipeline import load_model

MODELS = ROOT / "tests" / "models"
ALL = [*EXAMPLES, MODELS / "chain6.yaml", MODELS / "pure_chain3.yaml"]


def test_sea_generators_equal_the_paper_closed_forms() -> None:
    system = derive(load_model(ROOT / "sea.yaml"))
    m_m, m_l, k, b_m, b_l = sp.symbols("m_m m_l k b_m b_l", real=True)
    q = system.r  # q_ref and its derivatives

    def ddt(e: sp.Expr) -> sp.Expr:
        return sp.Add(*(sp.diff(e, q[j]) * q[j + 1] for j in range(len(q) - 1)))

    x3 = (m_l / k) * (q[2] + (k / m_l) * q[0] + (b_l / m_l) * q[1])
    x4 = ddt(x3)
    F = m_m * (ddt(x4) + (k / m_m) * (x3 - q[0]) + (b_m / m_m) * x4)
    paper = [q[0], q[1], x3, x4, F]
    for ours, theirs in zip(system.xstar, paper):
        assert sp.simplify(expand(ours, system.generator_defs) - theirs) == 0


def _numeric_identity_residuals(system: SymbolicSystem, rng: np.random.Generator) -> list[float]:
    """d/dt x*_i - f_i(x*, u*) at a random r, by forward-mode differentiation of every definition.

    This uses sympy.diff on each named definition (the chain rule applied by SymPy),
    not the jet recurrences, so it checks them independently.
    """
    model = system.model
    n = model.n
    values = model.parameter_values
    r_vals = rng.uniform(-1, 1, n + 2)
    val = {system.r[j]: r_vals[j] for j in range(n + 1)}
    dval = {system.r[j]: r_vals[j + 1] for j in range(n + 1)}
    for sym, expr in system.generator_defs:
        e = expr.xreplace(values)
        val[sym] = float(e.evalf(subs=val))
        dval[sym] = float(sum(sp.diff(e, s).evalf(subs=val) * dval[s] for s in e.free_symbols))

    def num(e: sp.Expr) -> float:
        return float(e.xreplace(values).evalf(subs=val))

    def dnum(e: sp.Expr) -> float:
        e = e.xreplace(values)
        return float(sum(sp.diff(e, s).evalf(subs=val) * dval[s] for s in e.free_symbols))

    xs = [num(e) for e in system.xstar]
    states = {s: xs[i] for i, s in enumerate(model.state_symbols)}
    states[model.input_symbol] = xs[n]
    residuals = []
    for i in range(n):
        lhs = dnum(system.xstar[i])
        rhs = float(model.dynamics[i].xreplace(values).evalf(subs=states))
        residuals.append(abs(lhs - rhs) / max(1.0, abs(lhs), abs(rhs)))
    return residuals


@pytest.mark.parametrize("path", ALL, ids=[p.stem for p in ALL])
def test_xstar_is_a_plant_trajectory_under_ustar(path: Path) -> None:
    """docs/mathematics.md, the generators: dx*_i/dt = f_i(x*, u*) for every i, at random reference jets."""
    system = derive(load_model(path))
    rng = np.random.default_rng(7)
    for _ in range(3):
        assert max(_numeric_identity_residuals(system, rng)) < 1e-9


def test_identity_on_an_actual_reference_in_t() -> None:
    """The same identity with r_j = d^j y_r/dt^j of the sea.yaml sine, symbolically in t."""
    model = load_model(ROOT / "sea.yaml")
    system = derive(model)
    values = model.parameter_values
    t = sp.Symbol("t", real=True)
    y = model.reference.expr
    jet = {system.r[j]: sp.diff(y, t, j) for j in range(model.n + 1)}
    xs = [expand(e, system.generator_defs).xreplace(values).xreplace(jet) for e in system.xstar]
    subs = dict(zip(model.state_symbols, xs[:-1]))
    subs[model.input_symbol] = xs[-1]
    for i, f in enumerate(model.dynamics):
        residual = sp.diff(xs[i], t) - f.xreplace(values).xreplace(subs)
        for tv in (0.0, 0.37, 1.9):
            assert abs(float(residual.subs(t, tv))) < 1e-6


def test_chain6_generation_is_polynomial_and_fast() -> None:
    """n = 6 with nonlinear phi: jets + CSE keep the emitted code small (docs/mathematics.md, the generators: their cost)."""
    from ftcgen.pipeline import generate_sources

    start = time.perf_counter()
    _, unit, files = generate_sources(load_model(MODELS / "chain6.yaml"))
    elapsed = time.perf_counter() - start
    assert unit.operation_count < 2000, unit.operation_count  # expanded it would be ~19,000
    assert elapsed < 30


def test_tau_zero_is_exactly_linear_state_feedback(build: Callable) -> None:
    """With tau = 0 the C computes u = u* - ell^n/G sum k_i c_i (x_i - x*_i)/ell^(i-1), bit for bit."""
    model, module = build(ROOT / "sea.yaml", ["controller.tau=0", "controller.u_limits=[-1e300, 1e300]"])
    ctrl = module.new()
    rng = np.random.default_rng(3)
    c = ctrl.c.act  # the set in use
    for k in range(200):
        x = rng.normal(0, 0.1, model.n)
        xs = ctrl.reference()
        rc, u = ctrl.step(x)
        v = 0.0
        for i in range(model.n):
            v -= c.k[i] * (c.scale[i] * (x[i] - xs[i]))
        assert rc == 0 and u == c.gain * v + xs[model.n]
        assert list(c.expo) == [1.0] * model.n


def test_chain_coordinates_place_poles_at_ell_times_roots(build: Callable) -> None:
    model, module = build(MODELS / "pure_chain3.yaml")
    ctrl = module.new()
    n, ell = model.n, model.controller.ell
    # u is linear in x (tau = 0, reference 0): its Jacobian is exact from unit steps.
    J = np.array([ctrl.step(np.eye(n)[j])[1] for j in range(n)])
    A, B = linearize(model)
    closed = np.sort_complex(np.linalg.eigvals(A + B @ J[None, :]))
    expected = np.sort_complex(ell * np.roots([1.0, *model.controller.K[::-1]]))
    np.testing.assert_allclose(closed, expected, rtol=1e-9)
    np.testing.assert_allclose(np.sort(expected.real), [-21.0, -14.0, -7.0], rtol=1e-9)
