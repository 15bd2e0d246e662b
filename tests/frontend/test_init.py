"""`ftcgen init` and `ftcgen --version`: the template lists every key, validates against the schema,
and a user who fills in the dynamics gets a file that `ftcgen check` passes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from ftcgen.cli import main
from ftcgen.frontend.schema import CONTROLLER, SIMULATION, TOP, model_schema, schema_path
from ftcgen.version import __version__


def _init(tmp_path: Path, name: str, states: str, input_name: str = "u") -> tuple[Path, str]:
    out = tmp_path / f"{name}.yaml"
    assert main(["init", name, "--states", states, "--input", input_name, "-o", str(out)]) == 0
    return out, out.read_text(encoding="utf-8")


def _fill(text: str, equations: dict[str, str], parameters: str = "{}") -> str:
    for state, rhs in equations.items():
        text, count = re.subn(rf"^  {state}: \S+( +# FILL IN)", rf"  {state}: {rhs}\1", text, flags=re.M)
        assert count == 1, state
    return text.replace("parameters: {}  ", f"parameters: {parameters}", 1)


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0  # an exit code like every other outcome (the stdout write is checked)
    assert capsys.readouterr().out.strip() == f"ftcgen {__version__}"
    done = subprocess.run([sys.executable, "-m", "ftcgen", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == f"ftcgen {__version__}"


def test_template_has_the_schema_line_and_every_key_with_its_default(tmp_path: Path) -> None:
    _, text = _init(tmp_path, "motor", "q,dq,i")
    assert text.splitlines()[0] == f"# yaml-language-server: $schema={schema_path()}"
    for section, keys in (("", TOP), ("  ", CONTROLLER), ("  ", SIMULATION)):
        for key, node in keys.items():
            assert re.search(rf"^{section}(# )?{key}:", text, flags=re.M), key
            if "default" in node and section:
                assert re.search(rf"^{section}{key}: .*{re.escape(str(node['default']))}", text, flags=re.M), key
            if len(node.get("enum", [])) <= 4:  # a long enum (reanchor_ticks) is described instead
                assert " | ".join(node.get("enum", [])) in text, key
    assert "(-1/n, 0]" in text and ">= 1" in text  # the ranges of tau and ell
    tree = yaml.safe_load(text)
    assert list(jsonschema.Draft202012Validator(model_schema()).iter_errors(tree)) == []
    assert tree["dynamics"] == {"q": "dq", "dq": "i", "i": "u"}  # the chain template


def test_template_as_written_passes_check(tmp_path: Path) -> None:
    """A chain of integrators: `init` then `check` works before any edit."""
    out, _ = _init(tmp_path, "chain", "a,b,c")
    assert main(["check", str(out)]) == 0


@pytest.mark.parametrize("name, states, equations, parameters", [
    ("double_integrator", "x1,x2", {"x2": "u/m"}, "{m: 2.0}"),
    ("triple_chain", "p,v,a", {"v": "a - 0.5*v", "a": "(u - 2*a)/0.1"}, "{}"),
    ("pendulum", "th,om", {"om": "-g/L*sin(th) - b*om + u/(m*L**2)"}, "{g: 9.81, L: 0.5, b: 0.1, m: 1.0}"),
])
def test_filled_in_dynamics_pass_check_and_simulate(tmp_path: Path, name: str, states: str,
                                                     equations: dict[str, str], parameters: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out, text = _init(tmp_path, name, states)
    out.write_text(_fill(text, equations, parameters), encoding="utf-8")
    assert main(["check", str(out)]) == 0, capsys.readouterr().out
    assert "design check passed" in capsys.readouterr().out
    assert main(["simulate", str(out)]) == 0
    assert "settling_time" in capsys.readouterr().out


def test_init_prints_the_file_and_the_next_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "arm.yaml"
    assert main(["init", "arm", "--states", "q,dq", "--input", "tau_m", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[0] == str(out)
    for command in (f"ftcgen check {out}", f"ftcgen simulate {out} --plot arm.png", f"ftcgen report {out} --html"):
        assert command in printed


def test_init_writes_name_yaml_by_default_and_never_replaces_a_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["init", "plant", "--states", "x", "--input", "u"]) == 0
    first = (tmp_path / "plant.yaml").read_text()
    assert main(["init", "plant", "--states", "y", "--input", "u"]) == 2
    assert "exists" in capsys.readouterr().err
    assert (tmp_path / "plant.yaml").read_text() == first
    assert main(["init", "plant", "--states", "y", "--input", "u", "--force"]) == 0
    assert "states: [y]" in (tmp_path / "plant.yaml").read_text()


@pytest.mark.parametrize("args, where", [
    (["Plant", "--states", "x", "--input", "u"], "NAME"),
    (["plant", "--states", "x,int", "--input", "u"], "--states[1]"),
    (["plant", "--states", "x,x", "--input", "u"], "--states[1]"),
    (["plant", "--states", "x,y", "--input", "x"], "--input"),
    (["plant", "--states", "x", "--input", "2u"], "--input"),
])
def test_bad_arguments_are_one_line_naming_the_argument(tmp_path: Path, args: list[str], where: str,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["init", *args, "-o", str(tmp_path / "m.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{where}:" in err
    assert not (tmp_path / "m.yaml").exists()


def test_yaml_words_are_quoted(tmp_path: Path) -> None:
    """A state named `on` or `no` must stay a string (YAML 1.1 reads them as booleans)."""
    out, text = _init(tmp_path, "words", "on,no")
    assert yaml.safe_load(text)["states"] == ["on", "no"]
    assert main(["check", str(out)]) == 0
