"""The true plant of the ``simulation:`` section: one definition for the NumPy bench and its C twin.

``f_i + s_i disturbance_i`` with the true parameter values and disturbance scales folded in as SymPy Floats,
and ``lambdify`` of that tree. The NumPy bench (``ftcgen.sim.plant``) calls the
lambdified function; the C plant (``ftcgen.codegen.lower_plant``) prints the same
folded tree and reads the literals of the lambdified text. Both go through
:func:`true_plant`, so the expression they evaluate is the same bit for bit.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence, Union

import numpy as np
from numpy.typing import NDArray

import sympy as sp

from ftcgen.errors import InputError
from ftcgen.model import T, Model, symbol, symbol_values

PlantFunction = Callable[[Union[Sequence[float], NDArray[np.float64]], float], list[float]]


@dataclass(frozen=True)
class TruePlant:
    """dx = f(x, u) of the true plant for one set of true parameter values."""

    exprs: tuple[sp.Expr, ...]  # folded: parameters are Floats; free symbols are states and input
    function: PlantFunction  # lambdify(modules="math") of ``exprs``: f([x_1..x_n], u)

    @property
    def source(self) -> str:
        """The ``return`` line of the lambdified function: the expression Python evaluates."""
        lines = [line.strip() for line in inspect.getsource(self.function).splitlines()]
        return [line for line in lines if line.startswith("return ")][-1]


SCALE = "disturbance_scale."  # prefix of a scale's name: never a YAML identifier (it has a dot)


def scale_symbol(state: str) -> sp.Symbol:
    """The multiplier of the disturbance term of ``state``, folded like a true parameter."""
    return symbol(SCALE + state)


def folded_names(model: Model) -> tuple[str, ...]:
    """What the true plant is folded at: the parameters, then one scale per disturbed state."""
    return (*model.parameters, *(SCALE + s for s in model.states if s in model.simulation.disturbance))


def true_values(model: Model) -> dict[str, float]:
    """The file's values of :func:`folded_names`: true parameters and disturbance scales (default 1)."""
    sim = model.simulation
    scales = {SCALE + s: float(sim.disturbance_scale.get(s, 1.0)) for s in model.states if s in sim.disturbance}
    return {**model.true_parameters, **scales}


def true_dynamics(model: Model) -> tuple[sp.Expr, ...]:
    """``f_i + s_i * disturbance_i`` (s_i: :func:`scale_symbol`), parameters still symbols.

    InputError if a disturbance uses time t.
    """
    sim = model.simulation
    exprs = []
    for name, f in zip(model.states, model.dynamics):
        extra = sim.disturbance.get(name)
        total = f if extra is None else f + scale_symbol(name) * extra
        if T in total.free_symbols:
            # Neither the NumPy bench nor the C twin has time in its plant; refuse rather than guess.
            raise InputError(f"simulation.disturbance.{name}", "uses time t; the true plant must be autonomous")
        exprs.append(total)
    return tuple(exprs)


def true_plant(model: Model, values: Mapping[str, float] | None = None) -> TruePlant:
    """The true plant folded at ``values`` (:func:`folded_names` -> value; default :func:`true_values`).

    A scale missing from ``values`` is 1 (the file's run with other parameters).
    """
    given = true_values(model) if values is None else {**true_values(model), **values}
    subs = symbol_values(given)
    exprs = [e.xreplace(subs) for e in true_dynamics(model)]
    function = sp.lambdify([model.state_symbols, model.input_symbol], exprs, modules="math")
    return TruePlant(tuple(exprs), function)
