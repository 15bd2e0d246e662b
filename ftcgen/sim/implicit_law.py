"""The implicit law's solve in NumPy, step for step as the C does it (docs/implicit.md).

Written from docs/implicit.md, not from the C: the implicit Euler step of the nominal chain,
z+_i = z_i + h_i z+_(i+1) and z+_n = z_n + h_n v, makes every z+_i = a_i + s_i v with s_i > 0; the
law's terms t_i = k_i sig(z+_i)^p_i solve g_i(t_i) = a_i - s_i sum_j t_j with g_i(t) = sig(t / k_i)^(1 / p_i),
smooth where the forward powers have their cusps. A fixed number of Newton steps on that system
(diagonal plus rank one: O(n) each) from the terms at v = 0, then v = -sum t_i is projected onto
the proven bracket [min(0, -S0), max(0, -S0)], S0 the terms' sum at v = 0.
"""

from __future__ import annotations

import math
from typing import Sequence, Union

import numpy as np

Reals = Union[Sequence[float], np.ndarray]  # a state-sized vector, as the caller has it


def spow(a: float, p: float) -> float:
    """sig(a)^p (sig(0)^p = 0), through NumPy's power of float64."""
    with np.errstate(all="ignore"):
        return float(np.sign(a) * np.abs(np.float64(a)) ** np.float64(p))


def prediction(z: Reals, h: Reals) -> tuple[list[float], list[float]]:
    """(a, s) with z+ = a + s v: a_n = z_n, a_i = z_i + h_i a_(i+1); s_n = h_n, s_i = h_i s_(i+1)."""
    n = len(z)
    a, s = [0.0] * n, [0.0] * n
    a[n - 1], s[n - 1] = float(z[n - 1]), float(h[n - 1])
    for i in range(n - 2, -1, -1):
        a[i] = float(z[i]) + float(h[i]) * a[i + 1]
        s[i] = float(h[i]) * s[i + 1]
    return a, s


def newton(t: list[float], total: float, a: list[float], s: list[float], k: Reals, p: Reals,
           first: bool) -> tuple[list[float], float]:
    """One Newton step on g_i(t_i) - a_i + s_i sum t = 0 (Sherman-Morrison for the rank-one part): (t, sum t).

    ``first``: t is the terms at v = 0, so g_i(t_i) = a_i and no inverse power is needed.
    Summed in the C's order.
    """
    n = len(t)
    num, den = 0.0, 1.0
    res, e = [0.0] * n, [0.0] * n
    with np.errstate(all="ignore"):
        for i in range(n):
            g = a[i] if first else spow(float(np.float64(t[i]) / np.float64(k[i])), 1.0 / float(p[i]))
            res[i] = s[i] * total if first else (g - a[i]) + s[i] * total
            e[i] = float(np.float64(p[i] * t[i]) / np.float64(g)) if g != 0.0 else (float(k[i]) if p[i] == 1.0 else 0.0)  # 1 / g_i'(t_i)
            num += res[i] * e[i]
            den += s[i] * e[i]
        change = float(-np.float64(num) / np.float64(den))
    out, total = [0.0] * n, 0.0
    for i in range(n):
        out[i] = t[i] - (res[i] + s[i] * change) * e[i]
        total += out[i]
    return out, total


def implicit_v(z: Reals, h: Reals, k: Reals, p: Reals, iterations: int) -> float:
    """v of the implicit law for the errors z (z_i = c_i (x_i - x*_i) / ell^(i-1)) and the links h_i = ell step_i."""
    a, s = prediction(z, h)
    t = [float(k[i]) * spow(a[i], float(p[i])) for i in range(len(a))]
    s0 = 0.0
    for ti in t:
        s0 += ti
    if not math.isfinite(s0):
        return -s0  # as the explicit law: the tail of the step classifies it
    total = s0
    for it in range(iterations):
        t, total = newton(t, total, a, s, k, p, it == 0)
    v = -total
    lo, hi = (-s0, 0.0) if s0 > 0.0 else (0.0, -s0)
    return lo if not v >= lo else (hi if v > hi else v)
