"""The K polynomial s^n + k_n s^(n-1) + ... + k_1: from poles, and the Routh-Hurwitz test.

NumPy only, so that parsing a model needs no SciPy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def K_from_poles(poles: ArrayLike) -> FloatArray:
    """Gains K of the monic polynomial with the given roots.

    ``prod(s - p_i) = s^n + k_n s^(n-1) + ... + k_2 s + k_1``.

    Parameters
    ----------
    poles : (n,) array_like of real or complex
        Roots; complex ones must come in conjugate pairs.

    Returns
    -------
    K : (n,) ndarray
        ``[k1, ..., kn]``, k1 the constant term.

    Examples
    --------
    >>> K_from_poles([-1, -1, -1, -1]).tolist()
    [1.0, 4.0, 6.0, 4.0]
    """
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size == 0 or not np.all(np.isfinite(p)):
        raise ValueError("poles must be a non-empty list of finite numbers")
    c = np.poly(p).astype(complex)  # descending: [1, k_n, ..., k_1]
    if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
        raise ValueError("complex poles must come in conjugate pairs")
    out: FloatArray = np.ascontiguousarray(c.real[:0:-1])
    return out


def is_hurwitz(K: ArrayLike) -> bool:
    """Strict Routh-Hurwitz test of ``s^n + k_n s^(n-1) + ... + k_1``.

    Parameters
    ----------
    K : (n,) array_like
        ``[k1, ..., kn]``, k1 the constant term.

    Returns
    -------
    ok : bool
        True iff every root has a strictly negative real part. Marginal
        polynomials (a zero in the first column of the Routh array, e.g.
        roots on the imaginary axis) and non-finite entries give False.
    """
    k = np.asarray(K, dtype=float).ravel()
    if k.size == 0 or not np.all(np.isfinite(k)):
        return False
    a = np.concatenate([[1.0], k[::-1]])  # descending powers
    if np.any(a <= 0):  # necessary condition; also rules out zero coefficients
        return False
    width = (a.size + 1) // 2
    row0 = np.zeros(width + 1)
    row1 = np.zeros(width + 1)
    row0[: a[0::2].size] = a[0::2]
    row1[: a[1::2].size] = a[1::2]
    for _ in range(k.size - 1):  # rows s^(n-2) .. s^0
        if row1[0] <= 0:
            return False
        nxt = np.zeros(width + 1)
        nxt[:-1] = (row1[0] * row0[1:] - row0[0] * row1[1:]) / row1[0]
        row0, row1 = row1, nxt
    return bool(row1[0] > 0)
