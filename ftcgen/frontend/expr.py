"""Safe expression parser: a whitelist over Python's ``ast``, producing SymPy.

YAML text never reaches ``eval`` or ``sympify``; only the node types below are
accepted, numbers are folded with overflow checks, and names resolve through an
explicit table, so a model file can never run code.
"""

from __future__ import annotations

import ast
import math
from typing import Callable, Mapping

import sympy as sp

from ftcgen.errors import InputError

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
MAX_DEPTH = 60
# Larger numeric exponents only ever overflow or hang exact arithmetic.
MAX_NUMERIC_EXPONENT = 64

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
    source = text.strip()
    if not source:
        raise InputError(path, "empty expression")
    if len(source) > MAX_LENGTH:
        raise InputError(path, f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise InputError(path, f"syntax error in expression {source!r} at column {exc.offset}") from None
    return _Converter(names, path).convert(tree.body, 0)


def _number(value: int | float, path: str) -> sp.Expr:
    if isinstance(value, int):
        if abs(value) > 2**63:
            raise InputError(path, f"integer {value} is too large")
        return sp.Integer(value)
    if not math.isfinite(value):
        raise InputError(path, f"non-finite number {value!r}")
    return sp.Float(value)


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
            raise self.fail(f"unknown name {ident!r}")
        return self.names[ident]

    def binop(self, op: ast.operator, left: sp.Expr, right: sp.Expr) -> sp.Expr:
        if isinstance(op, ast.Div) and right.is_zero:
            raise self.fail("division by zero")
        if isinstance(op, ast.Pow) and right.is_Number:
            if abs(float(right)) > MAX_NUMERIC_EXPONENT:
                raise self.fail(f"numeric exponent {right} is larger than {MAX_NUMERIC_EXPONENT}")
            if left.is_zero and right.is_negative:
                raise self.fail("division by zero")
        result = _BINOPS[type(op)](left, right)
        if not result.free_symbols and not (result.is_finite and result.is_real):
            raise self.fail(f"{result} is not a finite real number")
        if result.is_Number and abs(float(result)) > 1e300:
            raise self.fail(f"number {float(result):.3g} is out of range")
        return result

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.fail(f"forbidden syntax: call of {self.describe(node.func)}")
        fname = node.func.id
        if fname.startswith("__"):
            raise self.fail(f"name {fname!r} is not allowed")
        if fname not in FUNCTIONS:
            raise self.fail(f"call of {fname!r}, which is not one of {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != 1:
            raise self.fail(f"{fname}() takes exactly one positional argument")
        arg = self.convert(node.args[0], depth + 1)
        result = FUNCTIONS[fname](arg)
        if not result.free_symbols and not (result.is_finite and result.is_real):
            raise self.fail(f"{fname}({arg}) is not a finite real number")
        return result
