"""Turn named definitions plus outputs into straight-line code: CSE, dead-code removal, order.

Pure SymPy, no C: the result is an ordered list of assignments whose
right-hand sides refer only to inputs and earlier assignments.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import sympy as sp


@dataclass(frozen=True)
class Schedule:
    assignments: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Expr, ...]

    def operation_count(self) -> int:
        exprs = [e for _, e in self.assignments] + list(self.outputs)
        return int(sum(sp.count_ops(e) for e in exprs))


def schedule(
    defs: Sequence[tuple[sp.Symbol, sp.Expr]],
    outputs: Sequence[sp.Expr],
    values: Mapping[sp.Symbol, sp.Expr],
    cse: bool = True,
) -> Schedule:
    """Substitute ``values`` (parameters), then CSE and order what the outputs need."""
    defined = [s for s, _ in defs]
    exprs = [e.xreplace(values) for _, e in defs] + [o.xreplace(values) for o in outputs]
    exprs = _inline_trivial(defined, exprs)
    replacements: list[tuple[sp.Symbol, sp.Expr]] = []
    if cse:
        replacements, exprs = sp.cse(exprs, symbols=sp.numbered_symbols("cse"), optimizations=None)
    table = dict(zip(defined, exprs[: len(defined)]))
    table.update(replacements)
    reduced_outputs = tuple(exprs[len(defined):])
    order = _needed_in_order(table, reduced_outputs)
    return Schedule(tuple((s, table[s]) for s in order), reduced_outputs)


def _inline_trivial(defined: Sequence[sp.Symbol], exprs: list[sp.Expr]) -> list[sp.Expr]:
    """Inline definitions used once, or that folded to a (scaled) symbol or a number.

    Inlining a single-use definition moves its text into its only consumer, so
    the total size stays the same while the numeric factors of the parameters
    fold together; CSE afterwards names what is really shared.
    """
    uses: dict[sp.Symbol, int] = {s: 0 for s in defined}
    for e in exprs:
        for sym in e.free_symbols:
            if sym in uses:
                uses[sym] += 1
    subst: dict[sp.Symbol, sp.Expr] = {}
    result = []
    for i, e in enumerate(exprs):
        e = e.xreplace(subst) if subst else e
        if i < len(defined) and (uses[defined[i]] <= 1 or _scaled_atom(e)):
            subst[defined[i]] = e
        result.append(e)
    return result


def _scaled_atom(e: sp.Expr) -> bool:
    coeff, rest = e.as_coeff_Mul()
    return bool(rest.is_Atom)


def _needed_in_order(table: Mapping[sp.Symbol, sp.Expr], outputs: Sequence[sp.Expr]) -> list[sp.Symbol]:
    """Post-order walk from the outputs: each symbol after everything it uses."""
    order: list[sp.Symbol] = []
    done: set[sp.Symbol] = set()
    for out in outputs:
        stack: list[tuple[sp.Symbol, bool]] = [(s, False) for s in _sorted_deps(out, table)]
        while stack:
            sym, expanded = stack.pop()
            if sym in done:
                continue
            if expanded:
                done.add(sym)
                order.append(sym)
                continue
            stack.append((sym, True))
            stack.extend((d, False) for d in _sorted_deps(table[sym], table) if d not in done)
    return order


def _sorted_deps(expr: sp.Expr, table: Mapping[sp.Symbol, sp.Expr]) -> list[sp.Symbol]:
    # Reverse-sorted so the stack pops them in name order: deterministic output.
    deps = [s for s in expr.free_symbols if s in table]
    return sorted(deps, key=sp.default_sort_key, reverse=True)
