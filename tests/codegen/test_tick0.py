"""Numerics of the emitted expressions: defined wherever the mathematics is (docs/mathematics.md, the generators and the law).

Tick 0 is where a reference like 0.3 sin(2t) is 0 and a set-point loop starts at zero
error: a printed form such as x^9 = x^10 (1/x), or a division by an expression that
vanishes there, would give NaN where x*, u* and u are perfectly defined. For every
example and every tests/models/ model, in double and float, the compiled C's
reference and generators at tick 0, and the law at zero error (x = x*, so u = u*),
must be finite and equal to the NumPy reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, within
from ftcgen.model import ReferenceKind
from ftcgen.sim.reference import Gains, ReferenceLaw
from ftcgen.symbolic.jets import JetEvaluator, Namer
import sympy as sp

MODELS = [*EXAMPLES, *sorted((ROOT / "tests" / "models").glob("*.yaml"))]
RTOL = {"double": 1e-12, "float": 1e-5}


LEAN = ("controller.spow=fast", "controller.trig=recurrence")
CASES = [(p, s, ()) for p in MODELS for s in ("double", "float")] + \
        [(p, s, LEAN) for p in (EXAMPLES[0], ROOT / "tests" / "models" / "chain6.yaml") for s in ("double", "float")]


@pytest.mark.parametrize("path, scalar, options", CASES,
                         ids=[f"{p.stem}-{s}" + ("-lean" if o else "") for p, s, o in CASES])
def test_tick_zero_and_zero_error_are_finite_and_match(path: Path, scalar: str, options: tuple[str, ...],
                                                       build: Callable) -> None:
    model, module = build(path, [f"controller.scalar={scalar}", *options])
    ctrl = module.new()
    law = ReferenceLaw(model)
    n = model.n
    if model.reference.kind is ReferenceKind.EXTERNAL:
        r = np.zeros(n + 1)  # all zeros after _init
    else:
        r = law.reference_jet(0, exact_time=True)
    want = law.generators(r)
    got = ctrl.reference()
    assert np.all(np.isfinite(got)), got
    ok, worst = within(got[None, :], want[None, :], RTOL[scalar])
    assert ok, f"x*, u* at tick 0 differ by {worst:.3g}"
    # Zero error: x = x* as the C computes it, so every z_i is exactly 0 and u = u* (clamped).
    # (Against the NumPy x* instead, z_i would be a few ulps and sig(z)^p, p < 1, is not Lipschitz at 0.)
    x = got[:n].astype(module.dtype)
    rc, u = ctrl.step(x)
    gains = Gains.of(model)
    assert rc == 0 and np.isfinite(u) and ctrl.status() in (0, 1 << (n + 2), 1 << (n + 3))
    assert u == min(max(module.dtype(got[n]), gains.u_min), gains.u_max)
    u_ref, _ = law.control(x.astype(np.float64), _with(want, x), gains)
    ok, worst = within(np.array([u]), np.array([u_ref]), RTOL[scalar])
    assert ok, f"u at zero error differs from the NumPy law by {worst:.3g}"


def _with(xstar: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x*, u* with x*_1..x*_n replaced by ``x`` (the NumPy u* kept): the NumPy law at zero error."""
    out = xstar.copy()
    out[: len(x)] = x
    return out


def test_jets_of_powers_need_no_division_by_the_base() -> None:
    """a^9 and a^2.5 at a = 0 (with a' != 0): every coefficient finite; a^-1 keeps its own pole only."""
    a = sp.Symbol("a")
    jets = JetEvaluator(Namer())
    jet = (a, sp.Integer(1), sp.Integer(0), sp.Integer(0))
    for p, finite_orders in ((9, 4), (12, 4), (sp.Rational(5, 2), 3), (sp.Float(3.5), 4)):
        coeffs = jets.const_power(jet, sp.sympify(p))
        closed = [sp.diff(a**p, a, k) for k in range(4)]
        for k in range(finite_orders):
            value = _expand(coeffs[k], jets.namer.defs)
            assert value.subs(a, 0).is_finite, (p, k, value)
            assert sp.simplify(value - closed[k]) == 0, (p, k)


def _expand(expr: sp.Expr, defs: list[tuple[sp.Symbol, sp.Expr]]) -> sp.Expr:
    for symbol, definition in reversed(defs):
        expr = expr.xreplace({symbol: definition})
    return expr
