"""Is a reference y_r(t) usable over the run: y_r .. y_r^(n) finite and real for t in [0, duration]?

Three steps, cheapest first:

* ``abs``/``sign`` of t: a kink or jump, refused.
* At t = 0, truncated power series in floating point (``frontend.taylor``, bounded
  cost). They exist only for an analytic y_r; where they do not (``t**4.5``: a
  non-integer power of something that is 0 at t = 0), the derivatives are decided
  exactly instead: SymPy differentiates (a small expression only) and takes the
  one-sided limit at 0+ of each order up to n. So ``0.2*t**4.5`` for n = 4 is accepted
  (y_r^(4) ~ t^0.5 -> 0) and ``t**3.5`` is refused (y_r^(4) ~ t^-0.5 -> oo).
* On the run, SymPy's ``continuous_domain`` over [0, duration] finds the poles and
  the points where y_r leaves the reals (``tan(t)`` at pi/2, ``1/(t - 1)`` at 1,
  ``sqrt(t - 1)`` before 1) exactly. Where SymPy cannot decide (a ``ConditionSet``),
  or the expression is too large for it, the tick-by-tick check of the derived
  generators (``symbolic.derive.check_generators``) still applies.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Mapping

import sympy as sp
from sympy.calculus.util import continuous_domain

from ftcgen.errors import InputError
from ftcgen.frontend.expr import shown_expr, tree_size
from ftcgen.frontend.taylor import taylor_at_zero
from ftcgen.model import T

MAX_EXACT_NODES = 120  # expressions SymPy differentiates, takes limits of, or solves for poles
MAX_DERIVATIVE_NODES = 2_000  # a derivative larger than this is not decided exactly (refused as today)


def check_reference(expr: sp.Expr, values: Mapping[sp.Symbol, float], n: int, duration: float, path: str) -> None:
    """InputError at ``path`` unless y_r .. y_r^(n) are finite real numbers on [0, ``duration``]."""
    for f in expr.atoms(sp.Abs, sp.sign):
        if T in f.free_symbols:
            raise InputError(path, f"not {n} times differentiable: {shown_expr(f)} has a kink or jump where its argument is 0")
    y = expr.subs(values)
    if y.has(sp.zoo, sp.oo, -sp.oo, sp.nan, sp.I, sp.AccumBounds):
        shown_values = ", ".join(f"{k} = {v:g}" for k, v in values.items() if k in expr.free_symbols)
        raise InputError(path, f"{shown_values} makes {shown_expr(expr)} infinite or not real ({shown_expr(y)})")
    if y.free_symbols - {T}:
        raise InputError(path, f"not {n} times differentiable: a derivative up to order {n} is not finite at t = 0")
    if taylor_at_zero(y, T, n) is None:
        order = _infinite_order_at_zero(y, n)
        if order is not None:
            raise InputError(path, f"not {n} times differentiable: {_what(order)} is not a finite real number at t = 0")
    _check_run(y, duration, path)


def _what(order: int | None) -> str:
    if order is None:
        return "a derivative up to the order needed"
    return "y_r itself" if order == 0 else f"its derivative of order {order}"


@lru_cache(maxsize=256)  # a sweep or Monte Carlo loads the same reference once per run
def _infinite_order_at_zero(y: sp.Expr, n: int) -> int | None:
    """The first order k <= n whose derivative has no finite real limit at t = 0+, or None (all are finite).

    Undecidable within the bounds (a large expression or derivative, or a limit SymPy
    cannot take) counts as not finite at order -1: refused, as before this exact check.
    """
    if tree_size(y, MAX_EXACT_NODES) > MAX_EXACT_NODES:
        return -1
    d = y
    for k in range(n + 1):
        if k:
            d = sp.diff(d, T)
        if tree_size(d, MAX_DERIVATIVE_NODES) > MAX_DERIVATIVE_NODES:
            return -1
        try:
            at0 = sp.limit(d, T, 0, "+")
        except Exception:  # any failure of SymPy's limit: undecided, refused as before
            return -1
        if not (at0.is_finite and at0.is_extended_real):
            return k
    return None


def _check_run(y: sp.Expr, duration: float, path: str) -> None:
    """Refuse a y_r with a pole or a non-real stretch inside [0, duration] (when SymPy can tell exactly)."""
    where = _first_singular_time(y, duration)
    if where is not None:
        raise InputError(path, f"is singular or not real at t = {_time(where)} s, inside the run "
                               f"(simulation.duration = {duration:g} s)")


@lru_cache(maxsize=256)
def _first_singular_time(y: sp.Expr, duration: float) -> sp.Expr | None:
    """The infimum of the points of [0, duration] where y is not continuous and real, or None (none, or undecided)."""
    if tree_size(y, MAX_EXACT_NODES) > MAX_EXACT_NODES or not _tractable(y):
        return None
    run = sp.Interval(0, sp.nsimplify(duration))
    try:
        excluded = sp.Complement(run, continuous_domain(y, T, run))
    except Exception:  # SymPy's solvers fail in many ways; undecided, the tick check remains
        return None
    if excluded.is_empty is not False or excluded.has(sp.ConditionSet):
        return None
    return excluded.inf


def _tractable(y: sp.Expr) -> bool:
    """Whether SymPy finds the singular points of ``y`` quickly: where a pole or a branch can be, the
    argument is a polynomial in t of degree <= 2 (1 inside tan) or sin/cos of a linear one (``tan(t)``, ``1/(t - 1)``,
    ``sqrt(cos(2 t))``). ``tan(exp(t))`` is not: its poles are an infinite family SymPy takes a minute over.
    """
    def simple(arg: sp.Expr, degree: int) -> bool:
        if arg.is_polynomial(T):
            return sp.degree(arg, T) <= degree
        if isinstance(arg, (sp.sin, sp.cos)) or (arg.is_Mul and len(arg.args) == 2 and arg.args[0].is_Number
                                                 and isinstance(arg.args[1], (sp.sin, sp.cos))):
            inner = (arg if isinstance(arg, (sp.sin, sp.cos)) else arg.args[1]).args[0]
            return bool(inner.is_polynomial(T)) and sp.degree(inner, T) <= 1
        return False

    for node in y.atoms(sp.tan, sp.log, sp.Pow):
        if isinstance(node, sp.Pow):
            if node.exp.is_Integer and node.exp >= 0:
                continue
            arg = node.base
        else:
            arg = node.args[0]
        # tan(t**2): SymPy takes seconds over its quadratic family of poles, so tan wants a linear argument
        if T in arg.free_symbols and not simple(arg, 1 if isinstance(node, sp.tan) else 2):
            return False
    return True


def _time(value: sp.Expr) -> str:
    try:
        shown = f"{float(value):.6g}"
    except (TypeError, ValueError):
        return str(value)
    exact = str(value)
    return shown if exact == shown or len(exact) > 20 else f"{exact} = {shown}"
