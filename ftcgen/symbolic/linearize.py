"""Linearisation at the origin and the closed-loop characteristic polynomial.

For one input, det(sI - A + B F) is affine in the feedback row F, so its
coefficients are a0 + M F with a0, M computed once here; the C checks
``_set_params`` gains with the same numbers.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sympy as sp

from ftcgen.errors import InputError
from ftcgen.model import Coordinates, Discretisation, Model
from ftcgen.symbolic.values import why_not_c
from ftcgen.symbolic.weights import implicit_steps, nominal_chain_weights


def linearize(model: Model, point: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx, B = df/du at ``point`` = (x_1..x_n, u), the origin by default, nominal parameters.

    A jump (Coulomb friction ``sign(w)``, the slope of ``abs``) has no slope of its own:
    its derivative, SymPy's ``DiracDelta``, is taken as 0, so the friction enters the
    linear loop not at all and acts on the nonlinear one as a bounded disturbance
    (docs/model-values.md). A slope that is still not a finite real number (``sqrt(x)``
    at 0) is refused with one line naming the equation.
    """
    values = model.parameter_values
    xs = model.state_symbols
    u = model.input_symbol
    where = [0.0] * (model.n + 1) if point is None else list(point)
    at_origin = {s: sp.Float(v) for s, v in zip([*xs, u], where)}
    f = sp.Matrix(model.dynamics).xreplace(values)
    J = f.jacobian([*xs, u])
    if J.has(sp.DiracDelta):
        J = J.replace(sp.DiracDelta, lambda *args: sp.Integer(0))
    J = J.xreplace(at_origin)
    try:
        M = np.array(J.evalf(), dtype=np.float64)
    except TypeError:  # complex, zoo, or an unevaluated object: named below
        M = np.full((model.n, model.n + 1), np.nan)
    if not np.isfinite(M).all():
        _refuse_slope(model, J, where)
    return M[:, : model.n], M[:, model.n :]


def _refuse_slope(model: Model, J: sp.Matrix, where: Sequence[float]) -> None:
    """InputError naming the first equation whose slope at ``where`` is not a finite real number."""
    names = [*model.states, model.input]
    at = ", ".join(f"{s} = {v:g}" for s, v in zip(names, where))
    for (i, j), slope in np.ndenumerate(np.array(J.tolist(), dtype=object)):
        why = why_not_c(slope)
        if why is None:
            try:
                why = None if np.isfinite(float(slope)) else "not finite in double"
            except (TypeError, ValueError):
                why = "not a real number"
        if why is not None:
            raise InputError(f"dynamics.{model.states[i]}", f"cannot be linearised at ({at}): its slope in {names[j]} "
                                                            f"is {why} there")
    raise InputError("dynamics", f"cannot be linearised at ({at}): a slope is not a finite real number there")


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


def implicit_gains(model: Model, K: Sequence[float], ell: float) -> np.ndarray:
    """The K of the explicit law that equals the implicit law at tau = 0 (docs/implicit.md).

    At tau = 0 every term is linear, so the solve is exact: with z+ = M z + s v (M_ij the product
    h_i .. h_(j-1) for j >= i, s_i = h_i .. h_n, h_i = ell steps_i), v = -sum k_i z+_i gives
    v = -(k^T M z) / (1 + k . s), the explicit law with k_j' = (sum_(i<=j) k_i M_ij) / (1 + k . s).
    """
    k = np.asarray(K, dtype=np.float64)
    h = ell * implicit_steps(model)
    n = len(k)
    M = np.zeros((n, n))
    for i in range(n):
        M[i, i] = 1.0
        for j in range(i + 1, n):
            M[i, j] = M[i, j - 1] * h[j - 1]
    s = np.array([np.prod(h[i:]) for i in range(n)])
    return (k @ M) / (1.0 + k @ s)


def law_row(model: Model, K: Sequence[float], ell: float) -> np.ndarray:
    """F of u = u* - F (x - x*) of the tau = 0 law as the C computes it: :func:`feedback_row`, or with
    ``discretisation: implicit`` the row of its (then linear, exactly solved) implicit step, so that the
    linear checks describe the loop that runs. (The acceptance rule keeps :func:`feedback_row`: it is
    the C's ``_set_params`` test of K.)"""
    if model.controller.discretisation is Discretisation.IMPLICIT:
        return feedback_row(model, [float(k) for k in implicit_gains(model, K, ell)], ell)
    return feedback_row(model, K, ell)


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
