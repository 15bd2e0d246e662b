"""The operating point of ``ftcgen check`` (docs/design-and-checks.md): where the loop is linearised.

For a constant reference every x*_i is constant, so d/dt x*_i = 0 and the
generators (docs/mathematics.md) reduce to x*_1 = y_r, x*_{i+1} = -phi_i(x*_1..x*_i) / g_i;
u* is x*_{n+1}. A moving reference is linearised at the origin.
"""

from __future__ import annotations

import sympy as sp

from ftcgen.model import Model, ReferenceKind


def operating_point(model: Model) -> list[float] | None:
    """(x*_1..x*_n, u*) of a constant reference, or None (the origin) for a moving one."""
    if model.reference.kind is not ReferenceKind.CONSTANT:
        return None
    values = model.parameter_values
    point: dict[sp.Symbol, sp.Expr] = {}
    xs = [sp.sympify(model.reference.expr).xreplace(values)]
    for i, (sym, g, phi) in enumerate(zip(model.state_symbols, model.gains, model.phis)):
        point[sym] = xs[i]
        xs.append(sp.simplify(-phi.xreplace(values).xreplace(point) / g.xreplace(values)))
    return [float(v) for v in xs]
