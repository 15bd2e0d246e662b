"""Validation of the ``sensors:`` section (docs/mathematics.md, the estimator): what the firmware measures.

The rest of the state is estimated in the C: for every measured x_i whose successor
is not measured, from a derivative estimate of x_i. So x1 must be measured and no two
unmeasured states may follow each other (the second would need a second derivative).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from ftcgen.errors import InputError, shown
from ftcgen.frontend.readers import enum_value, join, kind, mapping, real_number
from ftcgen.model import Estimator, SensorSpec, Simulation

SENSOR_KEYS = ("measured", "estimator", "cutoff_hz", "lipschitz")
TUNING_KEY = {Estimator.DIFFERENCE: "cutoff_hz", Estimator.LEVANT: "lipschitz"}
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
    return SensorSpec(measured=measured, estimator=estimator, tuning=tuning)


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


def _unmeasured(entries: Mapping[str, float], measured: Sequence[str]) -> list[str]:
    return [s for s in entries if s not in measured]
