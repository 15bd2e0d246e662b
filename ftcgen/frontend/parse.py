"""Parse and validate a user's YAML into a frozen :class:`~ftcgen.model.Model`.

Every check of keys, types and ranges lives in this stage (here, in
``controller``, ``simulation`` and ``readers``); the Hurwitz rule, which needs
the linearisation, follows in ``ftcgen.symbolic.admission``. ``ftcgen.pipeline.load_model``
runs both, so a bad file is rejected with one line naming the key path before any
derivation starts.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import sympy as sp

from ftcgen.errors import InputError, check_limit, shown
from ftcgen.frontend.expr import DISTRIBUTE, MAX_EXPANDED_TERMS, expanded_terms, numeric_value, parse_expression, shown_expr
from ftcgen.model import T, Model, Reference, ReferenceKind
from ftcgen.frontend.controller import parse_controller
from ftcgen.frontend.keys import check_keys
from ftcgen.frontend.simulation import parse_simulation
from ftcgen.frontend.sensors import check_simulation, parse_sensors, with_counts
from ftcgen.frontend.reference_check import check_reference
from ftcgen.frontend.units import parse_units, unit_names
from ftcgen.frontend.readers import identifier, join, kind, mapping, model_name, real_number
from ftcgen.frontend.yamlload import load_yaml, read_source

TOP_REQUIRED = ("name", "states", "input", "dynamics", "reference", "controller")
TOP_OPTIONAL = ("description", "parameters", "simulation", "units", "sensors")


def read_tree(path: str | Path, overrides: Sequence[str] = ()) -> Any:
    """Read a model file as a YAML tree and apply the ``key.path=value`` overrides.

    Errors carry the file name (``InputError.source``).
    """
    source = str(path)
    try:
        raw = load_yaml(read_source(path))
        return apply_overrides(raw, overrides)
    except InputError as exc:
        raise exc.at(source) from None


def apply_overrides(raw: Any, overrides: Sequence[str]) -> Any:
    """A copy of ``raw`` with every ``key.path=value`` applied (``raw`` itself is left as it was)."""
    if overrides:
        raw = copy.deepcopy(raw)
    for item in overrides:
        raw = apply_override(raw, item)
    return raw


def apply_override(raw: Any, item: str) -> Any:
    """Set ``key.path=value`` in the raw YAML tree; ``value`` is read as YAML, ``null`` removes the key."""
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise InputError("--set", f"expected key.path=value, got {shown(item)}")
    parts = key.split(".")
    node = raw
    for depth, part in enumerate(parts[:-1]):
        if not isinstance(node, dict):
            raise InputError(f"--set {'.'.join(parts[:depth]) or '(top level)'}", "is not a mapping; cannot --set inside it")
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        raise InputError(f"--set {'.'.join(parts[:-1]) or '(top level)'}", "is not a mapping; cannot --set inside it")
    parsed = load_yaml(value, f"--set {key}")
    if parsed is None:
        node.pop(parts[-1], None)  # key=null removes the key, e.g. poles when giving K
    else:
        node[parts[-1]] = parsed
    return raw


def parse_model(raw: Any) -> Model:
    """Validate the raw YAML tree of one model: every missing or unknown key at once, then the values."""
    check_keys(raw, TOP_REQUIRED, TOP_OPTIONAL)
    top = mapping(raw, "", TOP_REQUIRED, TOP_OPTIONAL)
    name = model_name(top["name"], "name")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise InputError("description", f"expected a string, got {type(description).__name__}")
    parameters = _parameters(top.get("parameters", {}), "parameters")
    states = _states(top["states"])
    input_name = identifier(top["input"], "input")
    _check_distinct(parameters, states, input_name)

    params = {p: sp.Symbol(p, real=True) for p in parameters}
    xs = {s: sp.Symbol(s, real=True) for s in states}
    u = sp.Symbol(input_name, real=True)
    dynamics = _dynamics(top["dynamics"], states, {**params, **xs, input_name: u, "t": T})
    gains, phis = _split_triangular(dynamics, states, input_name, parameters)
    controller, codegen, baseline = parse_controller(top["controller"], len(states))
    simulation = parse_simulation(top.get("simulation", {}), parameters, states, {**params, **xs, input_name: u, "t": T})
    reference = _reference(top["reference"], params, parameters, len(states), simulation.duration)
    units = parse_units(top.get("units"), unit_names(states, input_name, list(parameters)))
    sensors = parse_sensors(top["sensors"], states, controller.rate_hz) if "sensors" in top else None
    if sensors is not None:
        check_simulation(sensors, simulation)
        simulation = with_counts(sensors, simulation)
    return Model(name=name, description=description, parameters=parameters, states=states, input=input_name,
                 dynamics=dynamics, gains=gains, phis=phis, reference=reference, controller=controller,
                 codegen=codegen, baseline=baseline, simulation=simulation, units=units, sensors=sensors)


# --- model -----------------------------------------------------------------------


def _parameters(value: Any, path: str) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping of name: number, got {kind(value)}")
    return {identifier(k, join(path, k)): real_number(v, join(path, k)) for k, v in value.items()}


def _states(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise InputError("states", f"expected a non-empty list of names, got {kind(value)}")
    check_limit("states", len(value), "states")
    states = tuple(identifier(s, f"states[{i}]") for i, s in enumerate(value))
    for i, s in enumerate(states):
        if s in states[:i]:
            raise InputError(f"states[{i}]", f"duplicate name {shown(s)}")
    return states


def _check_distinct(parameters: Mapping[str, float], states: Sequence[str], input_name: str) -> None:
    for s in states:
        if s in parameters:
            raise InputError(f"parameters.{s}", f"duplicate name: {s!r} is also a state")
    if input_name in states:
        raise InputError("input", f"duplicate name: {input_name!r} is also a state")
    if input_name in parameters:
        raise InputError("input", f"duplicate name: {input_name!r} is also a parameter")


def _dynamics(value: Any, states: Sequence[str], names: Mapping[str, sp.Expr]) -> tuple[sp.Expr, ...]:
    eqs = mapping(value, "dynamics", states, ())
    result = []
    for s in states:
        expr = parse_expression(eqs[s], names, join("dynamics", s))
        if T in expr.free_symbols:
            raise InputError(join("dynamics", s), "uses time t; the model must be autonomous (put time in the reference)")
        result.append(expr)
    return tuple(result)


def _split_triangular(
    dynamics: Sequence[sp.Expr], states: Sequence[str], input_name: str, parameters: Mapping[str, float]
) -> tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]]:
    """Split each equation into ``g_i x_{i+1} + phi_i(x_1..x_i)`` or name what breaks the plant class of docs/mathematics.md.

    ``g`` must be a nonzero constant: an exact one such as ``sqrt(2)`` or ``k/m_l`` counts
    (its value is taken in floating point). ``phi`` is ``f - g x_{i+1}`` tidied by
    distributing products, when that is cheap, else ``f`` at ``x_{i+1} = 0`` (the same
    function: f is affine in x_{i+1} once g is free of it); never a full ``expand`` of
    powers or ``simplify``, whose cost has no bound.
    """
    chain = [*states, input_name]
    syms = [sp.Symbol(s, real=True) for s in chain]
    values = {sp.Symbol(k, real=True): v for k, v in parameters.items()}
    gains, phis = [], []
    for i, f in enumerate(dynamics):
        path = join("dynamics", states[i])
        succ, succ_sym = chain[i + 1], syms[i + 1]
        for j in range(i + 2, len(chain)):
            if syms[j] in f.free_symbols:
                raise InputError(path, f"{states[i]} depends on {chain[j]}, which is above its successor {succ}")
        g = sp.diff(f, succ_sym)
        if succ_sym in g.free_symbols:
            raise InputError(path, f"{succ} enters nonlinearly (term {_term_with(f, succ_sym)}); it must appear as g*{succ}")
        state_deps = sorted(str(s) for s in g.free_symbols if s in syms)
        if state_deps:
            raise InputError(path, f"the gain on {succ} depends on {', '.join(state_deps)} (term {_term_with(f, succ_sym)}); it must be a constant")
        g_value = numeric_value(g.subs(values))
        if not math.isfinite(g_value) or g_value == 0:
            raise InputError(path, f"the gain on {succ} is {shown(g.subs(values))}, not a nonzero constant; {states[i]}' must depend on {succ}")
        phi = f - g * succ_sym
        if succ_sym in phi.free_symbols and expanded_terms(phi) <= MAX_EXPANDED_TERMS:
            phi = sp.expand(phi, **DISTRIBUTE)
        if succ_sym in phi.free_symbols:
            phi = f.subs(succ_sym, 0)
        if succ_sym in phi.free_symbols:
            raise InputError(path, f"{succ} enters nonlinearly (term {_term_with(f, succ_sym)})")
        gains.append(g)
        phis.append(phi)
    return tuple(gains), tuple(phis)


def _term_with(f: sp.Expr, sym: sp.Symbol) -> str:
    """The terms of ``f`` with ``sym`` in them, for a message (distributed only when cheap)."""
    tidy = sp.expand(f, **DISTRIBUTE) if expanded_terms(f) <= MAX_EXPANDED_TERMS else f
    terms = [t for t in sp.Add.make_args(tidy) if sym in t.free_symbols]
    return shown_expr(sp.Add(*terms) if terms else f)


def _reference(value: Any, params: Mapping[str, sp.Symbol], parameters: Mapping[str, float], n: int,
               duration: float) -> Reference:
    path = "reference"
    if value == "external":
        return Reference(ReferenceKind.EXTERNAL, sp.Integer(0))
    expr = parse_expression(value, {**params, "t": T}, path)
    if T not in expr.free_symbols:
        constant = expr.subs({params[k]: v for k, v in parameters.items()})
        if constant.free_symbols or not math.isfinite(numeric_value(constant)):
            raise InputError(path, f"{shown(value)} is not a number or an expression in t")
        return Reference(ReferenceKind.CONSTANT, expr)
    check_reference(expr, {params[k]: v for k, v in parameters.items()}, n, duration, path)
    return Reference(ReferenceKind.EXPRESSION, expr)
