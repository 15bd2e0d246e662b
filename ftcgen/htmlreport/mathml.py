"""Equations as MathML (rendered by the browser itself: no MathJax, no network).

SymPy's presentation printer writes the right-hand sides; the left-hand sides are
built here. Every name that reaches MathML is a validated identifier (letters,
digits, ``_``), yet the text parts are escaped all the same.
"""

from __future__ import annotations

from typing import Sequence

import sympy as sp
from markupsafe import Markup, escape

from ftcgen.model import Model
from ftcgen.symbolic.derive import SymbolicSystem

MAX_READABLE_OPS = 400  # beyond this a generator is shown through its named intermediate terms
MAX_INTERMEDIATES = 40


def math(body: str, display: bool = False) -> Markup:
    """A ``<math>`` element around MathML ``body`` (already safe)."""
    return Markup(('<math display="block">' if display else "<math>") + body + "</math>")


def expr(e: sp.Expr) -> str:
    """The presentation MathML of ``e``, without a ``<math>`` wrapper."""
    return sp.mathml(e, printer="presentation")


def name(text: str) -> str:
    """A model name as SymPy would print a symbol of that name (``dq_l`` -> dq with subscript l)."""
    return expr(sp.Symbol(text))


def _mi(text: str) -> str:
    return f"<mi>{escape(text)}</mi>"


def dot(text: str) -> str:
    """d/dt of a state: the state with an overdot."""
    return f"<mover accent=\"true\">{name(text)}<mo>&#x02D9;</mo></mover>"


def star(base: str, index: int) -> str:
    """x*_i."""
    return f"<msubsup>{_mi(base)}<mn>{index}</mn><mo>*</mo></msubsup>"


def equation(lhs: str, rhs: str) -> Markup:
    return math(f"<mrow>{lhs}<mo>=</mo>{rhs}</mrow>")


def dynamics(model: Model) -> list[tuple[Markup, str]]:
    """(MathML, plain text) of every equation dx_i/dt = f_i."""
    return [(equation(dot(s), expr(f)), f"{s}' = {sp.sstr(f)}") for s, f in zip(model.states, model.dynamics)]


def reference(model: Model) -> Markup:
    return equation(f"<msub>{_mi('y')}{_mi('r')}</msub>", expr(model.reference.expr))


def _readable(e: sp.Expr, variables: Sequence[sp.Symbol]) -> sp.Expr:
    """The shortest of a few cheap forms (never ``simplify``: its cost has no bound)."""
    candidates = [e]
    for form in (lambda x: sp.collect(sp.expand(x), variables), sp.cancel, lambda x: sp.factor_terms(sp.expand(x))):
        try:
            candidates.append(form(e))
        except (sp.PolynomialError, ValueError, TypeError, RecursionError):
            continue
    return min(candidates, key=lambda x: (sp.count_ops(x), len(sp.sstr(x))))


def generators(system: SymbolicSystem) -> tuple[list[tuple[Markup, str]], list[tuple[Markup, str]]]:
    """x*_1..x*_n and u* as functions of r_j = d^j y_r/dt^j, and the intermediate terms still named.

    Returns (generators, intermediates): each item is (MathML, plain text). The named terms
    w_k of the derivation are substituted back while the result stays small
    (``MAX_READABLE_OPS``); those too large to inline stay named and are listed.
    """
    model = system.model
    r_new = [sp.Symbol(f"r_{j}") for j in range(len(system.r))]
    to_r = dict(zip(system.r, r_new))
    inlined: dict[sp.Symbol, sp.Expr] = {}
    kept: list[tuple[sp.Symbol, sp.Expr]] = []
    for sym, definition in system.generator_defs:
        value = definition.xreplace(inlined).xreplace(to_r)
        if sp.count_ops(value) <= MAX_READABLE_OPS:
            inlined[sym] = value
        else:
            kept.append((sym, value))
    rows = []
    for i, x in enumerate(system.xstar):
        value = _readable(x.xreplace(inlined).xreplace(to_r), r_new)
        lhs = star("x", i + 1) if i < model.n else f"<msup>{_mi('u')}<mo>*</mo></msup>"
        label = f"x*_{i + 1}" if i < model.n else "u*"
        target = model.states[i] if i < model.n else model.input
        rows.append((equation(f"{lhs}<mo>&#x2009;</mo><mtext>({escape(target)})</mtext>", expr(value)),
                     f"{label} ({target}) = {sp.sstr(value)}"))
    extra = [(equation(expr(sym), expr(value)), f"{sym} = {sp.sstr(value)}")
             for sym, value in kept[:MAX_INTERMEDIATES]]
    return rows, extra
