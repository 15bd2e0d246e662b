"""Taylor coefficients of a reference at t = 0, in floating point, in bounded time.

The law needs y_r and its first n derivatives from t = 0 on. Differentiating the
expression n times with SymPy swells without bound (``sin(sin(sin(sin(sin(t)))))``
with n = 20 runs for minutes); truncated power series do the same check with
O(n^2) float operations per distinct subexpression: a + b, a * b, a / b, a^p, exp,
log, sin, cos, tan, sinh, cosh, tanh and atan each have a recurrence for their
coefficients. The k-th derivative at 0 is k! times coefficient k; :func:`taylor_at_zero`
returns None when one is not a finite real number (``sqrt(t)``, ``log(t)``, ``1/t``).
"""

from __future__ import annotations

import math
from typing import Callable, Mapping

import sympy as sp

from ftcgen.frontend.expr import numeric_value
from ftcgen.model import postorder

Series = list[float]  # c_0..c_n of a(t) = sum c_k t^k


class _NotFinite(Exception):
    pass


def taylor_at_zero(expr: sp.Expr, t: sp.Symbol, n: int) -> Series | None:
    """The coefficients c_0..c_n of ``expr`` (constants substituted, only ``t`` free) at t = 0, or None."""
    memo: dict[sp.Basic, Series] = {}
    try:
        order = postorder(expr)
        for node in order:
            memo[node] = _series(node, [memo[a] for a in node.args], t, n)
        result = memo[expr]
    except (_NotFinite, OverflowError, ValueError, ZeroDivisionError):
        return None
    return result if all(math.isfinite(c) for c in result) else None


def _check(c: float) -> float:
    if not math.isfinite(c):
        raise _NotFinite
    return c


def _const(value: float, n: int) -> Series:
    return [_check(value)] + [0.0] * n


def _mul(a: Series, b: Series) -> Series:
    return [_check(math.fsum(a[j] * b[k - j] for j in range(k + 1))) for k in range(len(a))]


def _div(a: Series, b: Series) -> Series:
    if b[0] == 0:
        raise _NotFinite
    c: Series = []
    for k in range(len(a)):
        c.append(_check((a[k] - math.fsum(b[j] * c[k - j] for j in range(1, k + 1))) / b[0]))
    return c


def _integral_of(rate: Callable[[int], float], value: float, n: int) -> Series:
    """b with b_0 = value and b' given coefficient by coefficient: b_k = rate(k - 1) / k."""
    b = [_check(value)]
    for k in range(1, n + 1):
        b.append(_check(rate(k - 1) / k))
    return b


def _exp(a: Series) -> Series:
    n = len(a) - 1
    b = [_check(math.exp(a[0]))]
    for k in range(1, n + 1):
        b.append(_check(math.fsum(j * a[j] * b[k - j] for j in range(1, k + 1)) / k))
    return b


def _log(a: Series) -> Series:
    if not a[0] > 0:
        raise _NotFinite
    n = len(a) - 1
    b = [math.log(a[0])]
    for k in range(1, n + 1):
        b.append(_check((a[k] - math.fsum(j * b[j] * a[k - j] for j in range(1, k)) / k) / a[0]))
    return b


def _power(a: Series, p: float) -> Series:
    if p == int(p) and 0 <= p <= 64:
        result = [1.0] + [0.0] * (len(a) - 1)
        for _ in range(int(p)):
            result = _mul(result, a)
        return result
    if a[0] == 0:  # a non-integer (or negative) power of something that is 0 at t = 0
        raise _NotFinite
    if a[0] < 0 and p != int(p):
        raise _NotFinite
    n = len(a) - 1
    b = [_check(math.pow(a[0], p))]
    for k in range(1, n + 1):
        b.append(_check(math.fsum(((p + 1) * j - k) * a[j] * b[k - j] for j in range(1, k + 1)) / (k * a[0])))
    return b


def _pair(a: Series, s0: float, c0: float, sign: float) -> tuple[Series, Series]:
    """sin/cos (sign -1) or sinh/cosh (sign +1): s' = c a', c' = sign s a'."""
    n = len(a) - 1
    s, c = [s0], [c0]
    for k in range(1, n + 1):
        s.append(_check(math.fsum(j * a[j] * c[k - j] for j in range(1, k + 1)) / k))
        c.append(_check(sign * math.fsum(j * a[j] * s[k - j] for j in range(1, k + 1)) / k))
    return s, c


def _tan_like(a: Series, b0: float, sign: float) -> Series:
    """tan (sign +1: b' = (1 + b^2) a') or tanh (sign -1: b' = (1 - b^2) a')."""
    n = len(a) - 1
    b = [_check(b0)]
    w = [1.0 + sign * b0 * b0]  # w = 1 +- b^2, coefficient by coefficient
    for k in range(1, n + 1):
        b.append(_check(math.fsum(j * a[j] * w[k - j] for j in range(1, k + 1)) / k))
        w.append(sign * math.fsum(b[i] * b[k - i] for i in range(k + 1)))
    return b


def _atan(a: Series) -> Series:
    q = _mul(a, a)
    q[0] += 1.0
    slope = _div([j * a[j] for j in range(1, len(a))] + [0.0], q)  # a' / (1 + a^2)
    return _integral_of(lambda k: slope[k], math.atan(a[0]), len(a) - 1)


_FUNCTIONS: Mapping[type, Callable[[Series], Series]] = {
    sp.exp: _exp,
    sp.log: _log,
    sp.sin: lambda a: _pair(a, math.sin(a[0]), math.cos(a[0]), -1.0)[0],
    sp.cos: lambda a: _pair(a, math.sin(a[0]), math.cos(a[0]), -1.0)[1],
    sp.sinh: lambda a: _pair(a, math.sinh(a[0]), math.cosh(a[0]), 1.0)[0],
    sp.cosh: lambda a: _pair(a, math.sinh(a[0]), math.cosh(a[0]), 1.0)[1],
    sp.tan: lambda a: _tan_like(a, math.tan(a[0]), 1.0),
    sp.tanh: lambda a: _tan_like(a, math.tanh(a[0]), -1.0),
    sp.atan: _atan,
}


def _series(node: sp.Basic, args: list[Series], t: sp.Symbol, n: int) -> Series:
    if node == t:
        return [0.0, 1.0][: n + 1] + [0.0] * (n - 1)
    if node.is_Number or isinstance(node, sp.NumberSymbol):
        if node.is_real is False or node.is_finite is False:
            raise _NotFinite
        return _const(float(node), n)
    if node.is_Add:
        return [_check(math.fsum(col)) for col in zip(*args)]
    if node.is_Mul:
        result = args[0]
        for factor in args[1:]:
            result = _mul(result, factor)
        return result
    if node.is_Pow:
        base, exponent = args
        if any(exponent[1:]):  # a^b(t) = exp(b log a)
            return _exp(_mul(exponent, _log(base)))
        if exponent[0] == -1:
            return _div(_const(1.0, n), base)
        return _power(base, exponent[0])
    function = _FUNCTIONS.get(type(node))
    if function is not None and len(args) == 1:
        return function(args[0])
    if not any(any(a[1:]) for a in args):  # constant in t (abs, sign of constants): its value
        return _const(numeric_value(node.subs(t, 0)), n)
    raise _NotFinite
