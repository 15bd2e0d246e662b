"""The key-presence pass (frontend/keys.py): every missing and unknown key of a file in one run."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import ftcgen
from ftcgen.cli import main
from ftcgen.errors import InputError, InputErrors

ROOT = Path(__file__).resolve().parents[2]


def sea_without(*deleted: str, **added: object) -> str:
    """sea.yaml's text with ``controller.<key>`` deleted and ``section.key=value`` added."""
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    for key in deleted:
        del doc["controller"][key]
    for dotted, value in added.items():
        section, key = dotted.split("__")
        doc[section][key] = value
    return yaml.safe_dump(doc, sort_keys=False)


def test_cli_lists_every_missing_and_unknown_key_once(tmp_path: Path) -> None:
    src = tmp_path / "model.yaml"
    src.write_text(sea_without("tau", "ell", controller__rate_hx=1000, simulation__duratoin=2.0))
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "ftcgen", "generate", str(src), "-o", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    paths = [line.split(": ")[1] for line in lines]
    assert paths == ["controller.rate_hx", "controller.tau", "controller.ell", "simulation.duratoin"], lines
    assert all(line.startswith(f"{src}: ") for line in lines)
    assert lines[0].endswith("unknown key; did you mean 'rate_hz'?")
    assert lines[1].startswith(f"{src}: controller.tau: missing (")
    assert lines[3].endswith("did you mean 'duration'?")
    assert "Traceback" not in done.stderr and not out.exists()


def test_the_api_raises_all_of_them_as_one_input_error() -> None:
    text = sea_without("tau", "ell")
    with pytest.raises(InputErrors) as info:
        ftcgen.loads(text, source="m.yaml")
    err = info.value
    assert isinstance(err, InputError) and err.path == "controller.tau"  # the first, for one-error code
    assert [e.path for e in err.errors] == ["controller.tau", "controller.ell"]
    assert str(err).splitlines() == err.lines() and all(line.startswith("m.yaml: ") for line in err.lines())
    again = pickle.loads(pickle.dumps(err))  # crosses a process pool intact
    assert again.lines() == err.lines()


def test_one_problem_is_a_plain_input_error_as_before() -> None:
    with pytest.raises(InputError) as info:
        ftcgen.loads(sea_without("tau"))
    assert not isinstance(info.value, InputErrors) and info.value.path == "controller.tau"


@pytest.mark.parametrize("section, given, expected", [
    ("controller", "Tau", "did you mean 'tau'?"),
    ("controller", "zzz_nothing_like", ""),
    ("simulation", "sed", "did you mean 'seed'?"),
])
def test_near_misses(section: str, given: str, expected: str) -> None:
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc[section][given] = 1
    with pytest.raises(InputError) as info:
        ftcgen.from_dict(doc)
    assert info.value.path == f"{section}.{given}"
    assert info.value.problem.startswith("unknown key")
    assert (expected in info.value.problem) if expected else ("did you mean" not in info.value.problem)


def test_short_lists_of_valid_names_are_shown() -> None:
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc["simulation"]["noise"] = {"x": 0.1}
    doc["simulation"]["estimate_velocity"] = {"dq_l": {"off": "q_l"}}
    with pytest.raises(InputErrors) as info:
        ftcgen.from_dict(doc)
    lines = info.value.lines()
    assert "simulation.noise.x: unknown state; expected one of q_l, dq_l, q_m, dq_m" in lines[0]
    assert "simulation.estimate_velocity.dq_l.off: unknown key; did you mean 'of'?" in lines[1]
    assert lines[2].endswith("simulation.estimate_velocity.dq_l.of: missing")


def test_law_gains_and_gain_source_are_presence_problems_too() -> None:
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc["controller"].update(law="pd", K=[1, 4, 6, 4])
    del doc["dynamics"]["q_m"]
    with pytest.raises(InputErrors) as info:
        ftcgen.from_dict(doc)
    problems = [(e.path, e.problem) for e in info.value.errors]
    assert problems == [("dynamics.q_m", "missing"),
                        ("controller", "give exactly one of K, poles or closed_loop_poles (got K and poles)"),
                        ("controller.kp", "missing (needed by law: pd)"),
                        ("controller.kd", "missing (needed by law: pd)")]


def test_value_problems_still_stop_at_the_first(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "model.yaml"
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc["controller"].update(tau=-0.3, ell=0.5)
    src.write_text(yaml.safe_dump(doc))
    assert main(["check", str(src)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [f"{src}: controller.tau: must be in (-0.25, 0], got -0.3"]


def test_enum_values_suggest_a_near_miss() -> None:
    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc["controller"]["scalar"] = "doubel"
    with pytest.raises(InputError, match=r"must be one of double \| float, got 'doubel'; did you mean 'double'\?"):
        ftcgen.from_dict(doc)


def test_a_flood_of_unknown_keys_is_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from ftcgen.errors import MAX_REPORTED

    doc = yaml.safe_load((ROOT / "sea.yaml").read_text())
    doc["controller"].update({f"junk{i}": i for i in range(50)})
    src = tmp_path / "model.yaml"
    src.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert main(["check", str(src)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == MAX_REPORTED
    assert lines[0] == f"{src}: controller.junk0: unknown key"
    assert lines[-1] == f"{src}: {50 - MAX_REPORTED + 1} more missing or unknown keys not shown"
