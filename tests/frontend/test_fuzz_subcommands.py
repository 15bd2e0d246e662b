"""Fuzz every subcommand with generated YAML documents and expression trees: exit 0, 1 or 2, never 3.

Each document starts from a small valid model (the double integrator, 50 ms long so
that a run that is accepted is cheap) and then gets expression trees at the expression
keys, junk at any key, and YAML tags with any text; every subcommand reads it. An
outcome is exit 0, 1 (a check or verdict failed) or 2 (one line naming the problem),
with no traceback and no "internal error", whatever the document.

``report`` measures the firmware under QEMU (minutes per model): here it runs with a
PATH that has every host tool but not the Cortex-M4F cross toolchain, so an accepted
model ends at its one line naming the missing packages (exit 2) after the same
validation as every other command. ``montecarlo`` draws two samples on one worker.

Fixed examples by default (reproducible); FTCGEN_FUZZ_RANDOM=1 and FTCGEN_FUZZ_SCALE=10
(examples per command x10) to hunt.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hostile import Outcome, run

ROOT = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((ROOT / "examples" / "double_integrator.yaml").read_text())
BASE["simulation"]["duration"] = 0.05
BASE["controller"]["u_limits"] = [-50.0, 50.0]
SCALE = int(os.environ.get("FTCGEN_FUZZ_SCALE", "1"))
RANDOM = "FTCGEN_FUZZ_RANDOM" in os.environ

# ------------------------------------------------------------------ expression trees

_NAMES = ["x1", "x2", "u", "m", "t", "y", "pi", "E", "ｘ1", "__import__", "I", "oo", "nan", "zoo"]
_NUMBERS = ["0", "1", "-1", "0.5", "2", "1e308", "1e-320", "1e300", "3", "1.5", "1_0", "0x10", "1j"]
_FUNCTIONS = ["sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "atan", "abs", "sign", "f", "max"]
_leaf_expr = st.sampled_from(_NAMES) | st.sampled_from(_NUMBERS)
expressions = st.recursive(_leaf_expr, lambda inner: st.one_of(
    st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**", "//", "%", "<", "and"]), inner).map(
        lambda p: f"({p[0]} {p[1]} {p[2]})"),
    st.tuples(st.sampled_from(_FUNCTIONS), st.lists(inner, min_size=1, max_size=2)).map(
        lambda p: f"{p[0]}({', '.join(p[1])})"),
    inner.map(lambda e: f"-{e}"),
), max_leaves=8)



def _tame(names: list[str]) -> st.SearchStrategy[str]:
    """Expression trees a model accepts more often than not: smooth functions of ``names``."""
    leaf = st.sampled_from(names) | st.sampled_from(["0.5", "1", "2", "0.1"])
    return st.recursive(leaf, lambda inner: st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*"]), inner).map(lambda p: f"({p[0]} {p[1]} {p[2]})"),
        st.tuples(st.sampled_from(["sin", "cos", "tanh", "atan"]), inner).map(lambda p: f"{p[0]}({p[1]})"),
    ), max_leaves=4)


# A drift phi_i(x_1..x_i) on top of the chain, and a smooth reference: most of these are valid models.
_TAME = [(("dynamics", "x1"), _tame(["x1"]).map(lambda e: f"x2 + 0.1*{e}")),
         (("dynamics", "x2"), _tame(["x1", "x2", "m"]).map(lambda e: f"u/m + 0.1*{e}")),
         (("reference",), _tame(["t"]).map(lambda e: f"0.5*{e}")),
         (("simulation", "disturbance"), _tame(["x2"]).map(lambda e: {"x2": f"0.01*{e}"}))]

# ------------------------------------------------------------------ documents

_junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=10), expressions, st.lists(st.floats(-10, 10) | expressions, max_size=4),
    st.dictionaries(st.sampled_from(["x1", "x2", "u", "m", "of", "q"]), st.floats(-5, 5) | expressions, max_size=3),
)
_EXPRESSION_PATHS = [("dynamics", "x1"), ("dynamics", "x2"), ("reference",), ("simulation", "disturbance", "x2"),
                     ("simulation", "parameters", "m"), ("controller", "tau"), ("controller", "u_limits", 0)]


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


_PATHS = _paths(BASE) + [("controller", k) for k in ("spow", "trig", "law", "K", "closed_loop_poles")] + \
    [("sensors",), ("sensors", "measured"), ("simulation", "substeps"), ("simulation", "x0"), ("codegen",)]
_TAGS = ["!!timestamp", "!!bool", "!!binary", "!!set", "!!omap", "!!pairs", "!!merge", "!!float", "!!int", "!!str",
         "!!null", "!foo"]
_tagged = st.tuples(st.sampled_from(["", *_TAGS]), st.sampled_from([
    "notadate", "maybe", "'-'", "1.5", "[1]", "{a: 1}", "aGk=", "2001-01-01", "''", "x2",
    '"\\ud800 ??/ \\u00e9 */"', '"tail ??/"', "{<<: {a: 1}}"]))  # a lone surrogate, trigraphs, a merge


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        if isinstance(doc, dict):
            doc = doc.setdefault(key, {})
        else:
            doc = doc[key]
    doc[path[-1]] = value


@st.composite
def documents(draw: st.DrawFn) -> str:
    doc = copy.deepcopy(BASE)
    for path, tame in draw(st.lists(st.sampled_from(_TAME), max_size=3)):
        _set(doc, path, draw(tame))
    if draw(st.booleans()):  # half the documents stay tame: the commands then do their whole work
        return yaml.safe_dump(doc, sort_keys=False, width=10**6)
    for _ in range(draw(st.integers(0, 3))):
        path = draw(st.sampled_from(_EXPRESSION_PATHS))
        try:
            _set(doc, path, draw(expressions))
        except (KeyError, IndexError, TypeError):
            pass
    for _ in range(draw(st.integers(0, 2))):
        try:
            _set(doc, draw(st.sampled_from(_PATHS)), draw(_junk))
        except (KeyError, IndexError, TypeError):
            pass
    text = yaml.safe_dump(doc, allow_unicode=True, sort_keys=False, width=10**6)
    if draw(st.booleans()):  # a tag with any text on one top-level or nested value
        lines = text.splitlines()
        i = draw(st.integers(0, len(lines) - 1))
        key, sep, _ = lines[i].partition(": ")
        if sep:
            tag, value = draw(_tagged)
            lines[i] = f"{key}: {tag} {value}" if tag else f"{key}: {value}"
        text = "\n".join(lines) + "\n"
    return text


def _settings(examples: int) -> Any:
    return settings(max_examples=examples * SCALE, deadline=None, derandomize=not RANDOM, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _assert_promise(outcome: Outcome) -> None:
    assert outcome.rc in (0, 1, 2), (outcome.rc, outcome.err[-2000:])
    assert "Traceback" not in outcome.err and "internal error" not in outcome.err, outcome.err[-2000:]
    if outcome.rc == 2:
        lines = outcome.err.rstrip("\n").split("\n")
        assert lines[-1] and lines[-1].isprintable(), outcome.err  # the one line saying why, last


def _write(tmp_path_factory: pytest.TempPathFactory, text: str, name: str = "model.yaml") -> Path:
    src = tmp_path_factory.mktemp("fuzz") / name
    src.write_text(text, encoding="utf-8")
    return src


# ------------------------------------------------------------------ one test per subcommand

COMMANDS: dict[str, tuple[int, Any]] = {
    "generate": (8, st.just(["-o", "{dir}/generated"])),
    "check": (8, st.sampled_from([[], ["--json"]])),
    "design": (5, st.sampled_from([["--pattern", "butterworth", "--bandwidth", "5"], ["--closed-loop-poles", "[-3, -4]"],
                                   ["--closed-loop-poles", "[-3]"], ["--pattern", "bessel", "--bandwidth", "x"]])),
    "simulate": (5, st.sampled_from([[], ["--json", "{dir}/run.json"]])),
    "sweep": (2, st.sampled_from([["--grid", "controller.tau=-0.2,-0.1"], ["--grid", "simulation.parameters.m=0.5,2"]])),
    "montecarlo": (1, st.just(["--samples", "2", "--vary", "simulation.parameters.m=rel(0.1)", "--workers", "1"])),
    "report": (5, st.just([])),
}


@pytest.fixture(scope="module")
def no_cross_tools(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A PATH directory with every host tool but the Cortex-M4F cross toolchain and QEMU."""
    bin_dir = tmp_path_factory.mktemp("bin")
    for directory in os.environ.get("PATH", "").split(os.pathsep):
        if not os.path.isdir(directory):
            continue
        for name in os.listdir(directory):
            if "arm-none-eabi" in name or name.startswith("qemu") or (bin_dir / name).exists():
                continue
            (bin_dir / name).symlink_to(Path(directory) / name)
    return str(bin_dir)


_UNDECODABLE = os.fsdecode(b"m\xff\xfe.yaml")  # a file name that is not UTF-8


def _command_test(command: str) -> Any:
    examples, options = COMMANDS[command]

    @_settings(examples)
    @given(text=documents(), extra=options, name=st.sampled_from(["model.yaml", "\u00e9 x.yaml", _UNDECODABLE]))
    def test(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch, no_cross_tools: str,
             text: str, extra: list[str], name: str) -> None:
        src = _write(tmp_path_factory, text, name)
        argv = [command, str(src), *(a.replace("{dir}", str(src.parent)) for a in extra)]
        with monkeypatch.context() as patch:
            if command == "report":
                patch.setenv("PATH", no_cross_tools)
            outcome = run(argv)
        _assert_promise(outcome)
        if command == "report" and outcome.rc == 2 and ": report: missing" in outcome.err:
            assert "gcc-arm-none-eabi" in outcome.err, outcome.err  # an accepted model: the packages it lacks

    test.__name__ = f"test_fuzz_{command}"
    return test


test_fuzz_generate = _command_test("generate")
test_fuzz_check = _command_test("check")
test_fuzz_design = _command_test("design")
test_fuzz_simulate = _command_test("simulate")
test_fuzz_sweep = _command_test("sweep")
test_fuzz_montecarlo = _command_test("montecarlo")
test_fuzz_report = _command_test("report")

_word = st.text(st.characters(exclude_categories=("Cs",)), max_size=12)


@_settings(40)
@given(name=st.sampled_from(["plant", "x", "m", "int", "9a", ""]) | _word,
       states=st.lists(st.sampled_from(["a", "b", "u", "t", "sin", "x1"]) | _word, max_size=4).map(",".join),
       input_name=st.sampled_from(["u", "a", "F"]) | _word, schema=st.none() | _word)
def test_fuzz_init(tmp_path_factory: pytest.TempPathFactory, name: str, states: str, input_name: str,
                   schema: str | None) -> None:
    out = tmp_path_factory.mktemp("init") / "new.yaml"
    argv = ["init", name, "--states", states, "--input", input_name, "-o", str(out)]
    outcome = run([*argv, *(["--schema", schema] if schema is not None else [])])
    _assert_promise(outcome)
    if outcome.rc == 0:  # what init writes is a model every command reads
        _assert_promise(run(["check", str(out)]))


@_settings(10)
@given(st.lists(st.sampled_from(["--path", "--json", "-x", "--limit", "yaml_nodes=1", "extra"]), max_size=3))
def test_fuzz_schema(args: list[str]) -> None:
    outcome = run(["schema", *args])
    _assert_promise(outcome)
    if outcome.rc == 0 and "--path" not in args:
        assert yaml.safe_load(outcome.out)["type"] == "object"
