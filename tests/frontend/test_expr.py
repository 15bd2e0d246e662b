"""The safe expression parser accepts the whitelist and nothing else."""

from __future__ import annotations

import pytest
import sympy as sp

from ftcgen.errors import InputError
from ftcgen.frontend.expr import parse_expression

x, y = sp.symbols("x y", real=True)
NAMES = {"x": x, "y": y}


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x + 2*y", x + 2 * y),
        ("-(x - y)/3", -(x - y) / 3),
        ("x**2 + sqrt(y)", x**2 + sp.sqrt(y)),
        ("sin(x)*cos(y) + tan(x) + exp(y) + log(x)", sp.sin(x) * sp.cos(y) + sp.tan(x) + sp.exp(y) + sp.log(x)),
        ("tanh(x) + sinh(x) + cosh(x) + atan(y) + abs(x) + sign(y)",
         sp.tanh(x) + sp.sinh(x) + sp.cosh(x) + sp.atan(y) + sp.Abs(x) + sp.sign(y)),
        ("+x", x),
        (2.5, sp.Float(2.5)),
        (3, sp.Integer(3)),
        ("1e-3*x", sp.Float(1e-3) * x),
    ],
)
def test_accepts_whitelist(text: object, expected: sp.Expr) -> None:
    assert sp.simplify(parse_expression(text, NAMES, "k") - expected) == 0


@pytest.mark.parametrize(
    "text, problem",
    [
        ("x.real", "attribute access"),
        ("x[0]", "subscripts"),
        ("'abc'", "strings"),
        ("lambda: 1", "lambdas"),
        ("__import__('os')", "'__import__' is not allowed"),
        ("__class__", "'__class__' is not allowed"),
        ("eval('1')", "call of 'eval'"),
        ("open('f')", "call of 'open'"),
        ("x.__class__()", "call of attribute access"),
        ("(lambda: 1)()", "call of lambdas"),
        ("z + 1", "unknown name 'z'"),
        ("sin", "without a call"),
        ("sin(x, y)", "exactly one positional argument"),
        ("sin(x=1)", "exactly one positional argument"),
        ("x if y else 1", "conditional expressions"),
        ("x < y", "comparisons"),
        ("[x]", "lists"),
        ("x // y", "operator FloorDiv"),
        ("x % y", "operator Mod"),
        ("1/0", "division by zero"),
        ("10**400", "numeric exponent"),
        ("1e400", "non-finite number"),
        ("log(0)", "not a finite real"),
        ("sqrt(-1)", "not a finite real"),
        ("x +", "syntax error"),
        ("f'{x}'", "strings"),
        ("(x := 1)", "assignment expressions"),
        ("", "empty expression"),
        (True, "boolean"),
        ([1], "expected an expression"),
        ("sin(" * 100 + "x" + ")" * 100, "nested deeper"),
        ("(-2)**0.5", "not a finite real"),
        ("x" + "+x" * 3000, "longer than"),
    ],
)
def test_rejects(text: object, problem: str) -> None:
    with pytest.raises(InputError) as info:
        parse_expression(text, NAMES, "dynamics.x")
    assert info.value.path == "dynamics.x"
    assert problem in info.value.problem
