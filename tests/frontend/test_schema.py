"""The JSON Schema of the model file: valid, shipped fresh, in step with the parser, and it judges files
as the parser does (every example passes, broken files fail both)."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, Callable

import jsonschema
import pytest
import yaml

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.errors import InputError
from ftcgen.frontend import controller, parse, simulation
from ftcgen.frontend.schema import CONTROLLER, SIMULATION, TOP, model_schema, schema_path, schema_text
from ftcgen.pipeline import model_from_tree

MODEL_FILES = [ROOT / "sea.yaml", *sorted((ROOT / "examples").glob("*.yaml")),
               *sorted((ROOT / "tests" / "models").glob("*.yaml"))]


def validator() -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(model_schema())


def test_schema_is_a_valid_draft_2020_12_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(model_schema())


def test_shipped_schema_file_is_the_python_definition() -> None:
    """`make regen` (ftcgen schema -o ...) refreshes it."""
    assert schema_path().read_text(encoding="utf-8") == schema_text()
    assert schema_path().is_relative_to(Path(__import__("ftcgen").__file__).parent)  # inside the package: in the wheel


def test_schema_keys_are_the_parsers_keys() -> None:
    """A key the parser learns goes into ftcgen/frontend/schema.py too (then `make regen`): init lists it."""
    assert set(TOP) == set(parse.TOP_REQUIRED) | set(parse.TOP_OPTIONAL)
    assert set(model_schema()["required"]) == set(parse.TOP_REQUIRED)
    assert set(CONTROLLER) == set(controller.CONTROLLER_KEYS)
    assert set(SIMULATION) == set(simulation.SIMULATION_KEYS)


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_model_file_of_the_repository_validates(path: Path) -> None:
    errors = [e.message for e in validator().iter_errors(yaml.safe_load(path.read_text()))]
    assert errors == []


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    *parents, last = path.split(".")

    def change(tree: dict[str, Any]) -> None:
        node = tree
        for key in parents:
            node = node.setdefault(key, {})
        if value is _DELETE:
            del node[last]
        else:
            node[last] = value
    return change


_DELETE = object()
INVALID = {
    "unknown top-level key": _set("gains", [1, 2]),
    "no controller": _set("controller", _DELETE),
    "no reference": _set("reference", _DELETE),
    "upper-case name": _set("name", "Sea"),
    "state not an identifier": _set("states", ["q l", "dq_l", "q_m", "dq_m"]),
    "no states": _set("states", []),
    "tau above 0": _set("controller.tau", 0.1),
    "ell below 1": _set("controller.ell", 0.5),
    "K and poles": _set("controller.K", [1, 4, 6, 4]),
    "no gains": _set("controller.poles", _DELETE),
    "unknown coordinates": _set("controller.coordinates", "polar"),
    "rate zero": _set("controller.rate_hz", 0),
    "reanchor not a power of two": _set("controller.reanchor_ticks", 48),
    "sin/cos table too large": _set("controller.reanchor_ticks", 8192),
    "scalar long double": _set("controller.scalar", "long double"),
    "pd without kp and kd": _set("controller.law", "pd"),
    "u_limits of three": _set("controller.u_limits", [-1, 0, 1]),
    "unknown controller key": _set("controller.gain", 2),
    "unknown simulation key": _set("simulation.steps", 10),
    "duration zero": _set("simulation.duration", 0),
    "negative noise": _set("simulation.noise", {"q_l": -1.0}),
    "velocity estimate without of": _set("simulation.estimate_velocity", {"dq_l": {"cutoff_hz": 5}}),
    "boolean dynamics": _set("dynamics.q_l", True),
}


@pytest.mark.parametrize("case", sorted(INVALID))
def test_invalid_files_fail_validation_and_the_parser(case: str) -> None:
    tree = yaml.safe_load((ROOT / "sea.yaml").read_text())
    broken = copy.deepcopy(tree)
    INVALID[case](broken)
    assert list(validator().iter_errors(broken)), f"the schema accepts: {case}"
    with pytest.raises(InputError):
        model_from_tree(broken, "broken.yaml")


def test_numbers_written_as_constant_expressions_validate_as_the_parser_accepts_them() -> None:
    tree = yaml.safe_load((ROOT / "sea.yaml").read_text())
    tree["controller"]["tau"] = "-1/10"
    tree["controller"]["rate_hz"] = "1e3"
    tree["parameters"]["k"] = "sqrt(2)/10"
    assert list(validator().iter_errors(tree)) == []
    model_from_tree(tree, "expressions.yaml")


def test_cli_schema_prints_the_schema_and_its_path(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == model_schema()
    assert main(["schema", "--path"]) == 0
    assert Path(capsys.readouterr().out.strip()) == schema_path()
