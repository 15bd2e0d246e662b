"""Validation of the ``controller:`` section."""

from __future__ import annotations

import math
from typing import Any, Mapping

from ftcgen.errors import InputError, raise_all, shown
from ftcgen.model import (Baseline, CodegenOptions, Controller, Coordinates, Discretisation, Disturbance,
                          FollowingError, GainSource, Law, Scalar, Spow, Trig)
from ftcgen.frontend.readers import enum_value, key_problems, kind, number_list, real_number, whole_number

MAX_RATE_HZ = 10_000_000

CONTROLLER_KEYS = (
    "coordinates", "K", "poles", "closed_loop_poles", "tau", "ell", "rate_hz", "scalar", "u_limits", "law", "kp", "kd", "horizon", "spow", "trig", "reanchor_ticks",
    "u_rate_limit", "following_error", "discretisation", "disturbance", "disturbance_bandwidth",
)
MAX_PREDICTIVE_ORDER = 4  # docs/simulation.md, baselines: the r = 0 predictive law is stable only up to rho = 4
LAW_KEYS = {Law.PD: ("kp", "kd"), Law.PREDICTIVE: ("horizon",), Law.FTC: ()}  # required by that law


def controller_key_problems(c: dict[Any, Any]) -> list[InputError]:
    """Every unknown or missing key of ``controller:``: tau, ell, one gain source, the law's own gains."""
    problems = key_problems(c, "controller", ("tau", "ell"), CONTROLLER_KEYS)
    given = [s.value for s in GainSource if s.value in c]
    if len(given) != 1:
        got = f" (got {' and '.join(given)})" if given else ""
        problems.append(InputError("controller", f"give exactly one of K, poles or closed_loop_poles{got}"))
    law = next((m for m in Law if m.value == c.get("law", Law.FTC.value)), None)
    if law is not None:
        problems += [InputError(f"controller.{key}", f"missing (needed by law: {law.value})")
                     for key in LAW_KEYS.get(law, ()) if key not in c]
    return problems


def parse_controller(value: Any, n: int) -> tuple[Controller, CodegenOptions, Baseline]:
    """The ``controller:`` section by role: the law's settings, code-generation options, the bench's baseline."""
    if not isinstance(value, dict):
        raise InputError("controller", f"expected a mapping, got {kind(value)}")
    raise_all(controller_key_problems(value))
    c = value
    source = next(s for s in GainSource if s.value in c)
    K = _gains(c["K"], n) if source is GainSource.K else ()
    poles = _poles(c[source.value], n, f"controller.{source.value}") if source is not GainSource.K else ()
    tau = real_number(c["tau"], "controller.tau")
    if not (-1.0 / n < tau <= 0.0):
        raise InputError("controller.tau", f"must be in ({-1.0 / n:g}, 0], got {tau:g}")
    ell = real_number(c["ell"], "controller.ell")
    if ell < 1.0:
        raise InputError("controller.ell", f"must be >= 1, got {ell:g}")
    rate = whole_number(c.get("rate_hz", 1000), "controller.rate_hz", 1, MAX_RATE_HZ,
                        f"a positive whole number of Hz up to {MAX_RATE_HZ}")
    limits = c.get("u_limits")
    if limits is not None:
        lo, hi = number_list(limits, "controller.u_limits", 2)
        if lo > hi:
            raise InputError("controller.u_limits", f"lower limit {lo:g} is above upper limit {hi:g}")
        limits = (lo, hi)
    law = enum_value(c.get("law", "ftc"), Law, "controller.law")
    coordinates = enum_value(c.get("coordinates", "chain"), Coordinates, "controller.coordinates")
    disturbance, bandwidth = _disturbance(c, coordinates)
    controller = Controller(
        coordinates=coordinates,
        K=K,
        tau=tau,
        ell=ell,
        rate_hz=rate,
        u_limits=limits,
        gain_source=source,
        poles=poles,
        u_rate_limit=_rate_limit(c.get("u_rate_limit")),
        following_error=_following_error(c.get("following_error")),
        discretisation=enum_value(c.get("discretisation", "explicit"), Discretisation, "controller.discretisation"),
        disturbance=disturbance,
        disturbance_bandwidth=bandwidth,
    )
    codegen = CodegenOptions(
        scalar=enum_value(c.get("scalar", "double"), Scalar, "controller.scalar"),
        spow=enum_value(c.get("spow", "libm"), Spow, "controller.spow"),
        trig=enum_value(c.get("trig", "exact"), Trig, "controller.trig"),
        reanchor_ticks=_reanchor(c.get("reanchor_ticks", 64)),
    )
    return controller, codegen, Baseline(law=law, **_baseline_gains(c, law, n))


def _disturbance(c: Mapping[str, Any], coordinates: Coordinates) -> tuple[Disturbance, float | None]:
    """``disturbance`` and its optional ``disturbance_bandwidth`` (rad/s, > 0); chain coordinates only."""
    disturbance = enum_value(c.get("disturbance", "none"), Disturbance, "controller.disturbance")
    bandwidth = None
    if "disturbance_bandwidth" in c:
        if disturbance is Disturbance.NONE:
            raise InputError("controller.disturbance_bandwidth", "needs controller.disturbance: integral or observer")
        bandwidth = real_number(c["disturbance_bandwidth"], "controller.disturbance_bandwidth")
        if not (math.isfinite(bandwidth) and bandwidth > 0):
            raise InputError("controller.disturbance_bandwidth", f"must be a finite number of rad/s > 0, got {bandwidth:g}")
    if disturbance is not Disturbance.NONE and coordinates is not Coordinates.CHAIN:
        # the gains are derived in the chain's scaled coordinates (docs/disturbance.md)
        raise InputError("controller.disturbance", f"{disturbance.value} needs coordinates: chain")
    drive = [k for k in ("u_rate_limit", "following_error") if c.get(k) is not None]
    if disturbance is not Disturbance.NONE and drive:
        # the estimate moves with the law's saturated u, while these change the u applied after it
        raise InputError("controller.disturbance", f"{disturbance.value} cannot be combined with "
                                                   f"controller.{drive[0]} yet (docs/disturbance.md, limits)")
    return disturbance, bandwidth


def _rate_limit(value: Any) -> float | None:
    """``u_rate_limit``: a positive finite slew rate of u, units of u per second (None: no limit)."""
    if value is None:
        return None
    rate = real_number(value, "controller.u_rate_limit")
    if not rate > 0:
        raise InputError("controller.u_rate_limit", f"must be > 0 (units of u per second), got {rate:g}")
    return rate


def _following_error(value: Any) -> FollowingError | None:
    """``following_error: {limit, time}``: |e| bound (> 0, units of the output) and time (>= 0 s); None: no trip."""
    if value is None:
        return None
    path = "controller.following_error"
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping with limit and time, got {kind(value)}")
    raise_all(key_problems(value, path, ("limit", "time"), ()))
    limit = real_number(value["limit"], f"{path}.limit")
    if not limit > 0:
        raise InputError(f"{path}.limit", f"must be > 0 (a bound on |y - y_r|), got {limit:g}")
    time = real_number(value["time"], f"{path}.time")
    if not time >= 0:
        raise InputError(f"{path}.time", f"must be >= 0 s, got {time:g}")
    return FollowingError(limit, time)


MAX_TABLE_ROWS = 4096  # 2 x 4096 reals: 64 KB of flash in double, already more than many parts spare


def _reanchor(value: Any) -> int:
    """Rows N of the sin/cos table of ``trig: recurrence`` (the key keeps its first-round name)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1 or value > MAX_TABLE_ROWS or value & (value - 1):
        raise InputError("controller.reanchor_ticks", f"must be a power of two in 1..{MAX_TABLE_ROWS} (rows of the "
                                                      f"recurrence's sin/cos table, 2 reals each), got {shown(value)}")
    return value


def _baseline_gains(c: Mapping[str, Any], law: Law, n: int) -> dict[str, float | None]:
    """kp, kd (pd) and horizon (predictive): required by their law, optional otherwise."""
    gains: dict[str, float | None] = {}
    for key in ("kp", "kd", "horizon"):
        value = real_number(c[key], f"controller.{key}") if key in c else None
        if value is not None and (value < 0 or (key != "kd" and value == 0)):
            raise InputError(f"controller.{key}", f"must be {'>= 0' if key == 'kd' else '> 0'}, got {value:g}")
        gains[key] = value
    if law is Law.PREDICTIVE and n > MAX_PREDICTIVE_ORDER:
        raise InputError("controller.law", f"predictive is stable only up to relative degree {MAX_PREDICTIVE_ORDER}; this model has n = {n}")
    return gains


def _gains(value: Any, n: int) -> tuple[float, ...]:
    return number_list(value, "controller.K", n)


def _poles(value: Any, n: int, path: str) -> tuple[complex, ...]:
    if not isinstance(value, list):
        raise InputError(path, f"expected a list of {n} poles, got {kind(value)}")
    if len(value) != n:
        raise InputError(path, f"expected {n} poles (one per state), got {len(value)}")
    poles = []
    for i, p in enumerate(value):
        if isinstance(p, list):
            re_, im = number_list(p, f"{path}[{i}]", 2)
            poles.append(complex(re_, im))
        else:
            poles.append(complex(real_number(p, f"{path}[{i}]")))
    for i, p in enumerate(poles):
        if p.real >= 0:
            raise InputError(f"{path}[{i}]", f"pole {p} is not in the open left half-plane")
    if sorted((p.real, p.imag) for p in poles) != sorted((p.real, -p.imag) for p in poles):
        raise InputError(path, "complex poles must come in conjugate pairs ([re, im] and [re, -im])")
    return tuple(poles)
