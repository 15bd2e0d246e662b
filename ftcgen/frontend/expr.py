"""Safe expression parser: a whitelist over Python's ``ast``, producing SymPy.

YAML text never reaches ``eval`` or ``sympify``; only the node types below are
accepted, numbers are folded with overflow checks, and names resolve through an
explicit table, so a model file can never run code.

Work is bounded before SymPy sees anything: the text's length, the number of syntax
nodes (``limit("expr_nodes")``) and the nesting depth. Every constant subexpression
is also evaluated in floating point (:func:`numeric_value`) and must be a finite real
of at most 1e300: that is what keeps SymPy from ever needing huge precision (``sign(sin(exp(exp(100))))``
would otherwise evaluate ~1e43 digits), and ``abs``/``sign`` of a constant are
decided by that value, not by SymPy's numerical evaluation.
"""

from __future__ import annotations

import ast
import math
from typing import Callable, Mapping

import sympy as sp

from ftcgen.errors import InputError, clean, limit, over_limit, shown

FUNCTIONS: Mapping[str, Callable[[sp.Expr], sp.Expr]] = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "exp": sp.exp,
    "log": sp.log,
    "sqrt": sp.sqrt,
    "tanh": sp.tanh,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "atan": sp.atan,
    "abs": sp.Abs,
    "sign": sp.sign,
}

MAX_LENGTH = 4000
ASCII_SPACE = " \t\n\r\f\v"  # what an expression may be padded with
MAX_DEPTH = 60
# Larger numeric exponents only ever overflow or hang exact arithmetic.
MAX_NUMERIC_EXPONENT = 64
MAX_MAGNITUDE = 1e300  # a constant beyond this is out of range (and would only overflow in C)

_BINOPS: Mapping[type, Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}

_FORBIDDEN = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscripts",
    ast.Lambda: "lambdas",
    ast.Compare: "comparisons",
    ast.BoolOp: "boolean operators",
    ast.IfExp: "conditional expressions",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Dict: "dicts",
    ast.Set: "sets",
    ast.ListComp: "comprehensions",
    ast.GeneratorExp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.Starred: "starred arguments",
    ast.JoinedStr: "strings",
    ast.NamedExpr: "assignment expressions",
}


def parse_expression(text: object, names: Mapping[str, sp.Expr], path: str) -> sp.Expr:
    """Parse ``text`` (a YAML scalar) into a SymPy expression.

    Parameters
    ----------
    text : str, int or float
        The expression as written in the YAML file.
    names : mapping
        Every name the expression may use, mapped to its SymPy value.
    path : str
        Key path used in error messages, e.g. ``dynamics.dq_l``.

    Raises
    ------
    InputError
        On any syntax outside the whitelist, an unknown name or a non-finite number.
    """
    if isinstance(text, bool):
        raise InputError(path, f"expected an expression, got boolean {text!r}")
    if isinstance(text, (int, float)):
        return _number(text, path)
    if not isinstance(text, str):
        raise InputError(path, f"expected an expression, got {type(text).__name__}")
    source = text.strip(ASCII_SPACE)  # only ASCII: a leading U+00A0 or U+2028 is refused below, not dropped
    if not source:
        raise InputError(path, "empty expression")
    if len(source) > MAX_LENGTH:
        raise InputError(path, f"expression longer than {MAX_LENGTH} characters")
    _check_ascii(source, path)
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        column = exc.offset if exc.offset is not None else "?"
        raise InputError(path, f"syntax error in expression {shown(source)} at column {column}") from None
    except (RecursionError, MemoryError):
        raise InputError(path, f"expression nested deeper than {MAX_DEPTH} levels") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > limit("expr_nodes"):
        raise over_limit("expr_nodes", path, count)
    return _Converter(names, path).convert(tree.body, 0)


def _check_ascii(source: str, path: str) -> None:
    """Refuse any character outside ASCII, before Python's tokenizer sees it.

    The tokenizer NFKC-normalises identifiers, so a look-alike (fullwidth ``ｘ2``,
    mathematical bold ``𝐬𝐢𝐧``) would silently become another name or a function.
    """
    if source.isascii():
        return
    column, char = next((i, c) for i, c in enumerate(source, 1) if not c.isascii())
    raise InputError(path, f"non-ASCII character {shown(char)} (U+{ord(char):04X}) at column {column} of "
                           f"expression {shown(source)}: names, numbers and operators are ASCII")


def _number(value: int | float, path: str) -> sp.Expr:
    if isinstance(value, int):
        if abs(value) > 2**63:
            raise InputError(path, f"integer {shown(value)} is too large")
        return sp.Integer(value)
    if not math.isfinite(value):
        raise InputError(path, f"non-finite number {value!r}")
    return sp.Float(value)


_FLOAT_FUNCTIONS: Mapping[type, Callable[[float], float]] = {
    sp.sin: math.sin, sp.cos: math.cos, sp.tan: math.tan, sp.exp: math.exp, sp.log: math.log,
    sp.tanh: math.tanh, sp.sinh: math.sinh, sp.cosh: math.cosh, sp.atan: math.atan, sp.Abs: abs,
    sp.sign: lambda v: math.copysign(1.0, v) if v else 0.0,
}


def numeric_value(expr: sp.Expr) -> float:
    """``expr`` (no free symbols) in floating point: inf on overflow, nan if not a real number.

    Plain float arithmetic over the tree, never SymPy's arbitrary-precision evaluation,
    so its cost is the size of the tree whatever the numbers are.
    """
    try:
        return _float_of(expr, 0)
    except (OverflowError, ZeroDivisionError):
        return math.inf
    except (ValueError, TypeError, RecursionError):
        return math.nan


def _float_of(expr: sp.Expr, depth: int) -> float:
    if depth > 4 * MAX_DEPTH:
        raise RecursionError
    if expr.is_Number or isinstance(expr, sp.NumberSymbol):
        if expr.is_real is False or expr.is_finite is False:
            return math.nan
        return float(expr)
    args = [_float_of(a, depth + 1) for a in expr.args]
    if expr.is_Add:
        return math.fsum(args)
    if expr.is_Mul:
        return math.prod(args)
    if expr.is_Pow:
        base, exponent = args
        if base < 0 and exponent != int(exponent):
            return math.nan
        return math.pow(base, exponent)
    function = _FLOAT_FUNCTIONS.get(type(expr))
    if function is None or len(args) != 1:
        return math.nan
    return function(args[0])


# sp.expand hints that only distribute products over sums: powers of sums, exp of sums and
# logs of products are left alone (their expansion has no useful bound).
DISTRIBUTE = {"mul": True, "multinomial": False, "power_exp": False, "power_base": False, "log": False}
MAX_EXPANDED_TERMS = 2_000
MAX_SHOWN_NODES = 1_000


def tree_size(expr: sp.Expr, cap: int) -> int:
    """Nodes of ``expr`` counted as a tree walk meets them (shared subtrees as often as they occur).

    Linear in the number of distinct subexpressions; stops counting past ``cap``.
    """
    size: dict[sp.Basic, int] = {}
    stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if node in size:
            continue
        if done or not node.args:
            size[node] = min(cap + 1, 1 + sum(size[a] for a in node.args))
            if size[node] > cap:
                return cap + 1
            continue
        stack.append((node, True))
        stack.extend((a, False) for a in node.args if a not in size)
    return size[expr]


def expanded_terms(expr: sp.Expr, cap: int = MAX_EXPANDED_TERMS) -> int:
    """An upper bound (capped at ``cap + 1``) of the work of ``sp.expand(expr, **DISTRIBUTE)``.

    A sum has the terms of its parts, a product the product of theirs; inside a
    function or power the distribution happens again, and costs its own terms.
    """
    terms: dict[sp.Basic, int] = {}
    inner = 0
    stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if node in terms:
            continue
        if not (done or node.args):
            terms[node] = 1
            continue
        if not done:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in terms)
            continue
        parts = [terms[a] for a in node.args]
        if node.is_Add:
            terms[node] = min(cap + 1, sum(parts))
        elif node.is_Mul:
            terms[node] = min(cap + 1, math.prod(parts))
        else:
            terms[node] = 1
            inner = min(cap + 1, inner + sum(parts))
        if terms[node] > cap or inner > cap:
            return cap + 1
    return min(cap + 1, terms[expr] + inner)


def shown_expr(expr: sp.Expr) -> str:
    """An expression as a message shows it; a huge one is never printed in full."""
    if tree_size(expr, MAX_SHOWN_NODES) > MAX_SHOWN_NODES:
        return f"<an expression of more than {MAX_SHOWN_NODES} operations>"
    return clean(str(expr))


class _Converter:
    def __init__(self, names: Mapping[str, sp.Expr], path: str) -> None:
        self.names = names
        self.path = path

    def fail(self, problem: str) -> InputError:
        return InputError(self.path, problem)

    def convert(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.fail(f"expression nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            return self.constant(node.value)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = self.convert(node.operand, depth + 1)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            left = self.convert(node.left, depth + 1)
            right = self.convert(node.right, depth + 1)
            return self.binop(node.op, left, right)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        raise self.fail(f"forbidden syntax: {self.describe(node)}")

    def describe(self, node: ast.AST) -> str:
        for kind, words in _FORBIDDEN.items():
            if isinstance(node, kind):
                return words
        if isinstance(node, (ast.BinOp, ast.UnaryOp)):
            op = node.op
            return f"operator {type(op).__name__}"
        return type(node).__name__

    def constant(self, value: object) -> sp.Expr:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "strings" if isinstance(value, (str, bytes)) else type(value).__name__
            raise self.fail(f"forbidden syntax: {kind}")
        return _number(value, self.path)

    def name(self, ident: str) -> sp.Expr:
        if ident.startswith("__"):
            raise self.fail(f"name {ident!r} is not allowed")
        if ident in FUNCTIONS:
            raise self.fail(f"function {ident!r} used without a call")
        if ident not in self.names:
            raise self.fail(f"unknown name {shown(ident)}")
        return self.names[ident]

    def binop(self, op: ast.operator, left: sp.Expr, right: sp.Expr) -> sp.Expr:
        right_value = numeric_value(right) if not right.free_symbols else None
        if isinstance(op, ast.Div) and (right_value == 0 or right == 0):
            raise self.fail("division by zero")
        if isinstance(op, ast.Pow) and right_value is not None:
            if not abs(right_value) <= MAX_NUMERIC_EXPONENT:
                raise self.fail(f"numeric exponent {shown(right)} is larger than {MAX_NUMERIC_EXPONENT}")
            if not left.free_symbols and numeric_value(left) == 0 and right_value < 0:
                raise self.fail("division by zero")
        return self.checked(_BINOPS[type(op)](left, right), None)

    def checked(self, result: sp.Expr, call: str | None) -> sp.Expr:
        """``result`` if it is not a constant, or a finite real constant of at most 1e300."""
        if result.free_symbols:
            return result
        value = numeric_value(result)
        if not math.isfinite(value):
            what = call if call is not None else shown(result)
            raise self.fail(f"{what} is not a finite real number")
        if abs(value) > MAX_MAGNITUDE:
            raise self.fail(f"number {value:.3g} is out of range")
        return result

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.fail(f"forbidden syntax: call of {self.describe(node.func)}")
        fname = node.func.id
        if fname.startswith("__"):
            raise self.fail(f"name {fname!r} is not allowed")
        if fname not in FUNCTIONS:
            raise self.fail(f"call of {shown(fname)}, which is not one of {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != 1:
            raise self.fail(f"{fname}() takes exactly one positional argument")
        arg = self.convert(node.args[0], depth + 1)
        if fname in ("abs", "sign") and not arg.free_symbols and not arg.is_Number:
            # Decided by the float value: SymPy would evaluate the constant to ever higher precision.
            value = numeric_value(arg)
            if fname == "sign":
                return sp.Integer((value > 0) - (value < 0))
            return arg if value >= 0 else -arg
        return self.checked(FUNCTIONS[fname](arg), f"{fname}({shown(arg)})")
