"""The chain weights c_1..c_n and G of docs/mathematics.md, the law: one definition, symbolic and at the nominal values.

Chain coordinates: c_1 = 1, c_{i+1} = c_i g_i, G = c_{n+1} = g_1 ... g_n.
Physical coordinates (the paper's eq. 15 as printed): every c_i = 1, G = 1.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ftcgen.model import Coordinates, Model


def chain_weights(model: Model) -> tuple[tuple[sp.Expr, ...], sp.Expr]:
    """c_1..c_n and G, parameters still symbols."""
    n = model.n
    if model.controller.coordinates is Coordinates.PHYSICAL:
        return (sp.Integer(1),) * n, sp.Integer(1)
    c = [sp.Integer(1)]
    for g in model.gains:
        c.append(c[-1] * g)
    return tuple(c[:n]), c[n]


def nominal_chain_weights(model: Model) -> tuple[np.ndarray, float]:
    """:func:`chain_weights` at the nominal parameters, each rounded once to a double (as the C's literals)."""
    weights, G = chain_weights(model)
    values = model.parameter_values
    return np.array([float(w.xreplace(values)) for w in weights], dtype=np.float64), float(G.xreplace(values))
