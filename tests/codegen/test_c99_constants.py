"""C99 for every accepted model: SymPy's constants print as literals rounded once, never as POSIX macros.

SymPy's C printer writes ``pi`` as ``M_PI``, ``E`` as ``M_E``, ``sqrt(2)`` as
``M_SQRT2``: POSIX names that ``-std=c99`` does not define. Here every form is
printed, compiled with the strict flags and run, and its value compared with the
constant evaluated at 60 digits and rounded once to the type.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import mpmath
import pytest
import sympy as sp
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.codegen.printer import NotCError, ScalarCPrinter, rounded_once
from ftcgen.model import Scalar

X = sp.Symbol("x", real=True)
CONSTANTS = [sp.pi, sp.E, sp.EulerGamma, sp.GoldenRatio, sp.Catalan, sp.TribonacciConstant]
FORMS = [sp.pi / 2, sp.pi / 4, 1 / sp.pi, 2 / sp.pi, 2 / sp.sqrt(sp.pi), sp.sqrt(2), 1 / sp.sqrt(2), sp.log(2),
         sp.log(10), 1 / sp.log(2), sp.exp(2), sp.Rational(1, 3), sp.Rational(-7, 10)]
MACRO = re.compile(r"\bM_[A-Z0-9_]+")
CTYPE = {Scalar.DOUBLE: "double", Scalar.FLOAT: "float"}


def run_c(exprs: list[sp.Expr], scalar: Scalar, x: float, tmp: Path) -> list[float]:
    """Each expression printed as a C function of x, compiled with the strict flags, evaluated at ``x``."""
    printer = ScalarCPrinter(scalar, {X: "x"})
    ctype = CTYPE[scalar]
    bodies = [printer.doprint(e) for e in exprs]
    for body in bodies:
        assert not MACRO.search(body), body
    funcs = "".join(f"static {ctype} f{i}({ctype} x) {{ (void)x; return {b}; }}\n" for i, b in enumerate(bodies))
    calls = "".join(f'    printf("%a\\n", (double)f{i}(({ctype}){float(x)!r}));\n' for i in range(len(bodies)))
    (tmp / "t.c").write_text(f"#include <math.h>\n#include <stdio.h>\n{funcs}int main(void)\n{{\n{calls}    return 0;\n}}\n")
    built = subprocess.run(["gcc", *STRICT_FLAGS, "-O0", str(tmp / "t.c"), "-o", str(tmp / "t"), "-lm"],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr + (tmp / "t.c").read_text()
    ran = subprocess.run([str(tmp / "t")], capture_output=True, text=True, check=True)
    return [float.fromhex(line) for line in ran.stdout.split()]


@pytest.mark.parametrize("scalar", list(Scalar))
def test_every_constant_is_a_literal_rounded_once(scalar: Scalar, tmp_path: Path) -> None:
    got = run_c(CONSTANTS, scalar, 0.0, tmp_path)
    bits = 53 if scalar is Scalar.DOUBLE else 24
    for c, value in zip(CONSTANTS, got):
        with mpmath.workdps(80):
            exact = mpmath.mpf(sp.N(c, 80)._mpf_)
        with mpmath.workprec(bits):
            assert value == float(+exact), (c, value)  # correctly rounded to the type, in one step
        assert value == rounded_once(c, scalar)


@pytest.mark.parametrize("scalar", list(Scalar))
def test_posix_only_forms_compile_under_c99(scalar: Scalar, tmp_path: Path) -> None:
    got = run_c([f * X + f for f in FORMS], scalar, 0.5, tmp_path)
    tol = 1e-15 if scalar is Scalar.DOUBLE else 1e-6
    for f, value in zip(FORMS, got):
        assert abs(value - 1.5 * float(f)) <= tol * abs(1.5 * float(f)), (f, value)


@pytest.mark.parametrize("bad", [sp.zoo * X, sp.nan + X, sp.oo * X, sp.I * X, sp.AccumBounds(-1, 1) * X,
                                 sp.DiracDelta(X)])
def test_what_is_no_c_value_is_refused_not_printed(bad: sp.Expr) -> None:
    with pytest.raises(NotCError):
        ScalarCPrinter(Scalar.DOUBLE, {X: "x"}).doprint(bad)


LEAVES = st.sampled_from([X, sp.pi, sp.E, sp.EulerGamma, sp.GoldenRatio, sp.Catalan, sp.Integer(2), sp.Rational(1, 3),
                          sp.sqrt(2), sp.log(2)])
FUNCS = st.sampled_from([sp.sin, sp.cos, sp.exp, sp.atan, sp.tanh, sp.sqrt, sp.Abs, lambda a: sp.log(1 + a**2)])


def _forms() -> st.SearchStrategy[sp.Expr]:
    return st.recursive(LEAVES, lambda inner: st.one_of(
        st.tuples(FUNCS, inner).map(lambda p: p[0](p[1])),
        st.tuples(inner, inner).map(lambda p: p[0] + p[1]),
        st.tuples(inner, inner).map(lambda p: p[0] * p[1]),
    ), max_leaves=6)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(forms=st.lists(_forms(), min_size=4, max_size=4), scalar=st.sampled_from(list(Scalar)))
def test_generated_forms_compile_strictly_and_compute_their_value(forms: list[sp.Expr], scalar: Scalar,
                                                                  tmp_path_factory: pytest.TempPathFactory) -> None:
    got = run_c(forms, scalar, 0.25, tmp_path_factory.mktemp("forms"))
    tol = 1e-12 if scalar is Scalar.DOUBLE else 1e-4
    for f, value in zip(forms, got):
        exact = complex(sp.N(f.subs(X, sp.Rational(1, 4)), 30))
        assert exact.imag == 0
        assert abs(value - exact.real) <= tol * max(1.0, abs(exact.real)), (f, value, exact)


def test_constants_in_a_model_reach_every_output_as_c99(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = yaml.safe_load((ROOT / "examples" / "double_integrator.yaml").read_text())
    doc["dynamics"] = {"x1": "x2 + atan(1)*x1/10", "x2": "exp(1)*u/m - log(2)*x2"}
    doc["reference"] = "exp(1)/10*sin(atan(1)*t)"
    doc["simulation"] = {"duration": 1.0, "disturbance": {"x2": "-exp(1)/100*tanh(x2)"}}
    doc["controller"]["u_limits"] = [-50, 50]
    path = tmp_path / "consts.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["generate", str(path), "-o", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    for f in (tmp_path / "out").glob("*.[ch]"):
        assert not MACRO.search(f.read_text()), (f.name, MACRO.search(f.read_text()))
    # sweep runs the C controller against the C plant twin (disturbance included), both built with -std=c99
    assert main(["sweep", str(path), "--grid", "controller.tau=-0.1,0"]) in (0, 1), capsys.readouterr().err
    assert "internal error" not in capsys.readouterr().err
