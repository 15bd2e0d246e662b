"""Derivative jets: a value and its first m time derivatives, as SymPy expressions.

Differentiating closed-form generators again and again swells exponentially
(docs/mathematics.md, the generators). Instead every operation here propagates whole jets with the
Leibniz rule and the chain rule of each function, and every non-trivial
coefficient is given a name by a :class:`Namer`, so both the derivation work and
the emitted code grow polynomially in the order.
"""

from __future__ import annotations

from math import comb
from typing import Mapping, Sequence

import sympy as sp

from ftcgen.errors import Budget

Jet = tuple[sp.Expr, ...]  # (a, a', a'', ..., a^(m))
FUNCTION_COST = 30  # budget units of one function's chain rule (SymPy's diff of f(u)), ~30 coefficients' work


class NotSmooth(Exception):
    """A function with a kink or jump (abs, sign) had to be differentiated."""


class Namer:
    """Gives every non-trivial expression a fresh symbol, once.

    ``defs`` lists ``(symbol, expression)`` in definition order; each expression
    refers only to symbols defined before it (or to inputs). A ``budget`` counts the
    work (1 + operands per coefficient) and stops a derivation that would run away.
    """

    def __init__(self, prefix: str = "w", budget: Budget | None = None) -> None:
        self.prefix = prefix
        self.budget = budget
        self.defs: list[tuple[sp.Symbol, sp.Expr]] = []
        self._known: dict[sp.Expr, sp.Symbol] = {}

    def spend(self, amount: int) -> None:
        if self.budget is not None:
            self.budget.spend(amount)

    def name(self, expr: sp.Expr) -> sp.Expr:
        self.spend(1 + len(expr.args))  # every coefficient passes here: its operands are the work
        if _trivial(expr):
            return expr
        known = self._known.get(expr)
        if known is None:
            known = sp.Symbol(f"{self.prefix}{len(self.defs)}")
            self._known[expr] = known
            self.defs.append((known, expr))
        return known


def _trivial(expr: sp.Expr) -> bool:
    if expr.is_Atom:
        return True
    coeff, rest = expr.as_coeff_Mul()
    return coeff.is_Number and rest.is_Atom


def constant(value: sp.Expr, order: int) -> Jet:
    return (value,) + (sp.Integer(0),) * order


def is_constant(jet: Jet) -> bool:
    return all(c.is_zero is True for c in jet[1:])


class JetEvaluator:
    """Evaluates SymPy expressions on jets, naming coefficients through ``namer``."""

    def __init__(self, namer: Namer) -> None:
        self.namer = namer

    def evaluate(self, expr: sp.Expr, env: Mapping[sp.Symbol, Jet], order: int) -> Jet:
        """The jet of ``expr`` of the given order, where symbols in ``env`` vary with time."""
        self.namer.spend(1)
        if not any(s in env for s in expr.free_symbols):
            return constant(expr, order)
        if expr.is_Symbol:
            return tuple(env[expr][: order + 1])  # type: ignore[index]
        if expr.is_Add:
            parts = [self.evaluate(a, env, order) for a in expr.args]
            return tuple(self.namer.name(sp.Add(*col)) for col in zip(*parts))
        if expr.is_Mul:
            result = self.evaluate(expr.args[0], env, order)
            for factor in expr.args[1:]:
                result = self.mul(result, self.evaluate(factor, env, order))
            return result
        if expr.is_Pow:
            return self.power(expr, env, order)
        if isinstance(expr, sp.Function) and len(expr.args) == 1:
            return self.function(expr, env, order)
        raise NotImplementedError(f"jet of {type(expr).__name__}")

    def mul(self, a: Jet, b: Jet) -> Jet:
        if is_constant(a):
            return tuple(self.namer.name(a[0] * c) for c in b)
        if is_constant(b):
            return tuple(self.namer.name(b[0] * c) for c in a)
        return tuple(
            self.namer.name(sp.Add(*(comb(k, j) * a[j] * b[k - j] for j in range(k + 1))))
            for k in range(len(a))
        )

    def power(self, expr: sp.Pow, env: Mapping[sp.Symbol, Jet], order: int) -> Jet:
        base, exponent = expr.args
        if any(s in env for s in exponent.free_symbols):
            return self.evaluate(sp.exp(exponent * sp.log(base)), env, order)
        return self.const_power(self.evaluate(base, env, order), exponent)

    def const_power(self, a: Jet, p: sp.Expr) -> Jet:
        """b = a^p for a constant p, with every coefficient defined wherever the mathematics is.

        A positive integer p is a product of jets (defined everywhere, also at a_0 = 0).
        Otherwise b' = p a^(p-1) a', with the jet of a^(p-1) one order lower: each
        coefficient is a power a_0^(p-j) that the derivative itself contains, never a
        division by a_0 that a^p does not have (b_k = (...) / a_0 would be 0/0 at a_0 = 0).
        """
        if p.is_Integer and int(p) > 0:
            return self._integer_power(a, int(p))
        value = self.namer.name(a[0] ** p)
        order = len(a) - 1
        if order == 0:
            return (value,)
        h = tuple(self.namer.name(p * c) for c in self.const_power(a[:order], p - 1))
        derivs = [
            self.namer.name(sp.Add(*(comb(k - 1, j) * h[j] * a[k - j] for j in range(k))))
            for k in range(1, order + 1)
        ]
        return (value, *derivs)

    def _integer_power(self, a: Jet, e: int) -> Jet:
        """a^e by repeated products (up to 8), by squaring above."""
        if e <= 8:
            result = a
            for _ in range(e - 1):
                result = self.mul(result, a)
            return result
        half = self._integer_power(a, e // 2)
        square = self.mul(half, half)
        return self.mul(square, a) if e % 2 else square

    def function(self, expr: sp.Function, env: Mapping[sp.Symbol, Jet], order: int) -> Jet:
        """b = f(a): b' = f'(a) a', with the jet of f'(a) one order lower."""
        self.namer.spend(FUNCTION_COST)
        a = self.evaluate(expr.args[0], env, order)
        value = self.namer.name(expr.func(a[0]))
        if order == 0 or is_constant(a):
            return constant(value, order) if is_constant(a) else (value,)
        if expr.func in (sp.Abs, sp.sign):
            raise NotSmooth(f"{expr} is not differentiable where its argument crosses 0")
        u = sp.Dummy("u")
        slope = sp.diff(expr.func(u), u)
        h = self.evaluate(slope, {**env, u: a[:order]}, order - 1)
        derivs = [
            self.namer.name(sp.Add(*(comb(k - 1, j) * h[j] * a[k - j] for j in range(k))))
            for k in range(1, order + 1)
        ]
        return (value, *derivs)


def expand(expr: sp.Expr, defs: Sequence[tuple[sp.Symbol, sp.Expr]]) -> sp.Expr:
    """Substitute the named definitions back: the closed form (for tests and small models)."""
    for symbol, definition in reversed(defs):
        if symbol in expr.free_symbols:
            expr = expr.xreplace({symbol: definition})
    return expr
