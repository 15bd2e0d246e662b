"""Linearisation at the origin and the closed-loop characteristic polynomial.

For one input, det(sI - A + B F) is affine in the feedback row F, so its
coefficients are a0 + M F with a0, M computed once here; the C checks
``_set_params`` gains with the same numbers.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sympy as sp

from ftcgen.model import Coordinates, Model
from ftcgen.symbolic.weights import nominal_chain_weights


def linearize(model: Model, point: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx, B = df/du at ``point`` = (x_1..x_n, u), the origin by default, nominal parameters."""
    values = model.parameter_values
    xs = model.state_symbols
    u = model.input_symbol
    where = [0.0] * (model.n + 1) if point is None else list(point)
    at_origin = {s: sp.Float(v) for s, v in zip([*xs, u], where)}
    f = sp.Matrix(model.dynamics).xreplace(values)
    A = f.jacobian(xs).xreplace(at_origin)
    B = f.jacobian([u]).xreplace(at_origin)
    return np.array(A.evalf(), dtype=np.float64), np.array(B.evalf(), dtype=np.float64)


def charpoly_affine(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a0, M) with coefficient i of s^i in det(sI - A + B F) equal to a0[i] + M[i] @ F."""
    n = A.shape[0]
    F = sp.symbols(f"f0:{n}")
    s = sp.Symbol("s")
    closed = sp.Matrix(A.tolist()) - sp.Matrix(B.tolist()) * sp.Matrix([F])
    poly = sp.Poly((s * sp.eye(n) - closed).det(method="berkowitz"), s)
    coeffs = [poly.coeff_monomial(s**i) for i in range(n)]
    zero = {f: 0 for f in F}
    a0 = np.array([float(c.xreplace(zero)) for c in coeffs])
    M = np.array([[float(sp.diff(c, f).xreplace(zero)) for f in F] for c in coeffs])
    return a0, M


def feedback_row(model: Model, K: Sequence[float], ell: float) -> np.ndarray:
    """F of u = -F x for tau = 0: F_i = ell^n / G * k_i * c_i / ell^(i-1)."""
    n = model.n
    c, G = nominal_chain_weights(model)
    i = np.arange(n)
    return ell**n / G * np.asarray(K, dtype=np.float64) * c / ell**i


def admissibility_polynomial(model: Model, K: Sequence[float], ell: float) -> np.ndarray:
    """Coefficients (s^0 .. s^(n-1), monic) that must be Hurwitz for ``K`` to be accepted.

    Chain coordinates: the K polynomial itself (docs/mathematics.md, the law). Physical coordinates:
    the K polynomial is not the closed-loop one (the paper's printed gains are not
    Hurwitz as a polynomial), so the linearised tau = 0 closed loop is tested instead.
    """
    if model.controller.coordinates is Coordinates.CHAIN:
        return np.asarray(K, dtype=np.float64)
    A, B = linearize(model)
    a0, M = charpoly_affine(A, B)
    return a0 + M @ feedback_row(model, K, ell)
