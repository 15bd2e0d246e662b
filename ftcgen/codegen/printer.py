"""SymPy's C99 printer, configured for ``double`` or ``float``.

Every literal is printed as a real literal of the chosen type (``0.5`` or
``0.5f``), every math call uses the matching variant (``pow``/``powf``), small
integer powers become multiplications, and symbols print through an explicit
table so no name from the YAML reaches the C.
"""

from __future__ import annotations

from typing import Any, Mapping

import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from ftcgen.model import Scalar

MAX_MULTIPLY_POWER = 4


class ScalarCPrinter(C99CodePrinter):
    """C99 printer for one scalar type with a fixed symbol-to-C table."""

    def __init__(self, scalar: Scalar, names: Mapping[sp.Symbol, str]) -> None:
        alias = float32 if scalar is Scalar.FLOAT else float64
        super().__init__({"type_aliases": {real: alias}, "strict": False})
        self.scalar = scalar
        self.names = dict(names)
        self.suffix = "f" if scalar is Scalar.FLOAT else ""

    def literal(self, value: float) -> str:
        """A real literal that round-trips ``value`` (as a double, then to the type)."""
        text = repr(float(value))
        if "inf" in text or "nan" in text:
            raise ValueError(f"non-finite literal {value!r}")
        if "." not in text and "e" not in text:
            text += ".0"
        return text + self.suffix

    def func(self, name: str) -> str:
        return name + self.suffix

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        try:
            return self.names[expr]
        except KeyError:
            raise KeyError(f"symbol {expr} has no C name") from None

    def _print_Float(self, expr: sp.Float) -> str:
        return self.literal(float(expr))

    def _print_Integer(self, expr: sp.Integer) -> str:
        return self.literal(float(expr))

    def _print_Rational(self, expr: sp.Rational) -> str:
        return self.literal(float(expr))

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exponent = expr.args
        b = self.parenthesize(base, precedence(expr))
        if exponent.is_Integer and 0 < abs(int(exponent)) <= MAX_MULTIPLY_POWER:
            product = "*".join([b] * abs(int(exponent)))
            if int(exponent) > 0:
                return product if int(exponent) == 1 else f"({product})"
            return f"{self.literal(1.0)}/({product})"
        if exponent == sp.Rational(1, 2):
            return f"{self.func('sqrt')}({self._print(base)})"
        if exponent == sp.Rational(-1, 2):
            return f"{self.literal(1.0)}/{self.func('sqrt')}({self._print(base)})"
        return f"{self.func('pow')}({self._print(base)}, {self._print(exponent)})"

    def _print_sign(self, expr: sp.sign) -> str:
        a = self._print(expr.args[0])
        one, zero = self.literal(1.0), self.literal(0.0)
        return f"(({a}) > {zero} ? {one} : (({a}) < {zero} ? -{one} : {zero}))"

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"{self.func('fabs')}({self._print(expr.args[0])})"

    def doprint(self, expr: Any, assign_to: Any = None) -> str:
        return str(super().doprint(expr, assign_to))
