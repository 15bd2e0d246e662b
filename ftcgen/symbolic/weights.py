"""The chain weights c_1..c_n and G of docs/mathematics.md, the law: one definition, symbolic and at the nominal values.

Chain coordinates: c_1 = 1, c_{i+1} = c_i g_i, G = c_{n+1} = g_1 ... g_n.
Physical coordinates (the paper's eq. 15 as printed): every c_i = 1, G = 1.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ftcgen.errors import InputError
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


def implicit_steps(model: Model) -> np.ndarray:
    """h_i / ell of the implicit Euler step of the nominal chain in the law's coordinates z (docs/implicit.md).

    z_i = c_i (x_i - x*_i) / ell^(i-1) moves, nominally, as z_i' = ell g_i c_i / c_{i+1} z_{i+1} and
    z_n' = ell g_n c_n / G v (c_{n+1} = G): each link is 1 / rate in chain coordinates, g_i / rate in
    physical ones, rounded once to a double; the C multiplies by ell when a set is accepted. The
    solve is well posed only when every link and every k_i is positive: physical coordinates with a
    g_i <= 0, or a K with a k_i <= 0 (which chain coordinates' Hurwitz rule already excludes), are refused.
    """
    weights, G = chain_weights(model)
    values = model.parameter_values
    c = [*weights, G]
    rate = sp.Integer(model.controller.rate_hz)
    steps = []
    for i, g in enumerate(model.gains):
        link = (g * c[i] / c[i + 1]).xreplace(values)
        value = float(sp.N(link / rate, 30))
        if not value > 0.0:
            raise InputError("controller.discretisation", f"implicit needs every g_i > 0 in physical coordinates, "
                                                          f"but g_{i + 1} = {float(sp.N(g.xreplace(values))):g}; "
                                                          f"use controller.coordinates: chain")
        steps.append(value)
    bad = [i for i, k in enumerate(model.controller.K) if not k > 0.0]
    if bad:
        raise InputError("controller.discretisation", f"implicit needs every k_i > 0 (each term of the solve must "
                                                      f"grow with v), but k_{bad[0] + 1} = {model.controller.K[bad[0]]:g}")
    return np.array(steps, dtype=np.float64)
