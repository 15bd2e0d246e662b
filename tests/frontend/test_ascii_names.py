"""Names and expressions are ASCII: no look-alike is silently normalised; option names are the user's."""

from __future__ import annotations

import unicodedata
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hostile import SEA, SEA_TEXT, assert_one_line, run

from ftcgen.errors import InputError
from ftcgen.frontend.expr import parse_expression

NAMES = {"x2": sp.Symbol("x2"), "k": sp.Symbol("k")}
# Characters NFKC maps onto ASCII letters or digits: what Python's tokenizer would read as another name.
LOOK_ALIKES = [c for c in map(chr, range(0x80, 0x1D800))
               if unicodedata.normalize("NFKC", c).isascii() and unicodedata.normalize("NFKC", c).isalnum()]


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["x2 + sin(k)", "k*x2**2", "exp(-x2)/k", "sqrt(k)"]), st.data())
def test_any_non_ascii_character_is_refused(expr: str, data: st.DataObject) -> None:
    char = data.draw(st.sampled_from(LOOK_ALIKES) | st.characters(min_codepoint=0x80, exclude_categories=("Cs",)))
    at = data.draw(st.integers(0, len(expr)))
    text = expr[:at] + char + expr[at:]
    with pytest.raises(InputError, match="non-ASCII character") as info:
        parse_expression(text, NAMES, "dynamics.x1")
    assert f"U+{ord(char):04X}" in info.value.problem


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(LOOK_ALIKES))
def test_a_look_alike_replacing_a_letter_is_refused(char: str) -> None:
    """``ｘ2`` is not read as ``x2`` nor ``𝐬𝐢𝐧`` as ``sin``: each is one line naming the character."""
    ascii_form = unicodedata.normalize("NFKC", char)
    text = f"{ascii_form}2 + sin(k)" if ascii_form.isalpha() else f"x{ascii_form} + k"
    parse_expression(text, {**NAMES, f"{ascii_form}2": sp.Symbol("a"), f"x{ascii_form}": sp.Symbol("b")}, "p")
    with pytest.raises(InputError, match="non-ASCII"):
        parse_expression(text.replace(ascii_form, char, 1), {**NAMES, f"{ascii_form}2": sp.Symbol("a"),
                                                             f"x{ascii_form}": sp.Symbol("b")}, "p")


@pytest.mark.parametrize("old, new", [
    ("q_l: dq_l", "q_l: ｄq_l"), ("reference: 0.5*sin(5*t)", "reference: 0.5*𝐬𝐢𝐧(5*t)"),
    ("states: [q_l, dq_l, q_m, dq_m]", "states: [q_l, dq_l, q_m, dｑ_m]"),
])
def test_look_alikes_in_a_model_are_one_line(tmp_path: Path, old: str, new: str) -> None:
    src = tmp_path / "m.yaml"
    src.write_text(SEA_TEXT.replace(old, new, 1), encoding="utf-8")
    line = assert_one_line(run(["generate", str(src), "-o", str(tmp_path / "g")]), src, 2)
    assert "non-ASCII" in line or "not a C identifier" in line, line


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["bogus", "simulation.parameters.zz", "simulation.noise.zz", "controller.K[9]",
                        "sensors.cutoff_hz.zz", "simulation.disturbance.q_l"]))
def test_a_vary_error_names_vary(key: str) -> None:
    outcome = run(["montecarlo", str(SEA), "--samples", "2", "--vary", f"{key}=uniform(0, 1)"])
    line = assert_one_line(outcome, SEA, 2, "--vary")
    assert "--grid" not in line.split(": ")[1], line


@pytest.mark.parametrize("text", ["\xa0x2 + sin(k)", "x2 + sin(k)\xa0", "\u2003x2", "\u2028x2", "x2\u3000"])
def test_non_ascii_space_at_either_end_is_refused_not_stripped(text: str) -> None:
    """Hypothesis found U+00A0 at the start accepted: str.strip() dropped it before the ASCII check."""
    with pytest.raises(InputError, match="non-ASCII character"):
        parse_expression(text, NAMES, "dynamics.x1")
