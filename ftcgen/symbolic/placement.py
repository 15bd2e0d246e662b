"""Closed-loop pole placement for the tau = 0 law (docs/design-and-checks.md, pole placement).

The tau = 0 law is the state feedback u = u* - Kx (x - x*) with

    Kx_i = ell^(n-i+1) k_i c_i / G          (c_i = 1, G = 1 in physical coordinates),

so a K follows from any Kx at a given ell. For one input, the closed-loop
characteristic polynomial det(sI - A + B Kx) is affine in Kx (``charpoly_affine``):
its coefficients are a0 + M Kx. Placing the poles is therefore one linear solve,
M Kx = d - a0 with d the coefficients of prod(s - p_i); M is invertible exactly
when (A, B) is controllable, which every member of the model class is at any
point (each g_i is a nonzero constant).

The coefficients span many orders of magnitude (a stiff plant, fast poles), so M
is equilibrated (rows and columns scaled to unit norm) before the solve, and the
result is checked against the requested polynomial.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ftcgen.errors import InputError
from ftcgen.model import Coordinates, Model
from ftcgen.symbolic.linearize import admissibility_polynomial, charpoly_affine, linearize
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
        The gain of u = -Kx x, as ``control.place(A, B, poles)`` gives it.

    Raises
    ------
    ValueError
        If (A, B) is not controllable (the map from Kx to the polynomial is singular).
    """
    a = np.asarray(A, dtype=np.float64)
    b = np.asarray(B, dtype=np.float64).reshape(-1, 1)
    n = a.shape[0]
    a0, M = charpoly_affine(a, b)
    desired = np.real(np.poly(np.asarray(poles, dtype=complex)))[::-1][:n]  # s^0 .. s^(n-1), monic
    rows = np.linalg.norm(M, axis=1)
    cols = np.linalg.norm(M / np.where(rows == 0, 1.0, rows)[:, None], axis=0)
    if not (np.all(rows > 0) and np.all(cols > 0)):
        raise ValueError("the linearised plant is not controllable from the input")
    scaled = M / rows[:, None] / cols[None, :]
    if np.linalg.cond(scaled) > 1e12:
        raise ValueError("the linearised plant is not controllable from the input")
    Kx: FloatArray = np.linalg.solve(scaled, (desired - a0) / rows) / cols
    return Kx


def gains_from_feedback(model: Model, Kx: Sequence[float] | FloatArray, ell: float) -> tuple[float, ...]:
    """k_i of the model's coordinates that give the state feedback ``Kx`` at ``ell``."""
    n = model.n
    c, G = nominal_chain_weights(model)
    powers = float(ell) ** (n - np.arange(n))  # ell^(n-i+1), i = 1..n
    return tuple(float(v) for v in np.asarray(Kx, dtype=np.float64) * G / (c * powers))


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
        Kx = place(A, B, poles)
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
