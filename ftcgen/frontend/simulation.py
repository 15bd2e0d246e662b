"""Validation of the ``simulation:`` section (the true plant and sensors of the bench)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import sympy as sp

from ftcgen.errors import InputError, raise_all, shown
from ftcgen.frontend.expr import parse_expression
from ftcgen.model import MAX_DELAY_TICKS, Simulation, VelocityEstimate, VerdictThresholds
from ftcgen.frontend.readers import join, key_problems, kind, mapping, number_list, real_number, whole_number

MAX_SUBSTEPS = 10_000
MAX_SWINGS = 1_000_000
VERDICT_KEYS = ("tolerance", "tolerance_pct", "diverge_factor", "limit_fraction", "swings")  # VerdictThresholds
SIMULATION_KEYS = (
    "duration", "x0", "substeps", "parameters", "disturbance", "disturbance_scale", "input_bias",
    "input_gain", "delay_ticks", "quantize", "estimate_velocity", "noise", "seed",
    *VERDICT_KEYS,
)
STATE_MAPS = ("disturbance", "quantize", "estimate_velocity", "noise")  # keyed by state names
VELOCITY_KEYS = (("of",), ("cutoff_hz",))  # required, optional keys of one estimate_velocity entry


def simulation_key_problems(s: dict[Any, Any], parameters: Sequence[str] | None, states: Sequence[str]) -> list[InputError]:
    """Every unknown or missing key of ``simulation:`` and of its per-state and per-parameter maps.

    ``parameters`` None: the model's parameters are themselves malformed; their overrides are not checked here.
    """
    problems = key_problems(s, "simulation", (), SIMULATION_KEYS)
    if parameters is not None and isinstance(s.get("parameters"), dict):
        problems += key_problems(s["parameters"], "simulation.parameters", (), parameters, "parameter")
    for section in STATE_MAPS:
        entries = s.get(section)
        if isinstance(entries, dict):
            problems += key_problems(entries, f"simulation.{section}", (), states, "state")
    velocity = s.get("estimate_velocity")
    for key, entry in velocity.items() if isinstance(velocity, dict) else ():
        if isinstance(entry, dict):
            problems += key_problems(entry, join("simulation.estimate_velocity", key), *VELOCITY_KEYS)
    return problems


def parse_simulation(value: Any, parameters: Mapping[str, float], states: Sequence[str], names: Mapping[str, sp.Expr]) -> Simulation:
    path = "simulation"
    if value is None:
        value = {}
    s = mapping(value, path, (), SIMULATION_KEYS)
    duration = real_number(s.get("duration", 4.0), "simulation.duration")
    if duration <= 0:
        raise InputError("simulation.duration", f"must be > 0, got {duration:g}")
    x0 = number_list(s["x0"], "simulation.x0", len(states)) if "x0" in s else None
    substeps = _substeps(s.get("substeps", "auto"))
    seed = whole_number(s.get("seed", 0), "simulation.seed", 0, 2**64 - 1, "a whole number in 0..2^64-1")
    overrides = _state_map(s.get("parameters"), "simulation.parameters", parameters, "parameter")
    disturbance = {
        k: parse_expression(v, names, join("simulation.disturbance", k))
        for k, v in _state_map(s.get("disturbance"), "simulation.disturbance", states, "state").items()
    }
    scale = {k: real_number(v, join("simulation.disturbance_scale", k))
             for k, v in _state_map(s.get("disturbance_scale"), "simulation.disturbance_scale", states, "state").items()}
    for key in scale:
        if key not in disturbance:
            raise InputError(join("simulation.disturbance_scale", key), "scales the disturbance term of this "
                                                                        "state, and simulation.disturbance has none")
    return Simulation(
        duration=duration,
        x0=x0,
        substeps=substeps,
        parameters={k: real_number(v, join("simulation.parameters", k)) for k, v in overrides.items()},
        disturbance=disturbance,
        disturbance_scale=scale,
        input_bias=real_number(s.get("input_bias", 0.0), "simulation.input_bias"),
        input_gain=real_number(s.get("input_gain", 1.0), "simulation.input_gain"),
        delay_ticks=whole_number(s.get("delay_ticks", 0), "simulation.delay_ticks", 0, MAX_DELAY_TICKS,
                                 f"a whole number in 0..{MAX_DELAY_TICKS}"),
        quantize=_positive_map(s.get("quantize"), "simulation.quantize", states, strict=True),
        estimate_velocity=_velocity(s.get("estimate_velocity"), states),
        noise=_positive_map(s.get("noise"), "simulation.noise", states, strict=False),
        seed=seed,
        verdict=_verdict(s),
    )


def _verdict(s: Mapping[str, Any]) -> VerdictThresholds:
    """The thresholds of the run's verdict (``ftcgen.sim.verdict``); a key left out keeps its default."""
    d = VerdictThresholds()
    return VerdictThresholds(
        tolerance=_bounded(s, "tolerance", 0.0, 0.0, None) if "tolerance" in s else None,
        tolerance_pct=_bounded(s, "tolerance_pct", d.tolerance_pct, 0.0, None),
        diverge_factor=_bounded(s, "diverge_factor", d.diverge_factor, 1.0, None, closed=True),
        limit_fraction=_bounded(s, "limit_fraction", d.limit_fraction, 0.0, 1.0),
        swings=whole_number(s.get("swings", d.swings), "simulation.swings", 1, MAX_SWINGS,
                            f"a whole number in 1..{MAX_SWINGS}"),
    )


def _bounded(s: Mapping[str, Any], key: str, default: float, low: float, high: float | None,
             closed: bool = False) -> float:
    """``simulation.<key>`` as a number above ``low`` (at least, if ``closed``) and at most ``high``."""
    if key not in s:
        return default
    path = f"simulation.{key}"
    number = real_number(s[key], path)
    if number < low or (number == low and not closed):
        raise InputError(path, f"must be {'>=' if closed else '>'} {low:g}, got {number:g}")
    if high is not None and number > high:
        raise InputError(path, f"must be <= {high:g}, got {number:g}")
    return number


def _substeps(value: Any) -> int | None:
    """``auto`` (None: the stiffness guard chooses) or an explicit count."""
    if value == "auto":
        return None
    return whole_number(value, "simulation.substeps", 1, MAX_SUBSTEPS, f"auto or a whole number in 1..{MAX_SUBSTEPS}")


def _state_map(value: Any, path: str, allowed: Sequence[str] | Mapping[str, float], what: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping, got {kind(value)}")
    raise_all(key_problems(value, path, (), list(allowed), what))
    return dict(value)


def _positive_map(value: Any, path: str, states: Sequence[str], strict: bool) -> dict[str, float]:
    result = {}
    for key, v in _state_map(value, path, states, "state").items():
        number = real_number(v, join(path, key))
        if number < 0 or (strict and number == 0):
            raise InputError(join(path, key), f"must be {'>' if strict else '>='} 0, got {number:g}")
        result[key] = number
    return result


def _velocity(value: Any, states: Sequence[str]) -> dict[str, VelocityEstimate]:
    path = "simulation.estimate_velocity"
    result = {}
    for key, spec in _state_map(value, path, states, "state").items():
        where = join(path, key)
        entry = mapping(spec, where, *VELOCITY_KEYS)
        of = entry["of"]
        if of not in states or of == key:
            raise InputError(f"{where}.of", f"must name another state, got {shown(of)}")
        cutoff = real_number(entry.get("cutoff_hz", 0), f"{where}.cutoff_hz")
        if cutoff < 0:
            raise InputError(f"{where}.cutoff_hz", f"must be >= 0, got {cutoff:g}")
        result[key] = VelocityEstimate(of=of, cutoff_hz=cutoff)
    return result
