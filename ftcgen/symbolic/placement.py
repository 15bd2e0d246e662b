"""Closed-loop pole placement for the tau = 0 law (docs/design-and-checks.md, pole placement).

The tau = 0 law is the state feedback u = u* - Kx (x - x*) with

    Kx_i = ell^(n-i+1) k_i c_i / G          (c_i = 1, G = 1 in physical coordinates),

so a K follows from any Kx at a given ell. For one input, the closed-loop
characteristic polynomial det(sI - A + B Kx) is affine in Kx (``charpoly_affine``):
its coefficients are a0 + M Kx. Placing the poles is therefore one linear solve,
M Kx = d - a0 with d the coefficients of prod(s - p_i); M is invertible exactly
when (A, B) is controllable, which every member of the model class is at any
point (each g_i is a nonzero constant).

The gains are printed into the C, so the solve is exact (rational arithmetic on the
binary values of A, B and the poles) and each gain is rounded once: no digit depends
on the BLAS or LAPACK kernel, the CPU or the hash seed. Controllability is judged on
M equilibrated (rows and columns scaled to unit norm) at 50 digits.
"""

from __future__ import annotations

from typing import Sequence

import mpmath
import numpy as np
import sympy as sp
from numpy.typing import NDArray

from ftcgen.errors import InputError
from ftcgen.model import Coordinates, Model
from ftcgen.symbolic.linearize import admissibility_polynomial, linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.poly import is_hurwitz
from ftcgen.symbolic.weights import nominal_chain_weights

FloatArray = NDArray[np.float64]


def place(A: FloatArray, B: FloatArray, poles: Sequence[complex]) -> FloatArray:
    """The state-feedback row Kx with eig(A - B Kx) = ``poles`` (one input).

    Parameters
    ----------
    A : (n, n) array_like
        State matrix.
    B : (n, 1) array_like
        Input matrix.
    poles : sequence of n complex
        Desired closed-loop poles; complex ones in conjugate pairs.

    Returns
    -------
    Kx : (n,) ndarray
        The gain of u = -Kx x, as ``control.place(A, B, poles)`` gives it, each entry the
        exact solution for the given doubles rounded once.

    Raises
    ------
    ValueError
        If (A, B) is not controllable (the map from Kx to the polynomial is singular or
        numerically so).

    Notes
    -----
    The gains reach the generated C, so no digit may depend on the machine: the solve runs
    in exact rational arithmetic on the binary values of A, B and the poles (no BLAS or
    LAPACK kernel involved), and only the result is rounded.
    """
    return np.array([float(v) for v in exact_feedback(A, B, poles)], dtype=np.float64)


def exact_feedback(A: FloatArray, B: FloatArray, poles: Sequence[complex]) -> list[sp.Rational]:
    """:func:`place` before rounding: the exact rational Kx for the binary values of the inputs."""
    a = sp.Matrix(np.asarray(A, dtype=np.float64).tolist()).applyfunc(_exact)
    b = sp.Matrix(np.asarray(B, dtype=np.float64).reshape(-1, 1).tolist()).applyfunc(_exact)
    n = a.shape[0]
    a0, M = charpoly_affine_exact(a, b)
    desired = _monic_coefficients(poles, n)
    if _badly_conditioned(M):
        raise ValueError("the linearised plant is not controllable from the input")
    Kx = M.LUsolve(sp.Matrix(desired) - a0)
    return [sp.Rational(v) for v in Kx]


def charpoly_affine_exact(a: sp.Matrix, b: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """(a0, M), exact, with coefficient i of s^i in det(sI - a + b F) equal to a0[i] + M[i, :] F."""
    n = a.shape[0]
    F = sp.symbols(f"f0:{n}")
    s = sp.Symbol("s")
    poly = sp.Poly((s * sp.eye(n) - a + b * sp.Matrix([F])).det(method="berkowitz"), s)
    coeffs = [sp.expand(poly.coeff_monomial(s**i)) for i in range(n)]
    zero = {f: 0 for f in F}
    a0 = sp.Matrix([c.xreplace(zero) for c in coeffs])
    M = sp.Matrix([[c.coeff(f) for f in F] for c in coeffs])
    return a0, M


def _exact(value: object) -> sp.Rational:
    return sp.Rational(float(value))  # type: ignore[arg-type]


def _monic_coefficients(poles: Sequence[complex], n: int) -> list[sp.Rational]:
    """Coefficients s^0 .. s^(n-1) of prod(s - p_i), exactly for the binary values of the poles."""
    s = sp.Symbol("s")
    roots = [_exact(complex(p).real) + sp.I * _exact(complex(p).imag) for p in poles]
    poly = sp.Poly(sp.expand(sp.Mul(*[s - r for r in roots])), s)
    return [sp.re(poly.coeff_monomial(s**i)) for i in range(n)]


def _badly_conditioned(M: sp.Matrix) -> bool:
    """Singular, or a condition number above 1e12 once rows and columns are scaled to unit size.

    Decided at 50 digits (mpmath), so the verdict does not depend on the machine either.
    """
    with mpmath.workdps(50):
        m = mpmath.matrix([[mpmath.mpf(sp.Rational(v).p) / sp.Rational(v).q for v in M.row(i)]
                           for i in range(M.rows)])
        rows = [mpmath.norm(m[i, :], 2) for i in range(m.rows)]
        if any(r == 0 for r in rows):
            return True
        for i in range(m.rows):
            m[i, :] = m[i, :] / rows[i]
        cols = [mpmath.norm(m[:, j], 2) for j in range(m.cols)]
        if any(c == 0 for c in cols):
            return True
        for j in range(m.cols):
            m[:, j] = m[:, j] / cols[j]
        try:
            cond = mpmath.mnorm(m, 1) * mpmath.mnorm(mpmath.inverse(m), 1)
        except ZeroDivisionError:
            return True
        return bool(cond > 1e12)


def gains_from_feedback(model: Model, Kx: Sequence[sp.Rational], ell: float) -> tuple[float, ...]:
    """k_i of the model's coordinates that give the state feedback ``Kx`` at ``ell``, each rounded once.

    k_i = Kx_i G / (c_i ell^(n-i+1)), computed exactly from the chain weights as the C holds
    them (doubles) and the exact ``Kx``.
    """
    n = model.n
    c, G = nominal_chain_weights(model)
    ell_q = _exact(ell)
    return tuple(float(sp.Rational(kx) * _exact(G) / (_exact(ci) * ell_q ** (n - i)))
                 for i, (kx, ci) in enumerate(zip(Kx, c)))


def gains_for_closed_loop_poles(model: Model, poles: Sequence[complex], ell: float) -> tuple[float, ...]:
    """K (in the model's coordinates, at ``ell``) whose tau = 0 loop, linearised at check's point, has ``poles``.

    Raises
    ------
    InputError
        ``controller.closed_loop_poles`` when the plant is not controllable there, or
        when that K breaks the Hurwitz rule of the coordinates (docs/design-and-checks.md, pole placement).
    """
    A, B = linearize(model, operating_point(model))
    try:
        Kx = exact_feedback(A, B, poles)
    except ValueError as exc:
        raise InputError("controller.closed_loop_poles", str(exc)) from None
    K = gains_from_feedback(model, Kx, ell)
    if not is_hurwitz(tuple(admissibility_polynomial(model, K, ell))):
        raise InputError("controller.closed_loop_poles", _not_admissible(model, K))
    return K


def _not_admissible(model: Model, K: Sequence[float]) -> str:
    gains = ", ".join(f"{k:.4g}" for k in K)
    if model.controller.coordinates is Coordinates.CHAIN:
        return (f"these poles need K = [{gains}], not Hurwitz: the roots of K are the requested loop's gains over ell, "
                "so no ell helps; the loop is slower than the plant's own dynamics allow: ask for faster poles")
    return (f"these poles need K = [{gains}], whose tau = 0 loop at the origin is not Hurwitz (the rule of physical "
            "coordinates): ask for faster poles, or use chain coordinates")
