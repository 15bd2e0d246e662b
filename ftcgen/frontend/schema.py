"""The JSON Schema of the model file (docs/model-format.md), from one Python definition.

``model_schema()`` is what ``ftcgen schema`` prints and what editors use (the first
line ``# yaml-language-server: $schema=...`` that ``ftcgen init`` writes points to
the shipped copy, :func:`schema_path`). ``ftcgen init`` reads the same definition
for the keys, defaults, allowed values and comments of the file it writes, so the
two never disagree.

The schema checks structure, types, allowed values and the ranges that do not depend
on the model (``tau`` in (-1/n, 0] is checked as (-1, 0]; the parser checks the rest,
and everything the schema cannot express: names declared before use, the model class
of docs/mathematics.md, the Hurwitz rule). A value the parser accepts is never refused by the
schema: numbers may be written as constant expressions (``"1e-3"``, ``"sqrt(2)/2"``).

``ftcgen schema -o ftcgen/frontend/model.schema.json`` (``make regen``) refreshes the shipped copy.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ftcgen.frontend.controller import MAX_TABLE_ROWS
from ftcgen.model import Coordinates, Discretisation, Disturbance, Estimator, Law, Scalar, Spow, Trig

SCHEMA_FILE = Path(__file__).with_name("model.schema.json")
SCHEMA_ID = "urn:ftcgen:model-file"
FUNCTIONS = "sin cos tan exp log sqrt tanh sinh cosh atan abs sign"

Schema = dict[str, Any]


def _ref(name: str, description: str = "", **extra: Any) -> Schema:
    node: Schema = {"$ref": f"#/$defs/{name}"}
    if description:
        node["description"] = description
    return {**node, **extra}


def _real(description: str, default: Any = None, **bounds: Any) -> Schema:
    """A number, with ``bounds`` checked when it is written as one, or a constant expression."""
    node: Schema = {"description": description,
                    "anyOf": [{"type": "number", **bounds}, {"$ref": "#/$defs/constant"}]}
    if default is not None:
        node["default"] = default
    return node


def _whole(description: str, minimum: int, maximum: int, **extra: Any) -> Schema:
    return {"description": description, "anyOf": [{"type": "integer", "minimum": minimum, "maximum": maximum},
                                                  {"$ref": "#/$defs/constant"}], **extra}


def _enum(kind: type, description: str, default: str) -> Schema:
    """One of the values of ``kind``, the default first."""
    values = [default, *(m.value for m in kind if m.value != default)]  # type: ignore[attr-defined]
    return {"description": description, "enum": values, "default": default}


def _per_state(description: str, value: Schema) -> Schema:
    return {"description": description, "type": "object",
            "propertyNames": {"$ref": "#/$defs/identifier"}, "additionalProperties": value, "default": {}}


DEFS: Schema = {
    "identifier": {"type": "string", "pattern": "^[A-Za-z][A-Za-z0-9_]*$", "maxLength": 40,
                   "description": "a C identifier (letters, digits, _; starting with a letter)"},
    "constant": {"type": "string", "minLength": 1, "description": "a constant expression such as 1e-3 or sqrt(2)/2"},
    "real": {"anyOf": [{"type": "number"}, {"$ref": "#/$defs/constant"}]},
    "expression": {"anyOf": [{"type": "number"}, {"type": "string", "minLength": 1}],
                   "description": f"+ - * / ** ( ), numbers, declared names and {FUNCTIONS}"},
    "pole": {"anyOf": [{"$ref": "#/$defs/real"},
                       {"type": "array", "items": {"$ref": "#/$defs/real"}, "minItems": 2, "maxItems": 2,
                        "description": "a complex pole [re, im]; list its conjugate [re, -im] too"}]},
    "poles": {"type": "array", "items": {"$ref": "#/$defs/pole"}, "minItems": 1},
    "reals": {"type": "array", "items": {"$ref": "#/$defs/real"}, "minItems": 1},
    "unit": {"type": "string", "pattern": "^ *[A-Za-z0-9 /*^.()%_°µΩ+-]+ *$", "maxLength": 24,
             "description": "a unit such as rad, rad/s or N m: letters, digits, spaces and / * ^ . - ( ) % _ ° µ Ω"},
}

# The controller: section, in the order `ftcgen init` writes it.
CONTROLLER: Schema = {
    "coordinates": _enum(Coordinates, "where K acts: the chain's coordinates, or x - x* itself as in "
                                      "the paper's eq. 15", "chain"),
    "K": _ref("reals", "gains [k1, ..., kn] of s^n + k_n s^(n-1) + ... + k1; give one of K, poles, closed_loop_poles"),
    "poles": _ref("poles", "roots of the K polynomial (left half-plane; a complex pole is [re, im])"),
    "closed_loop_poles": _ref("poles", "rad/s: poles of the tau = 0 loop linearised where `check` linearises; "
                                       "K is solved for them (docs/design-and-checks.md, pole placement)"),
    "tau": _real("finite-time exponent in (-1/n, 0]; 0 is linear state feedback", exclusiveMinimum=-1, maximum=0),
    "ell": _real("gain scaling ell >= 1: the loop is about ell times faster than the roots of K", minimum=1),
    "rate_hz": _whole("control rate in Hz, a positive whole number", 1, 10_000_000, default=1000),
    "scalar": _enum(Scalar, "the C type <name>_real", "double"),
    "u_limits": {"description": "[u_min, u_max] saturation of u (default: none, -inf..+inf)",
                 "type": "array", "items": {"$ref": "#/$defs/real"}, "minItems": 2, "maxItems": 2},
    "u_rate_limit": _real("slew limit of u in units of u per second, applied after u_limits: |u_k - u_(k-1)| <= "
                          "u_rate_limit / rate_hz (default: none; docs/c-api.md, drive features)", exclusiveMinimum=0),
    "following_error": {"description": "latched trip: |y - y_r| > limit for more than time s makes every step output "
                                       "u_safe until <name>_clear_fault (default: none; docs/c-api.md, drive features)",
                        "type": "object", "required": ["limit", "time"], "additionalProperties": False,
                        "properties": {"limit": _real("bound on |y - y_r|, units of the output, > 0",
                                                      exclusiveMinimum=0),
                                       "time": _real("s over the bound before the trip latches, >= 0 (floor(time "
                                                     "rate_hz) + 1 consecutive ticks)", minimum=0)}},
    "spow": _enum(Spow, "signed power: libm pow; fast: our own fixed-point log2/exp2 (float <= 2.03 ulp, double "
                        "<= 1e-12); fast16: float relative error <= 2^-16, fewer instructions (double: as fast); "
                        "float fast and fast16 take exponents >= 2^-5 (1 + n tau >= 1/32)", "libm"),
    "trig": _enum(Trig, "sin/cos of the reference: libm every tick, or a table and short polynomials (no libm)",
                  "exact"),
    "reanchor_ticks": {"description": "recurrence: rows N of the sin/cos table (2 N reals of flash), a power of two "
                                      f"in 1..{MAX_TABLE_ROWS}",
                       "enum": [2**i for i in range(MAX_TABLE_ROWS.bit_length())], "default": 64},
    "discretisation": _enum(Discretisation, "explicit: the law of the sampled state, held over the tick; implicit: "
                                            "v solved each tick (a fixed-count Newton solve) from the implicit Euler "
                                            "step of the nominal chain, which removes the sampling chatter "
                                            "(docs/implicit.md)", "explicit"),
    "disturbance": _enum(Disturbance, "rejection of a constant input-channel disturbance d (docs/disturbance.md): "
                                      "u = u_law - d_hat / g_n with d_hat from integral action on y - y_r or from an "
                                      "extended-state observer of x_n; held while u is saturated (chain coordinates)",
                         "none"),
    "disturbance_bandwidth": _real("rad/s: integral, the corner b of its action, kI = k1 b / ell (default a "
                                   "quarter of the loop bandwidth ell k1^(1/n)); observer, its double error pole "
                                   "(default 2.5 times the loop bandwidth, at most 0.8 rate_hz)", exclusiveMinimum=0),
    "law": _enum(Law, "what `ftcgen simulate` runs: the generated C, or a NumPy baseline "
                      "(bench only)", "ftc"),
    "kp": _real("pd: u = kp (y_r - x1) + kd (y_r' - x2); kp > 0", exclusiveMinimum=0),
    "kd": _real("pd: kd >= 0", minimum=0),
    "horizon": _real("predictive: horizon T in s, > 0 (relative degree <= 4)", exclusiveMinimum=0),
}

# The simulation: section (bench only; never in the C), in the order of docs/model-format.md.
SIMULATION: Schema = {
    "duration": _real("s", exclusiveMinimum=0, default=4.0),
    "x0": _ref("reals", "true initial state, one value per state (default zeros)"),
    "substeps": {"description": "RK4 substeps per control tick, zero-order hold on u; auto: the smallest power of "
                                "two >= 8 with h |lambda|max <= 2 along x0 and the reference (capped at 1024)",
                 "anyOf": [{"const": "auto"}, *_whole("", 1, 10_000)["anyOf"]], "default": "auto"},
    "parameters": {"description": "true-plant parameter overrides (model mismatch), name: number",
                   "type": "object", "propertyNames": {"$ref": "#/$defs/identifier"},
                   "additionalProperties": {"$ref": "#/$defs/real"}, "default": {}},
    "disturbance": _per_state("extra terms added to the true-plant equations, state: expression",
                              {"$ref": "#/$defs/expression"}),
    "disturbance_scale": _per_state("multiplier of a state's disturbance term (default 1), e.g. a friction scale "
                                    "to vary in a Monte Carlo", _real("scale")),
    "input_bias": _real("added to u at the plant input", default=0.0),
    "input_gain": _real("true actuator gain: the plant input is input_gain * u + input_bias", default=1.0),
    "delay_ticks": _whole("u computed at tick k acts from tick k + delay_ticks (before: plant input 0)", 0, 64,
                          default=0),
    "quantize": _per_state("measurement step per state, > 0", _real("step", exclusiveMinimum=0)),
    "estimate_velocity": _per_state(
        "measure these states by backward difference of another, with an optional low-pass",
        {"type": "object", "required": ["of"], "additionalProperties": False,
         "properties": {"of": _ref("identifier", "the state differenced"),
                        "cutoff_hz": _real("first-order low-pass corner, 0: none", minimum=0, default=0)}}),
    "noise": _per_state("Gaussian standard deviation per measured state, >= 0", _real("std", minimum=0)),
    "seed": _whole("seed of the noise generator", 0, 2**64 - 1, default=0),
    # The verdict of every run (docs/verdicts.md); the tail is the last 10 % of the ticks.
    "tolerance": _real("verdict: largest tail |r - y| that is ok, in the output's unit (default: tolerance_pct "
                       "of the reference's size)", exclusiveMinimum=0),
    "tolerance_pct": _real("verdict: the tolerance in % of the size max(range of r, |r - y| at t = 0)",
                           exclusiveMinimum=0, default=2.0),
    "diverge_factor": _real("verdict: diverged once the tail |r - y| exceeds this times max(size, tolerance)",
                            minimum=1, default=10.0),
    "limit_fraction": _real("verdict: limit-cycle once u sits at a limit for more than this fraction of the tail",
                            exclusiveMinimum=0, maximum=1, default=0.5),
    "swings": _whole("verdict: limit-cycle once r - y reverses by more than 2 x tolerance this many times in the "
                     "tail", 1, 1_000_000, default=4),
}


def _scalar_or_per_state(description: str, number: Schema) -> Schema:
    return {"description": description,
            "anyOf": [number, {"type": "object", "propertyNames": {"$ref": "#/$defs/identifier"},
                               "additionalProperties": number}]}


# The sensors: section (docs/mathematics.md, the estimator): what the firmware measures; the C estimates the rest.
SENSORS: Schema = {
    "measured": {"description": "the measured states, in the order of y[] of _step_meas; x1 must be measured, "
                                "never two unmeasured states in a row",
                 "type": "array", "items": {"$ref": "#/$defs/identifier"}, "minItems": 1, "uniqueItems": True},
    "estimator": _enum(Estimator, "derivative estimate of each measured state whose successor is not measured: "
                                  "backward difference (+ low-pass), or Levant's robust exact differentiator",
                       "difference"),
    "cutoff_hz": _scalar_or_per_state("difference only: first-order low-pass corner in Hz, below rate_hz / 2; "
                                      "0: none (number or {state: Hz})", _real("Hz", minimum=0)),
    "lipschitz": _scalar_or_per_state("levant only: L > 0, a bound on |x_i''| of each differentiated state "
                                      "(number or {state: L})", _real("L", exclusiveMinimum=0)),
    "counts_per_unit": _scalar_or_per_state("integer encoders: counts per unit of each measured state, > 0 "
                                            "(number, or {state: counts} naming every measured state); the C gains "
                                            "_step_counts taking int32 counts, the bench quantises to one count",
                                            _real("counts per unit", exclusiveMinimum=0)),
}

# The top level, in the order of docs/model-format.md.
TOP: Schema = {
    "name": {"description": "lowercase C identifier, the prefix of every emitted symbol and file",
             "type": "string", "pattern": "^[a-z][a-z0-9]*(_[a-z0-9]+)*$", "maxLength": 40},
    "description": {"description": "free text, copied into a comment of the C", "type": "string", "default": ""},
    "parameters": {"description": "name: number; usable in dynamics and reference",
                   "anyOf": [{"type": "null"}, {"type": "object", "propertyNames": {"$ref": "#/$defs/identifier"},
                                                "additionalProperties": {"$ref": "#/$defs/real"}}],
                   "default": {}},
    "states": {"description": "x1..xn in triangular order; the output y = x1 tracks the reference",
               "type": "array", "items": {"$ref": "#/$defs/identifier"}, "minItems": 1, "uniqueItems": True},
    "input": _ref("identifier", "the control input u = x_{n+1}"),
    "dynamics": {"description": "one expression per state: dx_i/dt = g_i x_{i+1} + phi_i(x_1..x_i), g_i a "
                                "nonzero constant, x_{n+1} the input",
                 "type": "object", "propertyNames": {"$ref": "#/$defs/identifier"},
                 "additionalProperties": {"$ref": "#/$defs/expression"}, "minProperties": 1},
    "reference": {"description": "y_r: an expression in t, a number (set-point) or external (passed to _step_ref)",
                  "anyOf": [{"type": "number"}, {"type": "string", "minLength": 1}]},
    "controller": {"description": "the finite-time law and its C", "type": "object", "properties": CONTROLLER,
                   "additionalProperties": False, "required": ["tau", "ell"],
                   "oneOf": [{"required": [key]} for key in ("K", "poles", "closed_loop_poles")],
                   "allOf": [{"if": {"properties": {"law": {"const": "pd"}}, "required": ["law"]},
                              "then": {"required": ["kp", "kd"]}},
                             {"if": {"properties": {"law": {"const": "predictive"}}, "required": ["law"]},
                              "then": {"required": ["horizon"]}}]},
    "units": {"description": "optional unit per state, input or parameter, for plots, metrics and reports "
                             "(never in the C); without one, labels use the name",
              "anyOf": [{"type": "null"},
                        {"type": "object", "properties": {"time": {"const": "s", "description": "seconds, always"}},
                         "propertyNames": {"$ref": "#/$defs/identifier"},
                         "additionalProperties": {"$ref": "#/$defs/unit"}}],
              "default": {}},
    "simulation": {"description": "the bench's true plant and sensors (never in the C)",
                   "anyOf": [{"type": "null"},
                             {"type": "object", "properties": SIMULATION, "additionalProperties": False}]},
    "sensors": {"description": "what the firmware measures; the C estimates the other states (_step_meas)",
                "type": "object", "properties": SENSORS, "additionalProperties": False,
                "required": ["measured", "estimator"],
                "allOf": [{"if": {"properties": {"estimator": {"const": "levant"}}},
                           "then": {"not": {"required": ["cutoff_hz"]}}},
                          {"if": {"properties": {"estimator": {"const": "difference"}}},
                           "then": {"not": {"required": ["lipschitz"]}}}]},
}
REQUIRED = ("name", "states", "input", "dynamics", "reference", "controller")


def model_schema() -> Schema:
    """The JSON Schema (draft 2020-12) of a model file."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "ftcgen model file",
        "description": "A plant model, a reference and a finite-time tracking controller (ftcgen, docs/model-format.md)",
        "type": "object",
        "properties": TOP,
        "required": list(REQUIRED),
        "additionalProperties": False,
        "$defs": DEFS,
    }


def schema_text() -> str:
    """The schema as the shipped file holds it (sorted keys would lose the order init relies on)."""
    return json.dumps(model_schema(), indent=2) + "\n"


def schema_path() -> Path:
    """The shipped copy of the schema (inside the package, so also in the wheel)."""
    return SCHEMA_FILE
