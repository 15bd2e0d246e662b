"""Bad ``sensors:`` sections (docs/mathematics.md, the estimator): exit code 2, one line naming the key path, nothing written.

The schema refuses the same files (where it can express the rule), so an editor
flags them before ftcgen runs.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from ftcgen.errors import InputError
from ftcgen.frontend.schema import model_schema
from ftcgen.pipeline import model_from_tree
from test_bad_input import run_cli  # type: ignore[import-not-found]

ROOT = Path(__file__).resolve().parents[2]
SEA = yaml.safe_load((ROOT / "sea.yaml").read_text())
DIFFERENCE = {"measured": ["q_l", "q_m"], "estimator": "difference"}
LEVANT = {"measured": ["q_l", "q_m"], "estimator": "levant", "lipschitz": 1000}


def with_sensors(sensors: Any, **simulation: Any) -> dict[str, Any]:
    doc = copy.deepcopy(SEA)
    doc["sensors"] = sensors
    doc["simulation"].update(simulation)
    return doc


# (label, document, key path, problem, whether the schema can tell)
CASES = [
    ("x1 unmeasured", with_sensors({**DIFFERENCE, "measured": ["dq_l", "q_m"]}), "sensors.measured",
     "must include q_l", False),
    ("two unmeasured in a row", with_sensors({**DIFFERENCE, "measured": ["q_l", "dq_m"]}), "sensors.measured",
     "dq_l and q_m are both unmeasured", False),
    ("unknown state", with_sensors({**DIFFERENCE, "measured": ["q_l", "theta"]}), "sensors.measured[1]",
     "unknown state 'theta'", False),
    ("state twice", with_sensors({**DIFFERENCE, "measured": ["q_l", "q_m", "q_l"]}), "sensors.measured[2]",
     "listed twice", True),
    ("empty measured", with_sensors({**DIFFERENCE, "measured": []}), "sensors.measured", "non-empty list", True),
    ("lipschitz zero", with_sensors({**LEVANT, "lipschitz": 0}), "sensors.lipschitz", "must be > 0, got 0", True),
    ("lipschitz negative per state", with_sensors({**LEVANT, "lipschitz": {"q_l": 10, "q_m": -1}}),
     "sensors.lipschitz.q_m", "must be > 0, got -1", True),
    ("lipschitz missing", with_sensors({**DIFFERENCE, "estimator": "levant"}), "sensors.lipschitz", "missing", False),
    ("lipschitz of a state not differentiated", with_sensors({**LEVANT, "lipschitz": {"q_l": 10, "q_m": 10, "dq_l": 1}}),
     "sensors.lipschitz.dq_l", "not a measured state whose successor is estimated", False),
    ("lipschitz of a state left out", with_sensors({**LEVANT, "lipschitz": {"q_l": 10}}),
     "sensors.lipschitz.q_m", "missing", False),
    ("cutoff at Nyquist", with_sensors({**DIFFERENCE, "cutoff_hz": 500}), "sensors.cutoff_hz",
     "below the Nyquist rate rate_hz / 2 = 500 Hz, got 500", False),
    ("cutoff above Nyquist per state", with_sensors({**DIFFERENCE, "cutoff_hz": {"q_l": 10, "q_m": 900}}),
     "sensors.cutoff_hz.q_m", "below the Nyquist rate", False),
    ("cutoff negative", with_sensors({**DIFFERENCE, "cutoff_hz": -1}), "sensors.cutoff_hz", "must be >= 0", True),
    ("cutoff with levant", with_sensors({**LEVANT, "cutoff_hz": 50}), "sensors.cutoff_hz",
     "belongs to estimator difference, not levant", True),
    ("lipschitz with difference", with_sensors({**DIFFERENCE, "lipschitz": 50}), "sensors.lipschitz",
     "belongs to estimator levant, not difference", True),
    ("unknown estimator", with_sensors({**DIFFERENCE, "estimator": "kalman"}), "sensors.estimator",
     "difference | levant", True),
    ("unknown key", with_sensors({**DIFFERENCE, "rate": 5}), "sensors.rate", "unknown key", True),
    ("no estimator", with_sensors({"measured": ["q_l", "q_m"]}), "sensors.estimator", "missing", True),
    ("not a mapping", with_sensors([1, 2]), "sensors", "expected a mapping", True),
    ("non-finite lipschitz", with_sensors({**LEVANT, "lipschitz": float("inf")}), "sensors.lipschitz",
     "non-finite", False),
    ("bench estimate too", with_sensors(DIFFERENCE, estimate_velocity={"dq_l": {"of": "q_l"}}),
     "simulation.estimate_velocity.dq_l", "cannot be used with sensors", False),
    ("noise on an unmeasured state", with_sensors(DIFFERENCE, noise={"dq_l": 0.1}), "simulation.noise.dq_l",
     "not in sensors.measured", False),
    ("quantised unmeasured state", with_sensors(DIFFERENCE, quantize={"dq_m": 0.1}), "simulation.quantize.dq_m",
     "not in sensors.measured", False),
]


@pytest.mark.parametrize("label, doc, path, problem, schema", CASES, ids=[c[0] for c in CASES])
def test_bad_sensors(label: str, doc: dict[str, Any], path: str, problem: str, schema: bool, tmp_path: Path,
                     capsys: pytest.CaptureFixture[str]) -> None:
    rc, err, out = run_cli(tmp_path, doc, capsys)
    assert rc == 2, err
    assert err.count("\n") == 1, err
    assert f": {path}: " in err, err
    assert problem in err, err
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("label, doc, path, problem, schema", [c for c in CASES if c[4]],
                         ids=[c[0] for c in CASES if c[4]])
def test_schema_refuses_what_it_can_express(label: str, doc: dict[str, Any], path: str, problem: str,
                                            schema: bool) -> None:
    validator = jsonschema.Draft202012Validator(model_schema())
    assert list(validator.iter_errors(doc)), label


@pytest.mark.parametrize("sensors", [
    DIFFERENCE,
    {**DIFFERENCE, "cutoff_hz": {"q_l": 100, "q_m": 0}},
    LEVANT,
    {**LEVANT, "lipschitz": {"q_l": 100, "q_m": "1e4"}},
    {"measured": ["q_m", "q_l"], "estimator": "levant", "lipschitz": 5},  # y in any order
    {"measured": ["q_l", "dq_l", "q_m", "dq_m"], "estimator": "levant"},  # all measured: nothing to estimate
])
def test_good_sensors_validate_and_parse(sensors: dict[str, Any]) -> None:
    doc = with_sensors(sensors)
    assert list(jsonschema.Draft202012Validator(model_schema()).iter_errors(doc)) == []
    model = model_from_tree(doc, "good.yaml")
    assert model.sensors is not None and model.sensors.measured == tuple(sensors["measured"])


def test_a_sensors_error_names_the_file() -> None:
    with pytest.raises(InputError, match=r"^broken\.yaml: sensors\.measured: "):
        model_from_tree(with_sensors({**DIFFERENCE, "measured": ["q_m"]}), "broken.yaml")


def test_init_writes_a_sensors_example_that_parses_once_uncommented() -> None:
    from ftcgen.frontend.scaffold import init_text
    from ftcgen.frontend.yamlload import load_yaml
    from ftcgen.frontend.parse import parse_model

    text = init_text("motor", ["q", "dq", "i"], "u")
    commented = [line for line in text.splitlines() if line.startswith(("# sensors:", "  # measured:",
                                                                        "  # estimator:", "  # cutoff_hz:"))]
    assert len(commented) == 4
    opened = text.replace("# sensors:", "sensors:").replace("  # measured:", "  measured:") \
        .replace("  # estimator:", "  estimator:").replace("  # cutoff_hz:", "  cutoff_hz:")
    model = parse_model(load_yaml(opened, "motor.yaml"))
    assert model.sensors is not None and model.sensors.measured == ("q", "i")
