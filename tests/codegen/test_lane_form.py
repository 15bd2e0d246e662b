"""Lane form of the plant's right-hand side: calls apart, the rest in loops over every lane.

The calls are taken out of SymPy expressions while they are printed (``LaneCalls``);
these tests feed trees and read the printed loops.
"""

from __future__ import annotations

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcgen.codegen.lane_form import lane_block
from ftcgen.codegen.printer import LaneItem, LanePrinter, ScalarCPrinter, Temp
from ftcgen.model import Scalar

x0, x1, s0, s1, u = sp.symbols("x0 x1 s0 s1 u", real=True)  # as the front end declares them
NAMES = {x0: "x->v[0][l]", x1: "x->v[1][l]", s0: "g->s[0][l]", s1: "g->s[1][l]", u: "g->u[l]"}


def _printer() -> LanePrinter:
    return LanePrinter(dict(NAMES))


def test_calls_leave_their_expression_innermost_first() -> None:
    p = _printer()
    p.assign("dx->v[0][l]", s0 * sp.exp(-x0 ** sp.Float(2.5)) + sp.Abs(x1))
    text = "\n".join(lane_block(p, "L", "lanes"))
    assert "fc0[l] = pow(x->v[0][l], 2.5);" in text  # a load and a literal stay arguments
    assert "fa1_0[l] = -fc0[l];" in text
    assert "fc1[l] = exp(fa1_0[l]);" in text
    assert "dx->v[0][l] = g->s[0][l]*fc1[l] + fabs(x->v[1][l]);" in text  # fabs compiles inline: kept
    assert text.index("pow(") < text.index("fa1_0[l] = ") < text.index("exp(") < text.index("dx->v[0][l] =")


def test_calls_run_only_in_lanes_with_a_run() -> None:
    p = _printer()
    p.assign("dx->v[0][l]", sp.tanh(s1 * x0))
    lines = lane_block(p, "L", "lanes")
    assert lines[0] == "double fa0_0[L], fc0[L];"
    call = lines.index("for (l = 0; l < lanes; ++l) {")
    assert lines[call + 1].strip() == "fc0[l] = tanh(fa0_0[l]);"
    assert lines[call + 3].startswith("for (l = lanes; l < L; ++l) {")
    assert lines[call + 4].strip() == "fc0[l] = fa0_0[l];"  # a lane without a run: its argument, no call


def test_independent_work_shares_blocks() -> None:
    """Two calls of two statements run in one call loop; the statements in one loop after it."""
    t0 = sp.Symbol("t0")
    p = _printer()
    p.assign("t0[l]", sp.sin(x0) * 2, p.temp(t0, 0))
    p.assign("dx->v[0][l]", sp.cos(x1) + t0)
    lines = lane_block(p, "L", "lanes")
    loops = [line for line in lines if line.startswith("for (l = 0;")]
    assert loops == ["for (l = 0; l < lanes; ++l) {", "for (l = 0; l < L; ++l) {"]
    assert lines[0] == "double fc0[L], fc1[L], t0[L];"


def test_nested_calls_number_in_print_order() -> None:
    p = _printer()
    p.assign("dx->v[0][l]", sp.cos(u) + sp.tanh(sp.sin(x0)))
    calls = [it.rhs for it in p.items if it.call]
    assert calls == ["cos(g->u[l])", "sin(x->v[0][l])", "tanh(fc1[l])"]
    assert p.items[-1].reads == frozenset({Temp("fc", 0), Temp("fc", 2)})


def test_no_call_is_one_loop() -> None:
    p = _printer()
    p.assign("dx->v[0][l]", x1)
    p.assign("dx->v[1][l]", s0 * u)
    assert lane_block(p, "L", "lanes") == ("size_t l;", "for (l = 0; l < L; ++l) {", "    dx->v[0][l] = x->v[1][l];",
                                          "    dx->v[1][l] = g->s[0][l]*g->u[l];", "}")


def test_a_temporary_nothing_writes_is_refused() -> None:
    p = _printer()
    p.items.append(LaneItem(False, "dx->v[0][l]", "t7[l] + 1.0", frozenset({Temp("t", 7)})))
    with pytest.raises(ValueError, match="nothing writes"):
        lane_block(p, "L", "lanes")


def test_lane_form_reads_no_printed_text() -> None:
    """The lane form works on trees: its module has no regular expressions to lift calls out of C text."""
    import ast
    from pathlib import Path

    import ftcgen.codegen.lane_form as module

    tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert "re" not in imported


_LEAVES = st.sampled_from([x0, x1, s0, s1, u, sp.Float(2.5), sp.Float(-0.75), sp.Integer(3)])


def _trees() -> st.SearchStrategy[sp.Expr]:
    unary = [sp.sin, sp.tanh, sp.exp, sp.Abs, sp.sqrt, lambda a: -a, lambda a: a ** sp.Float(1.5)]
    binary = [lambda a, b: a + b, lambda a, b: a * b, lambda a, b: a - b, lambda a, b: sp.atan2(a, b)]
    return st.recursive(_LEAVES, lambda inner: st.one_of(
        st.builds(lambda f, a: f(a), st.sampled_from(unary), inner),
        st.builds(lambda f, a, b: f(a, b), st.sampled_from(binary), inner, inner)), max_leaves=8).filter(
            lambda e: not e.has(sp.I, sp.zoo, sp.nan, sp.oo, -sp.oo))  # values with no C99 real form


def _inlined(items: list[LaneItem]) -> str:
    """The last item's text with every temporary replaced by what it holds, innermost last."""
    held = {it.target: it.rhs for it in items[:-1]}
    text = items[-1].rhs
    while any(t in text for t in held):
        for target, rhs in held.items():
            text = text.replace(target, rhs)
    return text


@settings(max_examples=100, deadline=None)
@given(_trees())
def test_taking_calls_out_changes_no_operation(expr: sp.Expr) -> None:
    """Put back, the items of an expression are exactly the scalar printer's text of it, and each
    item reads only temporaries written before it (so the blocks can be ordered)."""
    p = _printer()
    p.assign("dx->v[0][l]", expr)
    assert _inlined(p.items) == ScalarCPrinter(Scalar.DOUBLE, NAMES).doprint(expr)
    written: set[Temp] = set()
    for it in p.items:
        assert it.reads <= written
        if it.writes is not None:
            written.add(it.writes)
    calls = [it for it in p.items if it.call]
    assert all("(" in it.rhs and not any(f"{c.target}" == it.target for c in calls if c is not it) for it in calls)
    lane_block(p, "L", "lanes")  # every temporary is written: no error
