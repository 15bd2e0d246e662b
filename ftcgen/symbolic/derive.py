"""Derive the symbolic system: steady-state generators x*_i, u* and the reference jet.

docs/mathematics.md, the generators: x*_1 = y_r, x*_{i+1} = (d/dt x*_i - phi_i(x*_1..x*_i)) / g_i, u* = x*_{n+1}.
The generators are written in terms of r_0..r_n (y_r and its derivatives), so the
same code serves a reference from the YAML and one passed in at run time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import sympy as sp

from ftcgen.errors import Budget, InputError
from ftcgen.symbolic.jets import Jet, JetEvaluator, Namer, NotSmooth, constant
from ftcgen.model import T, Model, ReferenceKind
from ftcgen.symbolic.values import chained, first_bad, sample_times
from ftcgen.symbolic.weights import chain_weights


@dataclass(frozen=True)
class Phase:
    """An argument ``omega*t + offset`` of sin/cos, evaluated in C with exact integer phase."""

    symbol: sp.Symbol
    omega: sp.Expr
    offset: sp.Expr


@dataclass(frozen=True)
class SymbolicSystem:
    """What the C computes, symbolically (parameters still symbols).

    ``xstar`` holds x*_1..x*_n and u* in terms of ``r`` and the named
    ``generator_defs``; ``reference`` holds r_0..r_n in terms of ``T``, the phase
    symbols and ``reference_defs`` (empty for an external reference).
    """

    model: Model
    r: tuple[sp.Symbol, ...]
    generator_defs: tuple[tuple[sp.Symbol, sp.Expr], ...]
    xstar: tuple[sp.Expr, ...]
    reference_defs: tuple[tuple[sp.Symbol, sp.Expr], ...]
    reference: tuple[sp.Expr, ...]
    phases: tuple[Phase, ...]
    weights: tuple[sp.Expr, ...]  # c_1..c_n
    G: sp.Expr


def reference_symbols(n: int) -> tuple[sp.Symbol, ...]:
    return tuple(sp.Symbol(f"r{j}") for j in range(n + 1))


def derive(model: Model, budget: Budget | None = None) -> SymbolicSystem:
    """Run the derivation (docs/mathematics.md: the generators and the law) for ``model``.

    Its work (every jet coefficient, weighted by its operands) is counted against
    ``budget`` (default: ``limit("derive_ops")``); past it the derivation stops with
    an InputError at ``derivation`` instead of running for minutes.
    """
    n = model.n
    budget = budget if budget is not None else Budget("derive_ops", "derivation")
    r = reference_symbols(n)
    gen_namer = Namer("w", budget)
    xstar = _generators(model, r, JetEvaluator(gen_namer))
    ref_namer = Namer("v", budget)
    reference, phases = _reference_jet(model, ref_namer)
    weights, G = chain_weights(model)
    system = SymbolicSystem(
        model=model,
        r=r,
        generator_defs=tuple(gen_namer.defs),
        xstar=xstar,
        reference_defs=tuple(ref_namer.defs),
        reference=reference,
        phases=phases,
        weights=weights,
        G=G,
    )
    check_generators(system)
    return system


def check_generators(system: SymbolicSystem) -> None:
    """InputError when y_r^(k) or a generator x*_i, u* is not a finite real number at a tick of the run.

    The reference jet and the generators are evaluated, at the nominal parameters, at
    every controller tick over ``simulation.duration`` (``values.sample_times``): what
    the C computes there, and what the simulation's linearisation and law use.
    """
    model = system.model
    if model.reference.kind is ReferenceKind.EXTERNAL:
        return
    values = model.parameter_values
    t = sample_times(model.simulation.duration, model.controller.rate_hz)
    phase_defs = [(p.symbol, p.omega * T + p.offset) for p in system.phases]
    ref_defs = [(s, e.xreplace(values)) for s, e in (*phase_defs, *system.reference_defs)]
    with np.errstate(all="ignore"):
        r = chained([T], ref_defs, [e.xreplace(values) for e in system.reference])(t)
        bad = first_bad(r, t.size)
        if bad is not None:
            raise InputError("reference", f"its derivative of order {bad[0]} is not a finite real number at "
                                          f"t = {t[bad[1]]:g} s (the run lasts {model.simulation.duration:g} s)")
        gen_defs = [(s, e.xreplace(values)) for s, e in system.generator_defs]
        rows = [np.broadcast_to(np.asarray(v, dtype=np.float64), t.shape) for v in r]
        xs = chained([*system.r], gen_defs, [e.xreplace(values) for e in system.xstar])(*rows)
        bad = first_bad(xs, t.size)
    if bad is not None:
        j, k = bad
        name = "u*" if j == model.n else f"x*_{j + 1}"
        key = "reference" if j == 0 else f"dynamics.{model.states[j - 1]}"
        raise InputError(key, f"the steady-state generator {name} is not a finite real number at t = {t[k]:g} s "
                              f"of the reference (y_r = {float(rows[0][k]):g}); the model is singular there")


def _generators(model: Model, r: tuple[sp.Symbol, ...], jets: JetEvaluator) -> tuple[sp.Expr, ...]:
    n = model.n
    states = model.state_symbols
    chain: list[Jet] = [tuple(r)]  # jet of x*_1, order n
    for i in range(n):
        order = n - 1 - i  # x*_{i+2} needs derivatives up to this order
        env = {states[j]: chain[j][: order + 1] for j in range(i + 1)}
        try:
            phi = jets.evaluate(model.phis[i], env, order)
        except NotSmooth as exc:
            raise InputError(f"dynamics.{model.states[i]}", f"must be smooth along the reference: {exc}") from None
        inv_g = 1 / model.gains[i]
        dx = chain[i][1 : order + 2]
        chain.append(tuple(jets.namer.name((d - p) * inv_g) for d, p in zip(dx, phi)))
    return tuple(jet[0] for jet in chain)


def _reference_jet(model: Model, namer: Namer) -> tuple[tuple[sp.Expr, ...], tuple[Phase, ...]]:
    n = model.n
    kind = model.reference.kind
    if kind is ReferenceKind.EXTERNAL:
        return (), ()
    if kind is ReferenceKind.CONSTANT:
        return constant(model.reference.expr, n), ()
    expr, phases = extract_phases(model.reference.expr)
    env: dict[sp.Symbol, Jet] = {T: (T, sp.Integer(1)) + (sp.Integer(0),) * (n - 1)}
    for ph in phases:
        env[ph.symbol] = (ph.symbol, ph.omega) + (sp.Integer(0),) * (n - 1)
    try:
        jet = JetEvaluator(namer).evaluate(expr, env, n)
    except NotSmooth as exc:
        raise InputError("reference", f"not {n} times differentiable: {exc}") from None
    return jet, phases


def extract_phases(expr: sp.Expr) -> tuple[sp.Expr, tuple[Phase, ...]]:
    """Replace each sin/cos(omega t + b) argument by a phase symbol (exact phase in C)."""
    phases: dict[tuple[sp.Expr, sp.Expr], Phase] = {}
    replacements = {}
    trig = sorted(expr.atoms(sp.sin, sp.cos), key=sp.default_sort_key)
    for f in trig:
        arg = f.args[0]
        omega = sp.diff(arg, T)
        if omega.is_zero or T in omega.free_symbols:
            continue
        offset = sp.expand(arg - omega * T)
        key = (omega, offset)
        if key not in phases:
            phases[key] = Phase(sp.Symbol(f"theta{len(phases)}"), omega, offset)
        replacements[f] = f.func(phases[key].symbol)
    return expr.xreplace(replacements), tuple(phases.values())
