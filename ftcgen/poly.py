"""The K polynomial s^n + k_n s^(n-1) + ... + k_1: from poles, and the Routh-Hurwitz test."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def K_from_poles(poles: Sequence[complex]) -> tuple[float, ...]:
    """k1..kn (k1 the constant term) of prod(s - p_i); conjugate pairs give real K."""
    coeffs = np.poly(np.asarray(poles, dtype=np.complex128))  # highest power first, monic
    return tuple(float(c) for c in np.real(coeffs[1:])[::-1])


def is_hurwitz(K: Sequence[float]) -> bool:
    """Strict Routh-Hurwitz test of the monic polynomial with coefficients k1 (s^0) .. kn.

    The same reduction as the generated C: each step needs a positive leading
    pair of coefficients; NaN fails.
    """
    n = len(K)
    a = [1.0, *[float(K[n - i]) for i in range(1, n + 1)]]
    for m in range(n, 0, -1):
        if not a[1] > 0:
            return False
        mu = a[0] / a[1]
        a = [a[i + 1] - (mu * a[i + 2] if i % 2 == 1 and i + 2 <= m else 0.0) for i in range(m)] + a[m:]
    return True
