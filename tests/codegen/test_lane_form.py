"""Lane form of the plant's right-hand side: calls apart, the rest in loops over every lane."""

from __future__ import annotations

import pytest

from ftcgen.codegen.lane_form import lane_block


def test_calls_leave_their_expression_innermost_first() -> None:
    lines = lane_block([("dx->v[0][l]", "g->s[0][l]*exp(-pow(x->v[0][l], 2.0)) + fabs(x->v[1][l])")], "L", "lanes")
    text = "\n".join(lines)
    assert "fc0[l] = pow(x->v[0][l], 2.0);" in text  # a load and a literal stay arguments
    assert "fa1_0[l] = -fc0[l];" in text
    assert "fc1[l] = exp(fa1_0[l]);" in text
    assert "dx->v[0][l] = g->s[0][l]*fc1[l] + fabs(x->v[1][l]);" in text  # fabs compiles inline: kept
    assert text.index("pow(") < text.index("fa1_0[l] = ") < text.index("exp(") < text.index("dx->v[0][l] =")


def test_calls_run_only_in_lanes_with_a_run() -> None:
    lines = lane_block([("dx->v[0][l]", "tanh(g->s[1][l]*x->v[0][l])")], "L", "lanes")
    assert lines[0] == "double fa0_0[L], fc0[L];"
    call = lines.index("for (l = 0; l < lanes; ++l) {")
    assert lines[call + 1].strip() == "fc0[l] = tanh(fa0_0[l]);"
    assert lines[call + 3].startswith("for (l = lanes; l < L; ++l) {")
    assert lines[call + 4].strip() == "fc0[l] = fa0_0[l];"  # a lane without a run: its argument, no call


def test_independent_work_shares_blocks() -> None:
    """Two calls of two statements run in one call loop; the statements in one loop after it."""
    lines = lane_block([("t0[l]", "sin(x->v[0][l])*2.0"), ("dx->v[0][l]", "cos(x->v[1][l]) + t0[l]")], "L", "lanes")
    loops = [line for line in lines if line.startswith("for (l = 0;")]
    assert loops == ["for (l = 0; l < lanes; ++l) {", "for (l = 0; l < L; ++l) {"]


def test_no_call_is_one_loop() -> None:
    lines = lane_block([("dx->v[0][l]", "x->v[1][l]"), ("dx->v[1][l]", "g->s[0][l]*g->u[l]")], "L", "lanes")
    assert lines == ("size_t l;", "for (l = 0; l < L; ++l) {", "    dx->v[0][l] = x->v[1][l];",
                     "    dx->v[1][l] = g->s[0][l]*g->u[l];", "}")


def test_a_temporary_nothing_writes_is_refused() -> None:
    with pytest.raises(ValueError, match="nothing writes"):
        lane_block([("dx->v[0][l]", "t7[l] + 1.0")], "L", "lanes")
