"""The C ``_set_params`` acceptance rule, evaluated in Python in the scalar type (docs/c-api.md).

``ftcgen generate`` (and every load) refuses a model whose defaults ``<name>_init``
would refuse, and every constant that does not fit the scalar type, so that a
generated controller always starts. To decide that without a C compiler, this
module evaluates the rule of ``<name>_derive`` (templates/controller.c.jinja) on
NumPy float32/float64 scalars, in the C's operation order, from the constants as
the C literals hold them (:func:`c_value`: the value rounded once to the type).
IEEE arithmetic in the same order gives the same bits, so the verdicts agree
(tests/codegen/test_acceptance.py compares them with the compiled C on random and
edge-case sets). The C is assumed built in ISO mode (``-std=c99``: no contraction
of ``a + b * c`` into a fused multiply-add), as the emitted fragments do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ftcgen.errors import InputError
from ftcgen.model import (FAST_POWER_MIN_EXPONENT, LEVANT_LAMBDA0, LEVANT_LAMBDA1, Coordinates, Estimator, Model,
                          Scalar, Spow, symbol)
from ftcgen.symbolic.disturbance import disturbance_design
from ftcgen.symbolic.linearize import charpoly_affine, linearize
from ftcgen.symbolic.weights import chain_weights, nominal_chain_weights

DTYPES: dict[Scalar, type[np.floating]] = {Scalar.DOUBLE: np.float64, Scalar.FLOAT: np.float32}


def c_value(value: float, scalar: Scalar) -> np.floating:
    """``value`` as a C literal of the scalar type holds it: rounded once to nearest (inf on overflow)."""
    with np.errstate(over="ignore", under="ignore"):
        return DTYPES[scalar](value)


def fits(value: float, scalar: Scalar) -> bool:
    """A constant the type can hold: finite there, and 0 or a normal number (not flushed or subnormal)."""
    v = c_value(value, scalar)
    return bool(np.isfinite(v)) and (value == 0 or bool(abs(v) >= np.finfo(v.dtype).tiny))


def law_constants(model: Model) -> tuple[tuple[float, ...], float]:
    """The chain weights c_1..c_n and 1/G as the C literals print them (before rounding to the type)."""
    weights, G = nominal_chain_weights(model)
    return tuple(float(w) for w in weights), 1.0 / G


def physical_polynomial(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """(a0, M) of the physical-coordinates rule: poly[i] = a0[i] + sum_j M[i, j] (gain k_j scale_j).

    The C prints these numbers (``lower_controller``) and skips the terms with M[i, j] = 0.
    """
    return charpoly_affine(*linearize(model))


LEVANT_FIELDS = ("lc", "lb", "lb2", "lstep")  # <name>_derived: h^2 l0 L, h l1 sqrt(L), h^2 l1^2 L, h l0 L


def tuning_constants(rate_hz: int) -> dict[str, float]:
    """The literals the C's estimator settings are checked against or multiplied by (before rounding)."""
    h = 1.0 / rate_hz
    return {"nyquist": rate_hz / 2.0, "minus_2pi_h": -2.0 * math.pi * h,
            "lc": h * h * LEVANT_LAMBDA0, "lb": h * LEVANT_LAMBDA1, "lb2": h * h * LEVANT_LAMBDA1 * LEVANT_LAMBDA1,
            "lstep": h * LEVANT_LAMBDA0}


@dataclass(frozen=True)
class Refusal:
    """Why ``_set_params`` refuses a set: the params field (``tau``, ``ell``, ``u_limits``, ``K``, ``cutoff_hz``,
    ``lipschitz``), the entry of a per-state setting (else None) and a sentence."""

    field: str
    why: str
    entry: int | None = None


class SetParamsRule:
    """``<name>_derive`` of one model in its scalar type, from the constants the C holds."""

    def __init__(self, model: Model) -> None:
        self.scalar = model.codegen.scalar
        self.t = DTYPES[self.scalar]
        self.n = model.n
        # the float fast powers take exponents >= 2^-5: 1 + n tau, the least p_i, must reach it
        self.min_degree = c_value(FAST_POWER_MIN_EXPONENT, self.scalar) \
            if self.scalar is Scalar.FLOAT and model.codegen.spow is not Spow.LIBM else None
        self.spow = model.codegen.spow.value
        weights, inv_G = law_constants(model)
        self.weights = [c_value(w, self.scalar) for w in weights]
        self.inv_G = c_value(inv_G, self.scalar)
        self.a0: list[np.floating] = []
        self.M: list[list[tuple[int, np.floating]]] = []
        if model.controller.coordinates is Coordinates.PHYSICAL:
            a0, M = physical_polynomial(model)
            self.a0 = [c_value(float(a), self.scalar) for a in a0]
            self.M = [[(j, c_value(float(m), self.scalar)) for j, m in enumerate(row) if m != 0] for row in M]
        spec = model.sensors
        self.tuning_field = spec.field if spec is not None else ""
        self.tuning0 = spec.values(model.states) if spec is not None else ()
        self.levant = spec is not None and spec.estimator is Estimator.LEVANT
        self.tuning_consts = {k: c_value(v, self.scalar) for k, v in tuning_constants(model.controller.rate_hz).items()}
        self.drive = DriveRule(model)

    def accepts(self, K: Sequence[float], tau: float, ell: float, u_min: float, u_max: float,
                u_safe: float = 0.0, tuning: Sequence[float] | None = None, **drive: float) -> bool:
        return self.refusal(K, tau, ell, u_min, u_max, u_safe, tuning, **drive) is None

    def refusal(self, K: Sequence[float], tau: float, ell: float, u_min: float, u_max: float,
                u_safe: float = 0.0, tuning: Sequence[float] | None = None, **drive: float) -> Refusal | None:
        """None when the C accepts the set, else the first check that fails, in the C's order.

        ``tuning``: the estimator's settings (``cutoff_hz`` or ``lipschitz`` per differentiated
        state, the params member's order); None: the file's. ``drive``: the drive features'
        params members (``u_rate_limit``, ``fe_limit``, ``fe_time``) when the model has them;
        a missing one is the file's (:class:`DriveRule`).
        """
        refused = self._law_refusal(K, tau, ell, u_min, u_max, u_safe, tuning)
        return refused if refused is not None else self.drive.refusal(**drive)

    def _law_refusal(self, K: Sequence[float], tau: float, ell: float, u_min: float, u_max: float,
                     u_safe: float, tuning: Sequence[float] | None) -> Refusal | None:
        t, n = self.t, self.n
        with np.errstate(all="ignore"):
            k = [t(v) for v in K]
            tau_, ell_, lo, hi, safe = (t(v) for v in (tau, ell, u_min, u_max, u_safe))
            one, zero = t(1.0), t(0.0)
            deg = one + t(n) * tau_
            if not (np.isfinite(tau_) and tau_ <= zero and deg > zero):
                return Refusal("tau", f"{self._show(tau_)} is not in (-1/n, 0] in {self.scalar.value} "
                                      f"(1 + n tau = {self._show(deg)})")
            if self.min_degree is not None and not deg >= self.min_degree:
                return Refusal("tau", f"{self._show(tau_)} gives the exponent 1 + n tau = {self._show(deg)}, "
                                      f"below {self._show(self.min_degree)}, the least the float spow: "
                                      f"{self.spow} power takes")
            if not (np.isfinite(ell_) and ell_ >= one):
                return Refusal("ell", f"{self._show(ell_)} is not a finite number >= 1 in {self.scalar.value}")
            if not np.isfinite(safe):
                return Refusal("u_safe", f"{self._show(safe)} is not finite")
            if np.isnan(lo) or np.isnan(hi) or lo == np.inf or hi == -np.inf or not lo <= hi:
                return Refusal("u_limits", f"[{self._show(lo)}, {self._show(hi)}] leaves no finite u")
            if not all(np.isfinite(v) for v in k):
                return Refusal("K", f"a gain is not finite in {self.scalar.value}")
            ell_pow, scale = one, []
            for i in range(n):
                scale.append(self.weights[i] / ell_pow)
                ell_pow = ell_pow * ell_
            gain = ell_pow * self.inv_G
            if not self._normal(gain):
                return Refusal("ell", f"ell^n / G = {self._show(gain)} does not fit {self.scalar.value}")
            for i, s in enumerate(scale):
                if not self._normal(s):
                    return Refusal("ell", f"c_{i + 1} / ell^{i} = {self._show(s)} does not fit {self.scalar.value}")
            if not routh_hurwitz(self._polynomial(k, gain, scale), t):
                return Refusal("K", f"the {'closed-loop' if self.a0 else 'K'} polynomial is not Hurwitz "
                                    f"in {self.scalar.value} arithmetic")
            return self._tuning_refusal(self.tuning0 if tuning is None else tuning)

    def _tuning_refusal(self, tuning: Sequence[float]) -> Refusal | None:
        """The estimator's part of the rule (``codegen.lower_tuning``), entry by entry."""
        if len(tuning) != len(self.tuning0):
            raise ValueError(f"{len(self.tuning0)} estimator settings expected, got {len(tuning)}")
        t, k = self.t, self.tuning_consts
        zero = t(0.0)
        for j, value in enumerate(tuning):
            v = t(value)
            if not self.levant:
                if not (np.isfinite(v) and zero <= v < k["nyquist"]):
                    return Refusal("cutoff_hz", f"{self._show(v)} Hz is not in [0, rate_hz / 2 = "
                                                f"{self._show(k['nyquist'])}) in {self.scalar.value}", j)
                continue
            if not (np.isfinite(v) and v > zero):
                return Refusal("lipschitz", f"{self._show(v)} is not a finite number > 0 in {self.scalar.value}", j)
            for name, c in (("h^2 lambda0 L", k["lc"] * v), ("h lambda1 sqrt(L)", k["lb"] * np.sqrt(v)),
                            ("h^2 lambda1^2 L", k["lb2"] * v), ("h lambda0 L", k["lstep"] * v)):
                if not self._normal(c):
                    return Refusal("lipschitz", f"{name} = {self._show(c)} does not fit {self.scalar.value}", j)
        return None

    def _polynomial(self, k: list[np.floating], gain: np.floating, scale: list[np.floating]) -> list[np.floating]:
        if not self.a0:
            return k
        poly = []
        for a0, row in zip(self.a0, self.M):
            acc = a0
            for j, m in row:
                acc = acc + m * ((gain * k[j]) * scale[j])
            poly.append(acc)
        return poly

    def _normal(self, v: np.floating) -> bool:
        return bool(np.isfinite(v)) and bool(abs(v) >= np.finfo(self.t).tiny)

    @staticmethod
    def _show(v: np.floating) -> str:
        return f"{float(v):.9g}"


TRIP_TICKS_BOUND = 2147483648.0  # 2^31: time * rate_hz must stay below it (the tick count is a uint32_t)


class DriveRule:
    """The drive features' part of ``_derive`` (``codegen.lower_drive``), after the estimator's, in the C's order.

    ``u_rate_limit``: > 0 (not NaN; +inf: no limit), and the step R / rate_hz a normal number
    or +inf. ``fe_limit``: > 0 (not NaN; +inf: never trips). ``fe_time``: finite and >= 0 with
    time * rate_hz < 2^31 in the scalar type. Only the members the model has are checked.
    """

    def __init__(self, model: Model) -> None:
        c = model.controller
        self.t = DTYPES[model.codegen.scalar]
        self.rate = c_value(float(c.rate_hz), model.codegen.scalar)
        self.defaults: dict[str, float] = {}
        if c.u_rate_limit is not None:
            self.defaults["u_rate_limit"] = c.u_rate_limit
        if c.following_error is not None:
            self.defaults["fe_limit"] = c.following_error.limit
            self.defaults["fe_time"] = c.following_error.time

    def refusal(self, **given: float) -> Refusal | None:
        unknown = set(given) - set(self.defaults)
        if unknown:
            raise ValueError(f"the model's params have no member {', '.join(sorted(unknown))}")
        zero = self.t(0.0)
        with np.errstate(all="ignore"):  # values as the C's members hold them: 1e39 is inf in float
            v = {k: self.t(given.get(k, d)) for k, d in self.defaults.items()}
            if "u_rate_limit" in v:
                step = v["u_rate_limit"] / self.rate
                if not v["u_rate_limit"] > zero:
                    return Refusal("u_rate_limit", f"{float(v['u_rate_limit']):.9g} is not > 0")
                if np.isfinite(step) and not abs(step) >= np.finfo(self.t).tiny:
                    return Refusal("u_rate_limit", f"the step per tick, {float(step):.9g}, is below the normal range")
            if "fe_limit" in v:
                if not v["fe_limit"] > zero:
                    return Refusal("fe_limit", f"{float(v['fe_limit']):.9g} is not > 0")
                ticks = v["fe_time"] * self.rate
                if not (np.isfinite(v["fe_time"]) and v["fe_time"] >= zero and ticks < self.t(TRIP_TICKS_BOUND)):
                    return Refusal("fe_time", f"{float(v['fe_time']):.9g} s is not finite, >= 0 and below "
                                              f"2^31 ticks")
        return None

    def trip_ticks(self, **given: float) -> int:
        """Consecutive ticks over the limit that latch the trip: floor(time * rate_hz) + 1 in the scalar type."""
        time = self.t(given.get("fe_time", self.defaults["fe_time"]))
        return int(np.floor(time * self.rate)) + 1

    def step(self, **given: float) -> float:
        """The largest change of u per tick, R / rate_hz in the scalar type (inf without a limit)."""
        return float(self.t(given.get("u_rate_limit", self.defaults.get("u_rate_limit", np.inf))) / self.rate)


def routh_hurwitz(k: Sequence[np.floating], t: type[np.floating]) -> bool:
    """``<name>_is_hurwitz``: s^n + k[n-1] s^(n-1) + ... + k[0] by Routh reduction, in type ``t``."""
    n = len(k)
    a = [t(1.0), *(k[n - i] for i in range(1, n + 1))]
    zero = t(0.0)
    for m in range(n, 0, -1):
        if not (np.isfinite(a[1]) and a[1] > zero):
            return False
        mu = a[0] / a[1]
        for i in range(m):
            a[i] = a[i + 1] - (mu * a[i + 2] if (i % 2 == 1 and i + 2 <= m) else zero)
    return True


# ------------------------------------------------------------------ admission

# _status: bits 0..n-1 (x), n (r), n+1 (overflow), n+2, n+3 (saturation), n+4 (slew limit), n+5 (following-error
# trip), n+6 (the disturbance estimate held); bit 31 (no set)
MAX_STATES = 24
_FIELD_KEYS = {"tau": "controller.tau", "ell": "controller.ell", "u_limits": "controller.u_limits",
               "u_rate_limit": "controller.u_rate_limit", "fe_limit": "controller.following_error.limit",
               "fe_time": "controller.following_error.time"}


def admit_c(model: Model) -> None:
    """InputError naming the key when the C of ``model`` could not hold a constant or would refuse its defaults.

    Checks, in the model's scalar type: the number of states (one ``_status`` bit each),
    the gain literals, tau, ell and the finite limits, the parameter-derived constants
    (chain weights c_i, 1/G, the gains g_i and 1/g_i, the numbers of each phi_i, the
    physical-coordinates rule's coefficients) and finally the whole acceptance rule of
    ``_set_params`` on the defaults. Constants printed later (generator and reference
    bodies) are checked again by the C printer.
    """
    if model.n > MAX_STATES:
        raise InputError("states", f"{model.n} states; the C supports at most {MAX_STATES} "
                                   "(one _status bit per state, and seven more, in a uint32_t)")
    scalar, c = model.codegen.scalar, model.controller
    gain_key = f"controller.{c.gain_source.value}"
    lo, hi = c.u_limits if c.u_limits is not None else (-np.inf, np.inf)
    for key, values in ((gain_key, c.K), ("controller.tau", (c.tau,)), ("controller.ell", (c.ell,)),
                        ("controller.u_limits", tuple(v for v in (lo, hi) if np.isfinite(v)))):
        for v in values:
            if not fits(v, scalar):
                raise InputError(key, _misfit(v, scalar, "the value"))
    _check_derived_constants(model)
    _check_disturbance(model)
    rule = SetParamsRule(model)
    refused = rule.refusal(c.K, c.tau, c.ell, lo, hi)
    if refused is not None:
        key = gain_key if refused.field == "K" and c.coordinates is Coordinates.CHAIN else \
            _FIELD_KEYS.get(refused.field, "controller")
        if refused.entry is not None:
            key = _sensor_key(model, refused.entry)
        raise InputError(key, f"the C's _set_params would refuse the defaults: {refused.why}")


def _check_disturbance(model: Model) -> None:
    """The design of controller.disturbance (its InputErrors) and its literals in the scalar type."""
    design = disturbance_design(model)
    for v in (design.inv_g_n, design.g_n, design.ki_h, design.l1_h, design.l2_h, design.h):
        if design.active and v != 0 and not fits(v, model.codegen.scalar):
            raise InputError("controller.disturbance", _misfit(v, model.codegen.scalar, "a gain of the estimate"))


def _sensor_key(model: Model, entry: int) -> str:
    """The file key of the estimator setting ``entry``: ``sensors.<field>`` or, per state, ``sensors.<field>.<state>``."""
    spec = model.sensors
    assert spec is not None
    states = [model.states[i] for i in spec.differentiated(model.states)]
    same = len(set(spec.values(model.states))) == 1
    return f"sensors.{spec.field}" if same else f"sensors.{spec.field}.{states[entry]}"


def _check_derived_constants(model: Model) -> None:
    scalar, values = model.codegen.scalar, model.parameter_values

    def blame(expr: object) -> str:
        free: set[Any] = getattr(expr, "free_symbols", set())
        names = [p for p in model.parameters if symbol(p) in free]
        return f"parameters.{names[0]}" if names else "parameters"

    weights, G = chain_weights(model)
    named = [(f"the chain weight c_{i + 1}", w) for i, w in enumerate(weights)] + [("1/G", 1 / G)]
    for i, g in enumerate(model.gains):
        named += [(f"the gain g_{i + 1}", g), (f"1/g_{i + 1}", 1 / g)]
    for what, expr in named:
        v = float(expr.xreplace(values))
        if not fits(v, scalar):
            raise InputError(blame(expr), _misfit(v, scalar, what))
    for i, phi in enumerate(model.phis):
        for term in (phi.args if phi.is_Add else (phi,)):
            for number in term.xreplace(values).atoms():
                if number.is_Number and not fits(float(number), scalar):
                    raise InputError(blame(term), _misfit(float(number), scalar, f"a constant of phi_{i + 1} ({term})"))
    if model.controller.coordinates is Coordinates.PHYSICAL:
        a0, M = physical_polynomial(model)
        for v in (*a0, *M.ravel()):
            if not fits(float(v), scalar):
                raise InputError("parameters", _misfit(float(v), scalar, "a coefficient of the linearised closed loop"))


def _misfit(value: float, scalar: Scalar, what: str) -> str:
    how = "overflows" if abs(value) > 1 else "is below the normal range (flushed or subnormal)"
    return f"{what} = {value:.9g} {how} in {scalar.value}; the C cannot hold it (rescale the units)"
