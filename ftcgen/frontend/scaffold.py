"""`ftcgen init`: a commented model file with every key, its default and its allowed values.

The keys, defaults, allowed values and comments come from the schema definition
(:mod:`ftcgen.frontend.schema`), so the file ``init`` writes and the schema it points
to never disagree. The dynamics are a chain template (``a: b``, ``b: c``, ``c: u``),
each line with a FILL IN comment; the controller starts from poles, tau and ell that
``ftcgen check`` passes for a chain of integrators, and so once the real dynamics are
filled in for most plants (else ``check`` says what to change).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import yaml

from ftcgen.errors import InputError, clean, shown
from ftcgen.frontend.parse import parse_model
from ftcgen.frontend.readers import identifier, model_name
from ftcgen.frontend.schema import CONTROLLER, SENSORS, SIMULATION, TOP, schema_path
from ftcgen.frontend.yamlload import load_yaml
from ftcgen.version import __version__

COMMENT_COLUMN = 34
MAX_STATES = 12
MAX_FILE_CHARS = 400  # a file name in the suggested commands: cut only when absurd


def _plain(value: str) -> str:
    """A YAML scalar that reads back as the string ``value`` (quoted when YAML would read a bool, a number...)."""
    return value if value and yaml.safe_load(value) == value else json.dumps(value)


def _flow(value: Any) -> str:
    """``value`` in YAML flow style, on one line."""
    if isinstance(value, str):
        return _plain(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_plain(k)}: {_flow(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _line(indent: int, key: str, value: Any, comment: str, commented: bool = False) -> str:
    text = " " * indent + ("# " if commented else "") + f"{_plain(key)}:" + ("" if value is None else f" {_flow(value)}")
    return f"{text.ljust(COMMENT_COLUMN - 1)} # {comment}" if comment else text


def _comment(node: dict[str, Any]) -> str:
    """The schema's description, with the allowed values of an enum first."""
    text = node.get("description", "")
    if "enum" in node and len(node["enum"]) <= 4:
        text = " | ".join(str(v) for v in node["enum"]) + (f": {text}" if text else "")
    return text


def starter_values(states: Sequence[str], input_name: str) -> dict[str, dict[str, Any]]:
    """Values for keys without a default (``None``: written commented out, as an example)."""
    n = len(states)
    tau = -0.1 if n <= 5 else -round((0.5 if n <= 10 else 0.25) / n, 3)  # in (-1/n, 0], converging for n <= 12
    # Active limits that the starter run never meets: the unit step asks u = ell^n k_1 = 10^n at t = 0
    # (poles all -1, ell 10), so 10 times that; the comment asks for the actuator's own range.
    u_max = float(10 ** (n + 1))
    return {
        "controller": {"K": ([1.0] * n, True), "poles": ([-1] * n, False),
                       "closed_loop_poles": ([-10] * n, True), "tau": (tau, False), "ell": (10, False),
                       "u_limits": ([-u_max, u_max], False), "u_rate_limit": (100 * u_max, True),
                       "following_error": ({"limit": 1.0, "time": 0.1}, True), "kp": (100.0, True), "kd": (20.0, True),
                       "horizon": (0.1, True), "disturbance_bandwidth": (100.0, True)},
        "simulation": {"x0": ([0] * n, False),
                       "estimate_velocity": ({states[1]: {"of": states[0], "cutoff_hz": 0}} if n > 1 else {}, True),
                       "quantize": ({states[0]: 1.0e-3}, True), "noise": ({states[0]: 1.0e-4}, True),
                       "parameters": ({"m": 1.1}, True), "disturbance": ({states[-1]: f"-0.1*{states[-1]}"}, True),
                       "tolerance": (1.0e-3, True)},
    }


def _section(lines: list[str], keys: dict[str, Any], starters: dict[str, tuple[Any, bool]]) -> None:
    for key, node in keys.items():
        comment = _comment(node)
        if key in starters:
            value, commented = starters[key]
            if commented and "default" in node:  # an example of a key that has a default: show both
                lines.append(_line(2, key, node["default"], comment))
                lines.append(_line(2, key, value, "e.g." + (" (a parameter m)" if key == "parameters" else ""),
                                   commented=True))
                continue
            lines.append(_line(2, key, value, comment, commented=commented))
        else:
            lines.append(_line(2, key, node["default"], comment))


def init_text(name: str, states: Sequence[str], input_name: str, schema_ref: str | None = None,
              file_name: str | None = None) -> str:
    """The model file ``ftcgen init`` writes; arguments are checked (errors name the flag).

    ``schema_ref`` is the ``$schema`` of the first line (default: the shipped schema file),
    ``file_name`` the name the comments use in the commands they suggest (default NAME.yaml).
    """
    name = model_name(name, "NAME")
    if not states:
        raise InputError("--states", "give at least one state, e.g. --states q,dq")
    if len(states) > MAX_STATES:
        raise InputError("--states", f"at most {MAX_STATES} states in a template, got {len(states)}")
    states = [identifier(s.strip(), f"--states[{i}]") for i, s in enumerate(states)]
    input_name = identifier(input_name, "--input")
    names = [*states, input_name]
    for i, s in enumerate(names):
        if s in names[:i]:
            raise InputError("--input" if i == len(states) else f"--states[{i}]", f"duplicate name {s!r}")
    ref = _one_line(schema_ref, "--schema") if schema_ref is not None else str(schema_path())
    out = clean(file_name or f"{name}.yaml", MAX_FILE_CHARS)  # only ever in comments: shown escaped
    n = len(states)
    lines = [
        f"# yaml-language-server: $schema={ref}",
        f"# ftcgen model file, written by `ftcgen init` (ftcgen {__version__}): every key with its default",
        "# and allowed values; `# key:` lines are optional keys, shown with an example. Fill in the",
        "# dynamics (FILL IN), then:",
        *(f"#   {line}" for line in _commands(out, name)),
        "",
        _line(0, "name", name, _comment(TOP["name"])),
        _line(0, "description", f"{name}, {n} states", _comment(TOP["description"])),
        _line(0, "parameters", {}, _comment(TOP["parameters"]) + ", e.g. {m: 1.0, b: 0.1}"),
        _line(0, "states", list(states), _comment(TOP["states"])),
        _line(0, "input", input_name, _comment(TOP["input"])),
        _line(0, "dynamics", None, "FILL IN: dx_i/dt = g_i*x_(i+1) + phi_i(x_1..x_i), g_i a nonzero constant"),
    ]
    for i, s in enumerate(states):
        below = ", ".join(states[: i + 1])
        hint = f"FILL IN: g{i + 1}*{names[i + 1]} + phi{i + 1}({below})"
        if i == n - 1:
            hint += f", e.g. ({input_name} - 0.1*{s})/0.5"
        lines.append(_line(2, s, names[i + 1], hint))
    lines += [
        _line(0, "reference", 1.0, "y_r: a number (set-point) | an expression in t, e.g. 0.5*sin(5*t) | external"),
        _line(0, "units", None, _comment(TOP["units"])),
        _line(2, "time", "s", "seconds, always"),
        _line(2, states[0], "m", f"e.g. (and {', '.join([*states[1:], input_name])}, parameters)", commented=True),
        _line(0, "controller", None, _comment(TOP["controller"])),
    ]
    starters = starter_values(states, input_name)
    _section(lines, CONTROLLER, starters["controller"])
    lines.append(_line(0, "simulation", None, _comment(TOP["simulation"])))
    _section(lines, SIMULATION, starters["simulation"])
    lines += _sensors_example(states)
    text = "\n".join(lines) + "\n"
    parse_model(load_yaml(text, f"{out} (ftcgen init)"))  # the template itself is a valid model
    return text


def _sensors_example(states: Sequence[str]) -> list[str]:
    """The ``sensors:`` section, commented out: every other state measured, the rest estimated in the C."""
    return [_line(0, "sensors", None, _comment(TOP["sensors"]) + "; e.g.", commented=True),
            _line(2, "measured", list(states[::2]), _comment(SENSORS["measured"]), commented=True),
            _line(2, "estimator", "difference", _comment(SENSORS["estimator"]), commented=True),
            _line(2, "cutoff_hz", 0, _comment(SENSORS["cutoff_hz"]), commented=True)]


def _one_line(value: str, flag: str) -> str:
    """``value`` for a comment line, refused if it holds a character that could end the line.

    YAML ends a comment at any line break (LF, CR, NEL, U+2028, U+2029): a value written
    after ``#`` must not carry one, or what follows it would be read as live keys.
    Every non-printable character is refused, so the line is also what the user sees.
    """
    bad = next((c for c in value if not c.isprintable()), None)
    if bad is not None:
        raise InputError(flag, f"{shown(bad)} (U+{ord(bad):04X}) at position {value.index(bad)}: "
                               "a path or URL on one line, with printable characters only")
    return value


def _commands(file_name: str, name: str) -> list[str]:
    width = len(f"ftcgen simulate {file_name} --plot {name}.png")
    return [f"{cmd.ljust(width)}  # {what}" for cmd, what in (
        (f"ftcgen check {file_name}", "poles, damping, ZOH radius at rate_hz"),
        (f"ftcgen simulate {file_name} --plot {name}.png", "the generated C in closed loop"),
        (f"ftcgen report {file_name} --html {name}.html", "everything on one page"),
        (f"ftcgen {file_name} -o generated", "the C: generated/" + name + ".h, .c, .cmake, .mk"))]


def next_steps(path: Path, name: str) -> str:
    """What ``ftcgen init`` prints after the file name."""
    shown_path = clean(str(path), MAX_FILE_CHARS)  # escaped: printable, and encodable on any stdout
    return "\n".join([f"next: fill in the dynamics (FILL IN) in {shown_path}, then",
                      *(f"  {line}" for line in _commands(shown_path, name))])
