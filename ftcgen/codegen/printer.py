"""The one place C text is printed from numbers and SymPy trees.

:class:`ScalarCPrinter` is SymPy's C99 printer configured for ``double`` or
``float``: every literal is a real literal of the chosen type (``0.5`` or
``0.5f``), every math call uses the matching variant (``pow``/``powf``), small
integer powers become multiplications, and symbols print through an explicit
table so no name from the YAML reaches the C. :class:`ExactPrinter` prints a
folded tree as lambdify's Python evaluates it (the true plant's exact variant).
:func:`real_literal` and :func:`hex_literal` are the two literal forms (shortest
round-trip decimal, exact hexadecimal).

The lowering describes C statements as small typed nodes (:class:`Assign`,
:class:`Declare`, :class:`If`, :class:`For`, :class:`Function`, ...) and the printers
write them (:meth:`StatementPrinter.lines`): no other module formats a ``;``, a block
brace or a comment delimiter (``tests/codegen/test_one_printer.py``).
:func:`schedule_nodes` turns a :class:`~ftcgen.symbolic.schedule.Schedule` into nodes.
:class:`LaneCalls` prints the plant twin's lane form, taking every libm call out of the
SymPy tree as it prints it (``lane_form`` orders the result into loops).
"""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass
from typing import Any, Mapping, Sequence, Union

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


# ------------------------------------------------------------------ statements
#
# The lowering builds C statements as these nodes; ScalarCPrinter.lines writes them, so
# every ``;``, brace, indent and comment delimiter of the emitted code comes from here.
# An expression is a SymPy tree (printed in the printer's type, through its name table)
# or a C expression the lowering composed from names, casts and integer operations.

CExpr = Union[str, sp.Basic]
INDENT = "    "


def comment_text(line: str) -> str:
    """User text made safe inside a C comment (and the ``#`` comments of the build snippets).

    Printable ASCII only: other characters are written ``<U+00E9>`` (a source character
    set the C standard does not promise, and no ``?`` that could pair up); nothing can
    close or open a comment (``*/``, ``/*``), continue the line (``\\``) or form a
    trigraph (``??/`` is a backslash under ``-trigraphs``; ``-Wtrigraphs`` warns on every
    one), so a description compiles under every strict flag set.
    """
    safe = "".join(ch if 32 <= ord(ch) < 127 else f"<U+{ord(ch):04X}>" for ch in line)
    safe = safe.replace("\\", "/").replace("*/", "* /").replace("/*", "/ *")
    return re.sub(r"\?(?=\?)", "? ", safe)  # no two question marks in a row: no trigraph


@dataclass(frozen=True, kw_only=True)
class _Commented:
    """A node that may end in a comment (``/* comment */`` after it, or above a function)."""

    comment: str = ""


@dataclass(frozen=True)
class Assign(_Commented):
    """``target op value;`` (op ``=``, ``+=``, ``-=``, ``|=``)."""

    target: str
    value: CExpr
    op: str = "="


@dataclass(frozen=True)
class Declare(_Commented):
    """``[const] ctype d1, d2 [= value];``; each declarator may carry its array bounds."""

    ctype: str
    names: tuple[str, ...]
    value: CExpr | None = None
    const: bool = False
    align: int = 0  # the statement padded to this width before its comment (aligned members)
    inits: tuple[CExpr, ...] = ()  # one initializer per name (several declarators), instead of value


@dataclass(frozen=True)
class Eval(_Commented):
    """An expression evaluated for its effect: a call, or ``(void)x`` for an unused one."""

    expr: str
    align: int = 0


@dataclass(frozen=True)
class Return(_Commented):
    """``return value;``."""

    value: CExpr


@dataclass(frozen=True)
class If(_Commented):
    """``if (cond) { body } [else { orelse }]``; ``inline`` writes a one-statement body on one line."""

    cond: CExpr
    body: tuple["Stmt", ...]
    orelse: tuple["Stmt", ...] | None = None
    inline: bool = False


@dataclass(frozen=True)
class For(_Commented):
    """``for (var = start; var < stop; ++var) { body }`` (``<=`` when inclusive)."""

    var: str
    start: CExpr
    stop: CExpr
    body: tuple["Stmt", ...]
    inclusive: bool = False


@dataclass(frozen=True)
class Block:
    """``{ body }``: a scope for local declarations."""

    body: tuple["Stmt", ...]


@dataclass(frozen=True)
class Comment:
    """A comment on its own; several lines make one ``/* ... * ... */`` comment."""

    lines: tuple[str, ...]


@dataclass(frozen=True)
class Function(_Commented):
    """A function: its comment, signature line(s) and body; without a body, its declaration ``signature;``."""

    signature: str
    body: tuple["Stmt", ...] | None = None


@dataclass(frozen=True)
class Define(_Commented):
    """``#define name value /* comment */``."""

    name: str
    value: str


@dataclass(frozen=True)
class Struct:
    """``typedef struct { members } name;``."""

    name: str
    members: tuple["Stmt", ...]


@dataclass(frozen=True)
class Table:
    """``static const ctype name[len(rows)][width] = { {a, b}, ... };``."""

    ctype: str
    name: str
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Blank:
    """An empty line between declarations."""

Stmt = Union[Assign, Declare, Eval, Return, If, For, Block, Comment, Function, Define, Struct, Table, Blank]


def _trailing(text: str, comment: str, align: int = 0) -> str:
    return f"{text.ljust(align)} /* {comment_text(comment)} */" if comment else text


def _comment_lines(lines: Sequence[str]) -> list[str]:
    safe = [comment_text(line) for line in lines]
    if len(safe) == 1:
        return [f"/* {safe[0]} */"]
    return [f"/* {safe[0]}", *(f" * {line}" for line in safe[1:-1]), f" * {safe[-1]} */"]


class StatementPrinter:
    """Writes :data:`Stmt` nodes as C lines; expressions go through :meth:`expr`."""

    def expr(self, value: CExpr) -> str:
        return value if isinstance(value, str) else self.doprint(value)

    def doprint(self, expr: Any, assign_to: Any = None) -> str:
        raise NotImplementedError

    @staticmethod
    def initializer(items: Sequence[str]) -> str:
        """``{ a, b, ... }``: the initializer of a one-dimensional array (a Declare's value)."""
        return "{ " + ", ".join(items) + " }"

    def lines(self, nodes: Sequence[Stmt]) -> tuple[str, ...]:
        """The C lines of ``nodes``, at the outermost indent (the templates indent them further)."""
        return tuple(line for node in nodes for line in self.stmt(node))

    def _indented(self, nodes: Sequence[Stmt]) -> list[str]:
        return [INDENT + line if line else line for line in self.lines(nodes)]

    def _braced(self, head: str, body: Sequence[Stmt], comment: str = "") -> list[str]:
        return [_trailing(head + " {", comment), *self._indented(body), "}"]

    def stmt(self, node: Stmt) -> list[str]:  # noqa: C901 - one branch per node kind
        if isinstance(node, Assign):
            return [_trailing(f"{node.target} {node.op} {self.expr(node.value)};", node.comment)]
        if isinstance(node, Declare):
            names = [f"{n} = {self.expr(v)}" for n, v in zip(node.names, node.inits)] if node.inits else node.names
            head = ("const " if node.const else "") + f"{node.ctype} {', '.join(names)}"
            init = "" if node.value is None else f" = {self.expr(node.value)}"
            return [_trailing(f"{head}{init};", node.comment, node.align)]
        if isinstance(node, Eval):
            return [_trailing(f"{node.expr};", node.comment, node.align)]
        if isinstance(node, Return):
            return [_trailing(f"return {self.expr(node.value)};", node.comment)]
        if isinstance(node, If):
            return self._if(node)
        if isinstance(node, For):
            cmp = "<=" if node.inclusive else "<"
            head = f"for ({node.var} = {self.expr(node.start)}; {node.var} {cmp} {self.expr(node.stop)}; ++{node.var})"
            return self._braced(head, node.body, node.comment)
        if isinstance(node, Block):
            return ["{", *self._indented(node.body), "}"]
        if isinstance(node, Comment):
            return _comment_lines(node.lines)
        return self._declaration(node)

    def _if(self, node: If) -> list[str]:
        head = f"if ({self.expr(node.cond)})"
        if node.inline:
            (only,) = self.lines(node.body)
            return [f"{head} {{ {only} }}"]
        out = self._braced(head, node.body, node.comment)
        if node.orelse is not None:
            out[-1:] = ["} else {", *self._indented(node.orelse), "}"]
        return out

    def _declaration(self, node: Stmt) -> list[str]:
        if isinstance(node, Function):
            above = _comment_lines([node.comment]) if node.comment else []
            if node.body is None:
                return [*above, *f"{node.signature};".split("\n")]
            return [*above, node.signature, "{", *self._indented(node.body), "}"]
        if isinstance(node, Define):
            return [_trailing(f"#define {node.name} {node.value}", node.comment)]
        if isinstance(node, Struct):
            return ["typedef struct {", *self._indented(node.members), f"}} {node.name};"]
        if isinstance(node, Table):
            width = len(node.rows[0]) if node.rows else 0
            return [f"static const {node.ctype} {node.name}[{len(node.rows)}][{width}] = {{",
                    *(INDENT + "{" + ", ".join(row) + "}," for row in node.rows), "};"]
        if isinstance(node, Blank):
            return [""]
        raise TypeError(f"not a C statement node: {node!r}")


class ScalarCPrinter(C99CodePrinter, StatementPrinter):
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

    def call(self, function: str, args: Sequence[sp.Basic]) -> str:
        """``function(args)``: every libm call of an expression is printed here (see :class:`LanePrinter`)."""
        return f"{function}({', '.join(self._print(a) for a in args)})"

    def _print_math_func(self, expr: Any, nest: bool = False, known: Any = None) -> str:
        name = self.known_functions.get(type(expr).__name__) if known is None else known
        if nest or not isinstance(name, str):
            return str(super()._print_math_func(expr, nest=nest, known=known))
        suffix = self._get_func_suffix(real) if self._ns + name in self._prec_funcs else ""
        return self.call(f"{self._ns}{name}{suffix}", expr.args)

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exponent = expr.args
        b = self.parenthesize(base, precedence(expr))
        if exponent.is_Integer and 0 < abs(int(exponent)) <= MAX_MULTIPLY_POWER:
            product = "*".join([b] * abs(int(exponent)))
            if int(exponent) > 0:
                return product if int(exponent) == 1 else f"({product})"
            return f"{self.literal(1.0)}/({product})"
        if exponent == sp.Rational(1, 2):
            return self.call(self.func('sqrt'), [base])
        if exponent == sp.Rational(-1, 2):
            return f"{self.literal(1.0)}/{self.call(self.func('sqrt'), [base])}"
        return self.call(self.func('pow'), [base, exponent])

    def _print_sign(self, expr: sp.sign) -> str:
        a = self._print(expr.args[0])
        one, zero = self.literal(1.0), self.literal(0.0)
        return f"(({a}) > {zero} ? {one} : (({a}) < {zero} ? -{one} : {zero}))"

    def _print_Abs(self, expr: sp.Abs) -> str:
        return self.call(self.func('fabs'), expr.args)

    def doprint(self, expr: Any, assign_to: Any = None) -> str:
        return str(super().doprint(expr, assign_to))



# C99CodePrinter binds each libm function's printer to its own _print_math_func; these route
# them through ScalarCPrinter.call, so a lane printer sees every call as a call, not as text.
for _name in ("exp exp2 expm1 log log10 log2 log1p Cbrt hypot fma loggamma sin cos tan asin acos atan atan2 "
              "sinh cosh tanh asinh acosh atanh erf erfc gamma ceiling floor").split():
    if f"_print_{_name}" not in ScalarCPrinter.__dict__:
        setattr(ScalarCPrinter, f"_print_{_name}", ScalarCPrinter._print_math_func)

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
            return self.call("sqrt", [expr.base])
        if expr.is_commutative:
            if -expr.exp is sp.S.Half:
                return f"1.0/{self.call('sqrt', [expr.base])}"
            if expr.exp is sp.S.NegativeOne:
                return f"1.0/{self.parenthesize(expr.base, prec, strict=False)}"
        return self.call("pow", [expr.base, expr.exp])  # Python's ** on floats is libm pow

    def _print_sign(self, expr: Any) -> str:  # Python: (0.0 if e == 0 else copysign(1, e)), e printed twice
        zero = self._slot(0.0)
        first, second = self._print(expr.args[0]), self._print(expr.args[0])
        return f"(({first}) == 0.0 ? {zero} : copysign(1.0, {second}))"


INLINE_CALLS = frozenset({"fabs", "copysign"})  # compiled to bit operations: they stay in the loop


@dataclass(frozen=True, order=True)
class Temp:
    """A per-lane temporary: ``t<k>`` (a scheduled subexpression), ``fc<k>`` (call k's result),
    ``fa<k>_<i>`` (its argument i)."""

    prefix: str
    k: int
    i: int = 0

    @property
    def name(self) -> str:
        return f"{self.prefix}{self.k}_{self.i}" if self.prefix == "fa" else f"{self.prefix}{self.k}"


@dataclass(frozen=True)
class LaneItem:
    """One assignment of a lane block: ``target = rhs`` for every lane, a libm call (``call``) or not."""

    call: bool
    target: str  # e.g. "fc0[l]", "t3[l]", "dx->v[1][l]"
    rhs: str
    reads: frozenset[Temp]
    writes: Temp | None = None
    pad: str = ""  # call items: what a lane without a run stores instead (the first argument)


class LaneCalls(StatementPrinter):
    """Mixin of a :class:`ScalarCPrinter` (or :class:`ExactPrinter`) whose names are lane-indexed.

    Printing an expression through :meth:`assign` takes every libm call out of it, innermost
    first in print order, into its own :class:`LaneItem`, an argument that is not a single
    load or literal into a temporary of its own; the call's place then reads ``fc<k>[l]``.
    Which temporaries an item reads is recorded as its expression is printed.
    """

    names: dict[sp.Symbol, str]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.temps: dict[sp.Symbol, Temp] = {}
        self.items: list[LaneItem] = []
        self._reads: list[set[Temp]] = []
        self._results: set[str] = set()
        self._calls = 0

    def temp(self, sym: sp.Symbol, k: int) -> Temp:
        """Enter ``sym`` as the scheduled temporary ``t<k>[l]``."""
        self.temps[sym] = Temp("t", k)
        self.names[sym] = f"t{k}[l]"
        return self.temps[sym]

    def _printed(self, expr: Any) -> tuple[str, set[Temp]]:
        self._reads.append(set())
        text = self._print(expr)  # type: ignore[attr-defined]
        return text, self._reads.pop()

    def assign(self, target: str, expr: sp.Basic, writes: Temp | None = None) -> None:
        """Append the items of ``target = expr``: its calls' items, then its own."""
        self._reads.append(set())
        rhs = self.doprint(expr)
        self.items.append(LaneItem(False, target, rhs, frozenset(self._reads.pop()), writes))

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr in self.temps and self._reads:
            self._reads[-1].add(self.temps[expr])
        return super()._print_Symbol(expr)  # type: ignore[misc]

    def call(self, function: str, args: Sequence[sp.Basic]) -> str:
        if function in INLINE_CALLS:
            return super().call(function, args)  # type: ignore[misc]
        printed = [self._printed(a) for a in args]
        k = self._calls
        self._calls += 1
        texts, reads = [], set()
        for i, (arg, (text, used)) in enumerate(zip(args, printed)):
            if arg.is_Atom or text in self._results:  # a load, a literal or a call's result: stays an argument
                texts.append(text)
                reads |= used
                continue
            temp = Temp("fa", k, i)
            self.items.append(LaneItem(False, f"{temp.name}[l]", text, frozenset(used), temp))
            texts.append(f"{temp.name}[l]")
            reads.add(temp)
        result = Temp("fc", k)
        self.items.append(LaneItem(True, f"{result.name}[l]", f"{function}({', '.join(texts)})",
                                   frozenset(reads), result, texts[0]))
        if self._reads:
            self._reads[-1].add(result)
        self._results.add(f"{result.name}[l]")
        return f"{result.name}[l]"


def schedule_nodes(sched: Schedule, printer: ScalarCPrinter, targets: Sequence[str], ctype: str) -> tuple[Stmt, ...]:
    """``const <ctype> tK = ...;`` for each assignment of ``sched``, then ``<target> = ...;`` for each output.

    Each assigned symbol is entered in ``printer.names`` as ``tK``, so later
    statements (and later uses of the printer) refer to it by that name. The
    expressions are printed here, in order, as each name becomes known.
    """
    nodes: list[Stmt] = []
    for i, (sym, expr) in enumerate(sched.assignments):
        printer.names[sym] = f"t{i}"
        nodes.append(Declare(ctype, (f"t{i}",), printer.doprint(expr), const=True))
    nodes += [Assign(target, printer.doprint(expr)) for target, expr in zip(targets, sched.outputs)]
    return tuple(nodes)


def statements(sched: Schedule, printer: ScalarCPrinter, targets: Sequence[str], ctype: str) -> tuple[str, ...]:
    """The lines of :func:`schedule_nodes`."""
    return printer.lines(schedule_nodes(sched, printer, targets, ctype))


class LanePrinter(LaneCalls, ScalarCPrinter):
    """:class:`ScalarCPrinter` (``double``) in lane form."""

    def __init__(self, names: Mapping[sp.Symbol, str]) -> None:
        super().__init__(Scalar.DOUBLE, names)
