"""The key-presence pass: every missing and unknown key of a model file, in one run.

It runs before any value is validated. Presence problems are independent of each
other (a misspelt ``taux`` does not change whether ``ell`` is there), so all of them
are reported together, one line each (``errors.InputErrors``). What comes after
(types, ranges, the model class) stops at the first problem: a later check may rely
on an earlier value, and reporting on a value that failed would be noise.

The key sets are those of the sections' own parsers (``controller``,
``simulation``); a section that is not a mapping, or whose names (states,
parameters) are malformed, is left to its parser, which names that problem.
"""

from __future__ import annotations

from typing import Any, Sequence

from ftcgen.errors import InputError, raise_all
from ftcgen.frontend.controller import controller_key_problems
from ftcgen.frontend.readers import identifier, key_problems
from ftcgen.frontend.schema import CONTROLLER, SIMULATION, TOP
from ftcgen.frontend.simulation import simulation_key_problems
from ftcgen.frontend.units import unit_names, units_key_problems

# What a missing key is, from the schema's descriptions (one text for editors, init and this).
_DESCRIBED = {**{k: v for k, v in TOP.items()}, **{f"controller.{k}": v for k, v in CONTROLLER.items()},
              **{f"simulation.{k}": v for k, v in SIMULATION.items()}}


def check_keys(raw: Any, required: Sequence[str], optional: Sequence[str]) -> None:
    """Raise every key-presence problem of the file at once; nothing if there is none."""
    if not isinstance(raw, dict):
        return  # the parser's "expected a mapping" is the one problem
    problems = key_problems(raw, "", required, optional)
    states = _names(raw.get("states"))
    parameters = _parameter_names(raw.get("parameters"))
    if states is not None and isinstance(raw.get("dynamics"), dict):
        problems += key_problems(raw["dynamics"], "dynamics", states, ())
    if isinstance(raw.get("controller"), dict):
        problems += controller_key_problems(raw["controller"])
    if states is not None and isinstance(raw.get("simulation"), dict):
        problems += simulation_key_problems(raw["simulation"], parameters, states)
    input_name = raw.get("input")
    if states is not None and parameters is not None and isinstance(input_name, str) and _all_names([input_name]) \
            and len({*states, input_name, *parameters}) == len(states) + 1 + len(parameters):
        # the names units may use are only known once they are valid and distinct (else their parser says so)
        problems += units_key_problems(raw.get("units"), unit_names(states, input_name, parameters))
    raise_all([_described(p) for p in problems])


def _described(error: InputError) -> InputError:
    """``controller.tau: missing (finite-time exponent in ...)``: what to write, where the schema says."""
    node = _DESCRIBED.get(error.path)
    if error.problem != "missing" or node is None or "description" not in node:
        return error
    return InputError(error.path, f"missing ({node['description']})")


def _names(value: Any) -> list[str] | None:
    """The state names when ``states`` is a list of distinct valid names, else None (its parser reports it)."""
    if isinstance(value, list) and value and _all_names(value) and len(set(value)) == len(value):
        return list(value)
    return None


def _parameter_names(value: Any) -> list[str] | None:
    if value is None:
        return []
    if isinstance(value, dict) and _all_names(list(value)):
        return list(value)
    return None


def _all_names(values: list[Any]) -> bool:
    try:
        for v in values:
            identifier(v, "")
    except InputError:
        return False
    return True
