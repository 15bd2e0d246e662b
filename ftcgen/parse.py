"""Parse and validate a user's YAML into a frozen :class:`~ftcgen.model.Model`.

Every check that can fail on user input lives here, so that a bad file is
rejected with one line naming the key path before any derivation starts.
"""

from __future__ import annotations

import keyword
import math
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import sympy as sp

from .poly import K_from_poles, is_hurwitz
from .errors import InputError
from .linearize import admissibility_polynomial
from .expr import FUNCTIONS, parse_expression
from .model import (
    T,
    Controller,
    Coordinates,
    Law,
    Model,
    Reference,
    ReferenceKind,
    Scalar,
    Simulation,
    Spow,
    Trig,
    VelocityEstimate,
)
from .yamlload import load_yaml

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split()
)
# Names the emitted C or its headers already use; a model name equal to one would collide.
C_RESERVED = frozenset("NULL EOF errno math stdint uint64_t int64_t main".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
MAX_NAME = 40
MAX_RATE_HZ = 10_000_000

TOP_REQUIRED = ("name", "states", "input", "dynamics", "reference", "controller")
TOP_OPTIONAL = ("description", "parameters", "simulation")
CONTROLLER_KEYS = (
    "coordinates", "K", "poles", "tau", "ell", "rate_hz", "scalar", "u_limits", "law", "kp", "kd", "horizon", "spow", "trig", "reanchor_ticks",
)
MAX_PREDICTIVE_ORDER = 4  # SPEC Sec. 5: the r = 0 predictive law is stable only up to rho = 4
SIMULATION_KEYS = (
    "duration", "x0", "substeps", "parameters", "disturbance", "input_bias",
    "quantize", "estimate_velocity", "noise", "seed",
)


def load_model(path: str | Path, overrides: Sequence[str] = ()) -> Model:
    """Read, override (``key.path=value``) and validate a model file."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, f"cannot read file: {getattr(exc, 'strerror', None) or exc}") from None
    raw = load_yaml(text, source)
    for item in overrides:
        raw = apply_override(raw, item)
    try:
        return parse_model(raw)
    except InputError as exc:
        raise InputError(f"{source}: {exc.path}" if exc.path else source, exc.problem) from None


def apply_override(raw: Any, item: str) -> Any:
    """Set ``key.path=value`` in the raw YAML tree; ``value`` is read as YAML, ``null`` removes the key."""
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise InputError("--set", f"expected key.path=value, got {item!r}")
    parts = key.split(".")
    node = raw
    for depth, part in enumerate(parts[:-1]):
        if not isinstance(node, dict):
            raise InputError(".".join(parts[: depth]), "is not a mapping; cannot --set inside it")
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        raise InputError(".".join(parts[:-1]), "is not a mapping; cannot --set inside it")
    parsed = load_yaml(value, f"--set {key}")
    if parsed is None:
        node.pop(parts[-1], None)  # key=null removes the key, e.g. poles when giving K
    else:
        node[parts[-1]] = parsed
    return raw


def parse_model(raw: Any) -> Model:
    """Validate the raw YAML tree of one model."""
    top = _mapping(raw, "", TOP_REQUIRED, TOP_OPTIONAL)
    name = _identifier(top["name"], "name")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise InputError("description", f"expected a string, got {type(description).__name__}")
    parameters = _parameters(top.get("parameters", {}), "parameters")
    states = _states(top["states"])
    input_name = _identifier(top["input"], "input")
    _check_distinct(parameters, states, input_name)

    params = {p: sp.Symbol(p, real=True) for p in parameters}
    xs = {s: sp.Symbol(s, real=True) for s in states}
    u = sp.Symbol(input_name, real=True)
    dynamics = _dynamics(top["dynamics"], states, {**params, **xs, input_name: u, "t": T})
    gains, phis = _split_triangular(dynamics, states, input_name, parameters)
    controller = _controller(top["controller"], len(states))
    reference = _reference(top["reference"], params, parameters, len(states))
    simulation = _simulation(top.get("simulation", {}), parameters, states, {**params, **xs, input_name: u, "t": T})
    model = Model(
        name=name,
        description=description,
        parameters=parameters,
        states=states,
        input=input_name,
        dynamics=dynamics,
        gains=gains,
        phis=phis,
        reference=reference,
        controller=controller,
        simulation=simulation,
    )
    _check_admissible(model)
    return model


def _check_admissible(model: Model) -> None:
    c = model.controller
    poly = admissibility_polynomial(model, c.K, c.ell)
    if is_hurwitz(tuple(poly)):
        return
    key = "controller.K" if c.coordinates is Coordinates.CHAIN else "controller"
    if c.coordinates is Coordinates.CHAIN:
        raise InputError(key, f"{list(c.K)} is not Hurwitz: s^{model.n} + k{model.n} s^{model.n - 1} + ... + k1 has a root with real part >= 0")
    raise InputError(key, f"K = {list(c.K)} with ell = {c.ell:g} gives an unstable linearised closed loop (tau = 0, physical coordinates)")


# --- generic readers -------------------------------------------------------------


def _mapping(value: Any, path: str, required: Sequence[str], optional: Sequence[str]) -> dict[str, Any]:
    where = path or "(top level)"
    if not isinstance(value, dict):
        raise InputError(where, f"expected a mapping, got {_kind(value)}")
    for key in value:
        if not isinstance(key, str) or (key not in required and key not in optional):
            raise InputError(_join(path, str(key)), "unknown key")
    for key in required:
        if key not in value:
            raise InputError(_join(path, key), "missing")
    return value


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


def _identifier(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise InputError(path, f"expected a name, got {_kind(value)}")
    if not _IDENT.match(value):
        raise InputError(path, f"{value!r} is not a C identifier (letters, digits, _; starting with a letter)")
    if len(value) > MAX_NAME:
        raise InputError(path, f"{value!r} is longer than {MAX_NAME} characters")
    if value in C_KEYWORDS or value in C_RESERVED:
        raise InputError(path, f"{value!r} is a C keyword or reserved name")
    if keyword.iskeyword(value) or value in FUNCTIONS or value == "t":
        raise InputError(path, f"{value!r} is reserved (a keyword, a function name or the time t)")
    return value


def real_number(value: Any, path: str) -> float:
    """A finite real: a YAML number or a numeric expression string such as ``1e-3``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise InputError(path, f"expected a number, got {_kind(value)}")
    expr = parse_expression(value, {}, path)
    if not expr.is_Number:
        raise InputError(path, f"expected a number, got {value!r}")
    number = float(expr)
    if not math.isfinite(number):
        raise InputError(path, f"non-finite number {value!r}")
    return number


def _number_list(value: Any, path: str, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise InputError(path, f"expected a list of numbers, got {_kind(value)}")
    if length is not None and len(value) != length:
        raise InputError(path, f"expected {length} values (one per state), got {len(value)}")
    return tuple(real_number(v, f"{path}[{i}]") for i, v in enumerate(value))


# --- model -----------------------------------------------------------------------


def _parameters(value: Any, path: str) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping of name: number, got {_kind(value)}")
    return {_identifier(k, f"{path}.{k}"): real_number(v, f"{path}.{k}") for k, v in value.items()}


def _states(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise InputError("states", f"expected a non-empty list of names, got {_kind(value)}")
    states = tuple(_identifier(s, f"states[{i}]") for i, s in enumerate(value))
    for i, s in enumerate(states):
        if s in states[:i]:
            raise InputError(f"states[{i}]", f"duplicate name {s!r}")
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
    eqs = _mapping(value, "dynamics", states, ())
    result = []
    for s in states:
        expr = parse_expression(eqs[s], names, f"dynamics.{s}")
        if T in expr.free_symbols:
            raise InputError(f"dynamics.{s}", "uses time t; the model must be autonomous (put time in the reference)")
        result.append(expr)
    return tuple(result)


def _split_triangular(
    dynamics: Sequence[sp.Expr], states: Sequence[str], input_name: str, parameters: Mapping[str, float]
) -> tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]]:
    """Split each equation into ``g_i x_{i+1} + phi_i(x_1..x_i)`` or name what breaks SPEC Sec. 1."""
    chain = [*states, input_name]
    syms = [sp.Symbol(s, real=True) for s in chain]
    values = {sp.Symbol(k, real=True): v for k, v in parameters.items()}
    gains, phis = [], []
    for i, f in enumerate(dynamics):
        path = f"dynamics.{states[i]}"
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
        g_value = g.subs(values)
        if not g_value.is_Number or g_value.is_zero or not g_value.is_finite:
            raise InputError(path, f"the gain on {succ} is {g_value}, not a nonzero constant; {states[i]}' must depend on {succ}")
        phi = f - g * succ_sym
        for tidy in (sp.expand, sp.simplify):  # cheap first; simplify only if needed
            if succ_sym in phi.free_symbols:
                phi = tidy(phi)
        if succ_sym in phi.free_symbols:
            raise InputError(path, f"{succ} enters nonlinearly (term {_term_with(f, succ_sym)})")
        gains.append(g)
        phis.append(phi)
    return tuple(gains), tuple(phis)


def _term_with(f: sp.Expr, sym: sp.Symbol) -> str:
    terms = [t for t in sp.Add.make_args(sp.expand(f)) if sym in t.free_symbols]
    return str(sp.Add(*terms)) if terms else str(f)


def _reference(value: Any, params: Mapping[str, sp.Symbol], parameters: Mapping[str, float], n: int) -> Reference:
    path = "reference"
    if value == "external":
        return Reference(ReferenceKind.EXTERNAL, sp.Integer(0))
    expr = parse_expression(value, {**params, "t": T}, path)
    if T not in expr.free_symbols:
        constant = expr.subs({params[k]: v for k, v in parameters.items()})
        if not constant.is_Number:
            raise InputError(path, f"{value!r} is not a number or an expression in t")
        return Reference(ReferenceKind.CONSTANT, expr)
    _check_differentiable(expr, {params[k]: v for k, v in parameters.items()}, n, path)
    return Reference(ReferenceKind.EXPRESSION, expr)


def _check_differentiable(expr: sp.Expr, values: Mapping[sp.Symbol, float], n: int, path: str) -> None:
    """The law needs y_r .. y_r^(n): no kinks or jumps, finite derivatives from t = 0 on."""
    for f in expr.atoms(sp.Abs, sp.sign):
        if T in f.free_symbols:
            raise InputError(path, f"not {n} times differentiable: {f} has a kink or jump where its argument is 0")
    derivative = expr.subs(values)
    for order in range(n + 1):
        at_zero = derivative.subs(T, 0)
        if not (at_zero.is_finite and at_zero.is_real):
            raise InputError(path, f"not {n} times differentiable: derivative {order} is not finite at t = 0")
        derivative = sp.diff(derivative, T)


# --- controller ------------------------------------------------------------------


def _enum(value: Any, kind: type, path: str) -> Any:
    options = [m.value for m in kind]  # type: ignore[attr-defined]
    if value not in options:
        raise InputError(path, f"must be one of {' | '.join(options)}, got {value!r}")
    return kind(value)


def _controller(value: Any, n: int) -> Controller:
    path = "controller"
    c = _mapping(value, path, ("tau", "ell"), CONTROLLER_KEYS)
    if ("K" in c) == ("poles" in c):
        raise InputError(path, "give exactly one of K or poles")
    K = _gains(c["K"], n) if "K" in c else _poles(c["poles"], n)
    tau = real_number(c["tau"], "controller.tau")
    if not (-1.0 / n < tau <= 0.0):
        raise InputError("controller.tau", f"must be in ({-1.0 / n:g}, 0], got {tau:g}")
    ell = real_number(c["ell"], "controller.ell")
    if ell < 1.0:
        raise InputError("controller.ell", f"must be >= 1, got {ell:g}")
    rate = c.get("rate_hz", 1000)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or rate <= 0 or rate != int(rate) or rate > MAX_RATE_HZ:
        raise InputError("controller.rate_hz", f"must be a positive whole number of Hz up to {MAX_RATE_HZ}, got {rate!r}")
    limits = c.get("u_limits")
    if limits is not None:
        lo, hi = _number_list(limits, "controller.u_limits", 2)
        if lo > hi:
            raise InputError("controller.u_limits", f"lower limit {lo:g} is above upper limit {hi:g}")
        limits = (lo, hi)
    law = _enum(c.get("law", "ftc"), Law, "controller.law")
    return Controller(
        coordinates=_enum(c.get("coordinates", "chain"), Coordinates, "controller.coordinates"),
        K=K,
        tau=tau,
        ell=ell,
        rate_hz=int(rate),
        scalar=_enum(c.get("scalar", "double"), Scalar, "controller.scalar"),
        u_limits=limits,
        law=law,
        spow=_enum(c.get("spow", "libm"), Spow, "controller.spow"),
        trig=_enum(c.get("trig", "exact"), Trig, "controller.trig"),
        reanchor_ticks=_reanchor(c.get("reanchor_ticks", 64)),
        **_baseline_gains(c, law, n),
    )


def _reanchor(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1 or value > 2**20 or value & (value - 1):
        raise InputError("controller.reanchor_ticks", f"must be a power of two in 1..2^20, got {value!r}")
    return value


def _baseline_gains(c: Mapping[str, Any], law: Law, n: int) -> dict[str, float | None]:
    """kp, kd (pd) and horizon (predictive): required by their law, optional otherwise."""
    needed = {Law.PD: ("kp", "kd"), Law.PREDICTIVE: ("horizon",), Law.FTC: ()}[law]
    for key in needed:
        if key not in c:
            raise InputError(f"controller.{key}", f"missing (needed by law: {law.value})")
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
    return _number_list(value, "controller.K", n)


def _poles(value: Any, n: int) -> tuple[float, ...]:
    path = "controller.poles"
    if not isinstance(value, list):
        raise InputError(path, f"expected a list of {n} poles, got {_kind(value)}")
    if len(value) != n:
        raise InputError(path, f"expected {n} poles (one per state), got {len(value)}")
    poles = []
    for i, p in enumerate(value):
        if isinstance(p, list):
            re_, im = _number_list(p, f"{path}[{i}]", 2)
            poles.append(complex(re_, im))
        else:
            poles.append(complex(real_number(p, f"{path}[{i}]")))
    for i, p in enumerate(poles):
        if p.real >= 0:
            raise InputError(f"{path}[{i}]", f"pole {p} is not in the open left half-plane")
    if sorted((p.real, p.imag) for p in poles) != sorted((p.real, -p.imag) for p in poles):
        raise InputError(path, "complex poles must come in conjugate pairs ([re, im] and [re, -im])")
    K = K_from_poles(poles)
    return tuple(float(k) for k in K)


# --- simulation ------------------------------------------------------------------


def _simulation(value: Any, parameters: Mapping[str, float], states: Sequence[str], names: Mapping[str, sp.Expr]) -> Simulation:
    path = "simulation"
    if value is None:
        value = {}
    s = _mapping(value, path, (), SIMULATION_KEYS)
    duration = real_number(s.get("duration", 4.0), "simulation.duration")
    if duration <= 0:
        raise InputError("simulation.duration", f"must be > 0, got {duration:g}")
    x0 = _number_list(s["x0"], "simulation.x0", len(states)) if "x0" in s else None
    substeps = s.get("substeps", 10)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 10_000:
        raise InputError("simulation.substeps", f"must be a whole number in 1..10000, got {substeps!r}")
    seed = s.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("simulation.seed", f"must be a non-negative whole number, got {seed!r}")
    overrides = _state_map(s.get("parameters"), "simulation.parameters", parameters, "parameter")
    disturbance = {
        k: parse_expression(v, names, f"simulation.disturbance.{k}")
        for k, v in _state_map(s.get("disturbance"), "simulation.disturbance", states, "state", raw=True).items()
    }
    return Simulation(
        duration=duration,
        x0=x0,
        substeps=substeps,
        parameters={k: real_number(v, f"simulation.parameters.{k}") for k, v in overrides.items()},
        disturbance=disturbance,
        input_bias=real_number(s.get("input_bias", 0.0), "simulation.input_bias"),
        quantize=_positive_map(s.get("quantize"), "simulation.quantize", states, strict=True),
        estimate_velocity=_velocity(s.get("estimate_velocity"), states),
        noise=_positive_map(s.get("noise"), "simulation.noise", states, strict=False),
        seed=seed,
    )


def _state_map(value: Any, path: str, allowed: Sequence[str] | Mapping[str, float], what: str, raw: bool = True) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping, got {_kind(value)}")
    for key in value:
        if key not in allowed:
            raise InputError(f"{path}.{key}", f"unknown {what}")
    return dict(value)


def _positive_map(value: Any, path: str, states: Sequence[str], strict: bool) -> dict[str, float]:
    result = {}
    for key, v in _state_map(value, path, states, "state").items():
        number = real_number(v, f"{path}.{key}")
        if number < 0 or (strict and number == 0):
            raise InputError(f"{path}.{key}", f"must be {'>' if strict else '>='} 0, got {number:g}")
        result[key] = number
    return result


def _velocity(value: Any, states: Sequence[str]) -> dict[str, VelocityEstimate]:
    path = "simulation.estimate_velocity"
    result = {}
    for key, spec in _state_map(value, path, states, "state").items():
        entry = _mapping(spec, f"{path}.{key}", ("of",), ("cutoff_hz",))
        of = entry["of"]
        if of not in states or of == key:
            raise InputError(f"{path}.{key}.of", f"must name another state, got {of!r}")
        cutoff = real_number(entry.get("cutoff_hz", 0), f"{path}.{key}.cutoff_hz")
        if cutoff < 0:
            raise InputError(f"{path}.{key}.cutoff_hz", f"must be >= 0, got {cutoff:g}")
        result[key] = VelocityEstimate(of=of, cutoff_hz=cutoff)
    return result
