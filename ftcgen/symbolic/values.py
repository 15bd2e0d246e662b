"""Only values C can hold reach C: no infinities, NaN, complex numbers or unevaluated objects.

SymPy folds a parameter into an expression without complaint: with ``m = 1``,
``1/(m - 1)`` becomes ``zoo``, ``sqrt(m - 2)`` becomes ``I`` and ``atan(1/(m - 1))``
an ``AccumBounds``; none of them is a C number, and the printer would emit them as
text that does not compile (or a tool would crash converting them to float).
:func:`check_model_values` runs at admission, before anything is derived or printed,
and refuses such a model with one line naming the key, the value and why.

The generators x*_i, u* are checked later, where they exist: :func:`check_generators`
evaluates the derived jets along the reference over the simulated duration (at every
controller tick, up to :data:`MAX_SAMPLES`) and refuses the first one that is not a
finite real number.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
import sympy as sp

from ftcgen.errors import InputError
from ftcgen.model import T, Model, ReferenceKind, symbol

MAX_SAMPLES = 200_000  # reference samples the generator check evaluates (vectorised NumPy)

# What SymPy produces where a real value does not exist; any of these in a folded tree is not C.
_UNEVALUATED = (sp.AccumBounds, sp.Piecewise, sp.Subs, sp.Derivative, sp.Integral, sp.Limit, sp.Order)


def why_not_c(value: sp.Basic) -> str | None:
    """Why the folded ``value`` is no C value ("infinite", "complex", ...), or None when it is one.

    ``value`` may still contain states (``x2 + zoo``): only its constant parts are judged.
    """
    if value.has(sp.zoo, sp.oo, -sp.oo) or value.is_infinite:
        return "infinite"
    if value.has(sp.nan):
        return "not a number (NaN)"
    for special in _UNEVALUATED:
        if value.has(special):
            return f"undefined (SymPy leaves an unevaluated {special.__name__})"
    if value.has(sp.I) or value.is_extended_real is False:
        return "complex (not a real number)"
    if not value.free_symbols:
        try:
            number = complex(sp.N(value, 30))
        except (TypeError, ValueError, ArithmeticError):
            return "not a number SymPy can evaluate"
        if number.imag != 0:
            return "complex (not a real number)"
        if not math.isfinite(number.real):
            return "infinite"
    return None


def _postorder(expr: sp.Basic) -> list[sp.Basic]:
    """Distinct subexpressions, each after its arguments (iterative: a deep tree cannot recurse)."""
    seen: set[sp.Basic] = set()
    order: list[sp.Basic] = []
    stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if done:
            order.append(node)
        elif node not in seen:
            seen.add(node)
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in seen)
    return order


def _shown_values(names: Iterable[sp.Symbol], values: Mapping[sp.Symbol, sp.Expr]) -> str:
    return ", ".join(f"{s} = {float(values[s]):g}" for s in sorted(names, key=str))


def check_expression(expr: sp.Expr, values: Mapping[sp.Symbol, sp.Expr], key: str, what: str = "") -> None:
    """InputError at ``key`` when folding ``values`` into ``expr`` leaves a value C cannot hold.

    The smallest subexpression to blame is found bottom-up: the first one (in
    post-order) whose folded value fails, so ``atan(1/(m - 1))`` blames ``1/(m - 1)``.
    ``what`` qualifies the values ("the true " for ``simulation.parameters``).
    """
    folded_names = set(values)
    for node in _postorder(expr):
        used = node.free_symbols & folded_names
        if not used or node.is_Symbol:
            continue
        why = why_not_c(node.xreplace(values))
        if why is not None:
            raise InputError(key, f"{what}{_shown_values(used, values)} makes {node} {why}")
    why = why_not_c(expr.xreplace(values))
    if why is not None:
        raise InputError(key, f"{expr} is {why}")


def check_model_values(model: Model) -> None:
    """Every expression of ``model`` folded at its nominal and its true parameters (see the module)."""
    nominal = model.parameter_values
    for name, f in zip(model.states, model.dynamics):
        check_expression(f, nominal, f"dynamics.{name}")
    if model.reference.kind is not ReferenceKind.EXTERNAL:
        check_expression(model.reference.expr, nominal, "reference")
    true = {symbol(k): sp.Float(v) for k, v in model.true_parameters.items()}
    overridden = bool(model.simulation.parameters)
    for name, f in zip(model.states, model.dynamics):
        if overridden:
            check_expression(f, true, f"dynamics.{name}", "with simulation.parameters, ")
        extra = model.simulation.disturbance.get(name)
        if extra is not None:
            check_expression(extra, true, f"simulation.disturbance.{name}")
    check_operating_point(model)
    check_initial_state(model)


def check_initial_state(model: Model) -> None:
    """The true plant (with its disturbance) at ``simulation.x0`` and u = 0: where the run starts, it must exist."""
    x0 = model.simulation.x0
    if x0 is None:
        return  # the run starts at x*(0), which the generator check covers
    sim = model.simulation
    at = {**{symbol(k): sp.Float(v) for k, v in model.true_parameters.items()},
          **{s: sp.Float(v) for s, v in zip(model.state_symbols, x0)}, model.input_symbol: sp.Integer(0)}
    for name, f in zip(model.states, model.dynamics):
        total = f + sim.disturbance[name] if name in sim.disturbance else f
        why = why_not_c(total.xreplace(at))
        if why is not None:
            where = ", ".join(f"{s} = {v:g}" for s, v in zip(model.states, x0))
            raise InputError("simulation.x0", f"the true plant's {name}' = {total} is {why} at the initial state ({where})")


def check_operating_point(model: Model) -> None:
    """phi_i at the set-point's equilibrium (a constant reference): x*_1 = y_r, x*_{i+1} = -phi_i / g_i.

    Exact SymPy arithmetic (no simplify, whose cost has no bound), so ``log(0)`` is
    ``zoo`` here and is refused, not rounded.
    """
    if model.reference.kind is not ReferenceKind.CONSTANT:
        return
    values = model.parameter_values
    point: dict[sp.Symbol, sp.Expr] = {}
    x = model.reference.expr.xreplace(values)
    for i, (sym, g, phi) in enumerate(zip(model.state_symbols, model.gains, model.phis)):
        point[sym] = x
        at = phi.xreplace(values).xreplace(point)
        why = why_not_c(at)
        if why is not None:
            where = ", ".join(f"{s} = {_number(v)}" for s, v in point.items())
            raise InputError(f"dynamics.{model.states[i]}", f"at the operating point of the constant reference "
                                                            f"({where}) phi_{i + 1} = {model.phis[i]} is {why}")
        x = -at / g.xreplace(values)


def _number(value: sp.Expr) -> str:
    try:
        return f"{float(value):g}"
    except (TypeError, ValueError):
        return str(value)


# ------------------------------------------------------------------ generators along the reference


def sample_times(duration: float, rate_hz: int) -> np.ndarray:
    """The controller ticks of a run, t = k / rate for k = 0 .. duration * rate (evenly thinned past MAX_SAMPLES)."""
    ticks = int(math.floor(duration * rate_hz + 1e-9)) + 1
    k = np.arange(ticks, dtype=np.float64) if ticks <= MAX_SAMPLES else np.linspace(0.0, ticks - 1, MAX_SAMPLES)
    return k / rate_hz


def chained(args: Sequence[sp.Symbol], defs: Sequence[tuple[sp.Symbol, sp.Expr]],
            outputs: Sequence[sp.Expr]) -> Callable[..., list[object]]:
    """One NumPy function of ``args`` that assigns ``defs`` in order, then returns ``outputs``."""
    return sp.lambdify(list(args), list(outputs), modules="numpy", cse=lambda exprs: (list(defs), list(exprs)))


def first_bad(values: Sequence[object], shape: int) -> tuple[int, int] | None:
    """(output, sample) of the earliest sample where an output is not a finite real number, or None."""
    found: tuple[int, int] | None = None
    for j, v in enumerate(values):
        a = np.broadcast_to(np.asarray(v), (shape,))
        bad = ~np.isfinite(a) if not np.iscomplexobj(a) else ~(np.isfinite(a) & (a.imag == 0))
        if bad.any() and (found is None or int(np.argmax(bad)) < found[1]):
            found = j, int(np.argmax(bad))
    return found
