"""Validation of the ``sensors:`` section (docs/mathematics.md, the estimator): what the firmware measures.

The rest of the state is estimated in the C: for every measured x_i whose successor
is not measured, from a derivative estimate of x_i. So x1 must be measured and no two
unmeasured states may follow each other (the second would need a second derivative).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping, Sequence

from ftcgen.errors import InputError, shown
from ftcgen.frontend.readers import enum_value, join, kind, mapping, real_number
from ftcgen.model import Estimator, SensorSpec, Simulation

SENSOR_KEYS = ("measured", "estimator", "cutoff_hz", "lipschitz", "counts_per_unit")
TUNING_KEY = {Estimator.DIFFERENCE: "cutoff_hz", Estimator.LEVANT: "lipschitz"}
COUNT_AGREEMENT = 1e-9  # relative: simulation.quantize of a counted state is 1 / counts_per_unit within this
DEFAULT_CUTOFF_HZ = 0.0  # no low-pass: the backward difference alone, as the bench's estimate_velocity


def parse_sensors(value: Any, states: Sequence[str], rate_hz: int) -> SensorSpec:
    """The validated ``sensors:`` section of a model with ``states`` controlled at ``rate_hz``."""
    path = "sensors"
    s = mapping(value, path, ("measured", "estimator"), SENSOR_KEYS)
    measured = _measured(s["measured"], states)
    estimator = enum_value(s["estimator"], Estimator, "sensors.estimator")
    key = TUNING_KEY[estimator]
    for other in TUNING_KEY.values():
        if other != key and other in s:
            owner = next(e for e, k in TUNING_KEY.items() if k == other)
            raise InputError(join(path, other), f"belongs to estimator {owner.value}, not {estimator.value}")
    spec = SensorSpec(measured=measured, estimator=estimator, tuning={})
    targets = [states[i] for i in spec.differentiated(tuple(states))]
    if key not in s and estimator is Estimator.LEVANT and targets:
        raise InputError(join(path, key), "missing (levant needs L, a bound on |x_i''| of each differentiated state)")
    raw = s.get(key, DEFAULT_CUTOFF_HZ)
    tuning = _per_state(raw, join(path, key), targets)
    for state, number in tuning.items():
        where = join(path, key) if not isinstance(raw, dict) else join(join(path, key), state)
        _check_tuning(estimator, number, where, rate_hz)
    counts = _counts_per_unit(s["counts_per_unit"], measured) if "counts_per_unit" in s else {}
    return SensorSpec(measured=measured, estimator=estimator, tuning=tuning, counts_per_unit=counts)


def _counts_per_unit(value: Any, measured: Sequence[str]) -> dict[str, float]:
    """Integer encoders: counts per unit of every measured state (one number, or {state: number} naming each).

    A mix of counted and real sensors is refused: ``_step_counts`` takes every y[k] as a count.
    """
    path = join("sensors", "counts_per_unit")
    if isinstance(value, dict):
        for state in value:
            if state not in measured:
                raise InputError(join(path, state) if isinstance(state, str) else path,
                                 f"is not a measured state (measured: {', '.join(measured)})")
        for state in measured:
            if state not in value:
                raise InputError(join(path, state), "missing (every measured state is counted, or none: "
                                                    "_step_counts takes every y[k] as an integer count)")
        counts = {s: real_number(value[s], join(path, s)) for s in measured}
    else:
        number = real_number(value, path)
        counts = {s: number for s in measured}
    for state, number in counts.items():
        if number <= 0:
            where = join(path, state) if isinstance(value, dict) else path
            raise InputError(where, f"must be > 0 (counts per unit of {state}), got {number:g}")
    return counts


def _measured(value: Any, states: Sequence[str]) -> tuple[str, ...]:
    path = "sensors.measured"
    if not isinstance(value, list) or not value:
        raise InputError(path, f"expected a non-empty list of state names, got {kind(value)}")
    for i, name in enumerate(value):
        if not isinstance(name, str) or name not in states:
            raise InputError(f"{path}[{i}]", f"unknown state {shown(name)}")
        if name in value[:i]:
            raise InputError(f"{path}[{i}]", f"{name} is listed twice")
    if states[0] not in value:
        raise InputError(path, f"must include {states[0]} (x1, the output the controller tracks)")
    for i in range(1, len(states) - 1):
        if states[i] not in value and states[i + 1] not in value:
            raise InputError(path, f"{states[i]} and {states[i + 1]} are both unmeasured; never two unmeasured "
                                   f"states in a row (each estimate comes from the derivative of the state before it)")
    return tuple(value)


def _per_state(value: Any, path: str, targets: Sequence[str]) -> dict[str, float]:
    """A number for every differentiated state, or a {state: number} that names each of them."""
    if not isinstance(value, dict):
        number = real_number(value, path)
        return {t: number for t in targets}
    for state in value:
        if state not in targets:
            what = "is not a measured state whose successor is estimated" if isinstance(state, str) else "is not a state"
            raise InputError(join(path, state), f"{what} (differentiated: {', '.join(targets) or 'none'})")
    for state in targets:
        if state not in value:
            raise InputError(join(path, state), "missing (give a value for every differentiated state)")
    return {t: real_number(value[t], join(path, t)) for t in targets}


def _check_tuning(estimator: Estimator, number: float, path: str, rate_hz: int) -> None:
    if estimator is Estimator.LEVANT:
        if number <= 0:
            raise InputError(path, f"must be > 0, got {number:g}")
        return
    nyquist = rate_hz / 2
    if number < 0:
        raise InputError(path, f"must be >= 0 (0: no low-pass), got {number:g}")
    if number >= nyquist:
        raise InputError(path, f"must be below the Nyquist rate rate_hz / 2 = {nyquist:g} Hz, got {number:g}")


def check_simulation(spec: SensorSpec, sim: Simulation) -> None:
    """The bench's sensors must describe the measured states: the C estimates the others."""
    if sim.estimate_velocity:
        state = next(iter(sim.estimate_velocity))
        raise InputError(f"simulation.estimate_velocity.{state}",
                         "cannot be used with sensors: (the generated C estimates the unmeasured states)")
    for section, entries in (("quantize", sim.quantize), ("noise", sim.noise)):
        for state in _unmeasured(entries, spec.measured):
            raise InputError(f"simulation.{section}.{state}", f"{state} is not in sensors.measured")
    for state, counts in spec.counts_per_unit.items():
        step = sim.quantize.get(state)
        if step is not None and not math.isclose(step * counts, 1.0, rel_tol=COUNT_AGREEMENT):
            raise InputError(f"simulation.quantize.{state}",
                             f"must be one count, 1 / sensors.counts_per_unit.{state} = {1.0 / counts:.9g}, "
                             f"got {step:.9g} (or leave it out: the counts set it)")


def with_counts(spec: SensorSpec, sim: Simulation) -> Simulation:
    """The bench's sensors of an integer encoder quantise to its count: quantize = 1 / counts_per_unit.

    A ``simulation.quantize`` the file gives for a counted state agrees with it (``check_simulation``); the
    count itself is what the bench quantises by, so the counts fed to ``_step_counts`` are whole numbers.
    """
    if not spec.counts_per_unit:
        return sim
    return replace(sim, quantize={**sim.quantize, **{s: 1.0 / c for s, c in spec.counts_per_unit.items()}})


def _unmeasured(entries: Mapping[str, float], measured: Sequence[str]) -> list[str]:
    return [s for s in entries if s not in measured]
