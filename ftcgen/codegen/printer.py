"""The one place C text is printed from numbers and SymPy trees.

:class:`ScalarCPrinter` is SymPy's C99 printer configured for ``double`` or
``float``: every literal is a real literal of the chosen type (``0.5`` or
``0.5f``), every math call uses the matching variant (``pow``/``powf``), small
integer powers become multiplications, and symbols print through an explicit
table so no name from the YAML reaches the C. :class:`ExactPrinter` prints a
folded tree as lambdify's Python evaluates it (the true plant's exact variant).
:func:`real_literal` and :func:`hex_literal` are the two literal forms (shortest
round-trip decimal, exact hexadecimal); :func:`statements` turns a
:class:`~ftcgen.symbolic.schedule.Schedule` into C statements.
"""

from __future__ import annotations

import math
import struct
from typing import Any, Mapping, Sequence

import mpmath
import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from ftcgen.model import Scalar
from ftcgen.symbolic.acceptance import c_value, fits
from ftcgen.symbolic.schedule import Schedule

MAX_MULTIPLY_POWER = 4
_MANTISSA_BITS = {Scalar.DOUBLE: 53, Scalar.FLOAT: 24}
_EXACT_DIGITS = 60  # decimal digits an exact constant is evaluated to before its one rounding


def _suffix(scalar: Scalar) -> str:
    return "f" if scalar is Scalar.FLOAT else ""


class LiteralRangeError(ValueError):
    """A constant that the scalar type cannot hold: non-finite, overflowing, or flushed/subnormal."""

    def __init__(self, value: float, scalar: Scalar) -> None:
        self.value = value
        self.scalar = scalar
        super().__init__(f"the constant {value!r} does not fit {scalar.value}")


def real_literal(value: float, scalar: Scalar) -> str:
    """The shortest decimal literal of ``value`` rounded once to the type (what the C then holds).

    A value the type cannot hold (non-finite, overflowing, or nonzero below the normal
    range, where a flush-to-zero build would read 0) raises :class:`LiteralRangeError`.
    """
    v = float(value)
    if not fits(v, scalar):
        raise LiteralRangeError(v, scalar)
    text = repr(v) if scalar is Scalar.DOUBLE else float32_text(float(c_value(v, scalar)))
    if "." not in text and "e" not in text:
        text += ".0"
    return text + _suffix(scalar)


def _binary32(v: float) -> float:
    """``v`` rounded to nearest binary32 and back (struct: no NumPy, so no NumPy version in the digits)."""
    return float(struct.unpack("<f", struct.pack("<f", v))[0])


def float32_text(v: float) -> str:
    """The shortest decimal that reads back as the binary32 ``v``, in one fixed layout.

    The digits are the fewest (1 to 9) whose correctly rounded decimal reads back as ``v``;
    with several of that length, the nearest (``%e`` rounds the exact value). The layout is
    positional for 1e-4 <= |v| < 1e6 and scientific otherwise, with a signed exponent of at
    least two digits (``1.5909091e+10``, ``1e-04``). It is the layout NumPy 2 prints a
    float32 in, written here so that no NumPy version (1.24 prints ``15909091000.0``)
    changes an emitted byte.
    """
    if v == 0.0:
        return "-0.0" if math.copysign(1.0, v) < 0 else "0.0"
    p = next(p for p in range(1, 10) if _binary32(float(f"{v:.{p - 1}e}")) == v)
    mantissa, exponent = f"{abs(v):.{p - 1}e}".split("e")
    digits, e = mantissa.replace(".", ""), int(exponent)
    sign = "-" if v < 0 else ""
    if not 1e-4 <= abs(v) < 1e6:
        rest = f".{digits[1:]}" if len(digits) > 1 else ""
        return f"{sign}{digits[0]}{rest}e{'-' if e < 0 else '+'}{abs(e):02d}"
    if e < 0:
        return f"{sign}0.{'0' * (-e - 1)}{digits}"
    whole, frac = digits[: e + 1].ljust(e + 1, "0"), digits[e + 1:]
    return f"{sign}{whole}.{frac or '0'}"


class NotCError(ValueError):
    """A SymPy object with no C99 form (an unknown function, an unevaluated special value)."""


def rounded_once(expr: sp.Expr, scalar: Scalar) -> float:
    """An exact constant (``pi``, ``E``, ``EulerGamma``, ``1/3``) rounded once, to nearest, to the type.

    Evaluated to :data:`_EXACT_DIGITS` digits by SymPy/mpmath, then rounded to the type's
    mantissa in one step: a float literal is never a double rounded again. The result is
    exactly a double, so printing it through :func:`real_literal` changes nothing.
    """
    value = sp.Float(sp.N(expr, _EXACT_DIGITS), _EXACT_DIGITS) if sp.N(expr, _EXACT_DIGITS).is_Number else None
    if value is None or not value.is_finite:
        raise NotCError(f"{expr} is not a finite real constant")
    with mpmath.workprec(_MANTISSA_BITS[scalar]):
        return float(+mpmath.mpf(value._mpf_))


def hex_literal(value: float, scalar: Scalar) -> str:
    """An exact hexadecimal real literal of ``value``; GCC builtins for infinities and NaN (any payload)."""
    suffix = _suffix(scalar)
    v = float(value)
    if math.isnan(v):
        text = f'__builtin_nan{suffix}("")'
    elif math.isinf(v):
        text = f"__builtin_inf{suffix}()"
    else:
        mantissa, exponent = v.hex().split("p")
        return mantissa.rstrip("0").rstrip(".") + "p" + exponent + suffix
    return ("-" if math.copysign(1.0, v) < 0 else "") + text


class ScalarCPrinter(C99CodePrinter):
    """C99 printer for one scalar type with a fixed symbol-to-C table."""

    def __init__(self, scalar: Scalar, names: Mapping[sp.Symbol, str]) -> None:
        alias = float32 if scalar is Scalar.FLOAT else float64
        # math_macros {}: SymPy would print pi, E, sqrt(2), log(2), ... as M_PI, M_E, M_SQRT2, M_LN2, which
        # POSIX defines and C99 does not; they print as literals (NumberSymbol) or as the calls they are.
        super().__init__({"type_aliases": {real: alias}, "strict": False, "math_macros": {}})
        self.scalar = scalar
        self.names = dict(names)

    def literal(self, value: float) -> str:
        """:func:`real_literal` of ``value`` in the printer's type."""
        return real_literal(value, self.scalar)

    def func(self, name: str) -> str:
        return name + _suffix(self.scalar)

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        try:
            return self.names[expr]
        except KeyError:
            raise KeyError(f"symbol {expr} has no C name") from None

    def _print_Float(self, expr: sp.Float) -> str:
        return self.literal(float(expr))

    def _print_Integer(self, expr: sp.Integer) -> str:
        return self.literal(rounded_once(expr, self.scalar))

    def _print_Rational(self, expr: sp.Rational) -> str:
        return self.literal(rounded_once(expr, self.scalar))

    def _print_NumberSymbol(self, expr: sp.NumberSymbol) -> str:  # pi, E, EulerGamma, GoldenRatio, Catalan, ...
        return self.literal(rounded_once(expr, self.scalar))

    def _print_ImaginaryUnit(self, expr: Any) -> str:
        raise NotCError("the imaginary unit I has no C99 real form")

    def _print_not_supported(self, expr: Any) -> str:
        raise NotCError(f"{expr} has no C99 form")

    # SymPy binds these to its own _print_not_supported (a comment in the C) or to macros
    # (HUGE_VAL, NAN): none is a value the generated C may compute with.
    _print_ComplexInfinity = _print_not_supported
    _print_AccumulationBounds = _print_not_supported
    _print_Infinity = _print_not_supported
    _print_NegativeInfinity = _print_not_supported
    _print_NaN = _print_not_supported
    _print_Basic = _print_not_supported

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


class ExactPrinter(ScalarCPrinter):
    """Print a folded tree as lambdify's Python evaluates it: Floats as slots s[j], powers as ``pow``.

    Mirrors ``PythonCodePrinter`` where it differs from the C printer (powers,
    sign); Add and Mul printing is SymPy's shared code, so the operands, and the
    Float literals, come in the same order as in lambdify's text. ``slots``
    collects the value of each Float in print order. Always ``double``.
    """

    def __init__(self, names: Mapping[sp.Symbol, str]) -> None:
        super().__init__(Scalar.DOUBLE, names)
        self.slots: list[float] = []

    def _slot(self, value: float) -> str:
        self.slots.append(value)
        return f"s[{len(self.slots) - 1}]"

    def _print_Float(self, expr: sp.Float) -> str:
        return self._slot(float(expr))

    def _print_Pow(self, expr: sp.Pow) -> str:  # PythonCodePrinter._hprint_Pow, rational=False
        prec = precedence(expr)
        if expr.exp == sp.S.Half:
            return f"sqrt({self._print(expr.base)})"
        if expr.is_commutative:
            if -expr.exp is sp.S.Half:
                return f"1.0/sqrt({self._print(expr.base)})"
            if expr.exp is sp.S.NegativeOne:
                return f"1.0/{self.parenthesize(expr.base, prec, strict=False)}"
        return f"pow({self._print(expr.base)}, {self._print(expr.exp)})"  # Python's ** on floats is libm pow

    def _print_sign(self, expr: Any) -> str:  # Python: (0.0 if e == 0 else copysign(1, e)), e printed twice
        zero = self._slot(0.0)
        first, second = self._print(expr.args[0]), self._print(expr.args[0])
        return f"(({first}) == 0.0 ? {zero} : copysign(1.0, {second}))"


def statements(sched: Schedule, printer: ScalarCPrinter, targets: Sequence[str], ctype: str) -> tuple[str, ...]:
    """``const <ctype> tK = ...;`` for each assignment of ``sched``, then ``<target> = ...;`` for each output.

    Each assigned symbol is entered in ``printer.names`` as ``tK``, so later
    statements (and later uses of the printer) refer to it by that name.
    """
    lines = []
    for i, (sym, expr) in enumerate(sched.assignments):
        printer.names[sym] = f"t{i}"
        lines.append(f"const {ctype} t{i} = {printer.doprint(expr)};")
    lines += [f"{target} = {printer.doprint(expr)};" for target, expr in zip(targets, sched.outputs)]
    return tuple(lines)
