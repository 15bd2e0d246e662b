"""Every kind of bad input: exit code 2, one line naming the key, no traceback, no files."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from ftcgen.cli import main

ROOT = Path(__file__).resolve().parents[2]
SEA = yaml.safe_load((ROOT / "sea.yaml").read_text())


def mutate(fn: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    doc = copy.deepcopy(SEA)
    fn(doc)
    return doc


def setter(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        node = doc
        for p in parents:
            node = node[p]
        node[last] = value
    return fn


def deleter(path: str) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        node = doc
        for p in parents:
            node = node[p]
        del node[last]
    return fn


def both(*fns: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        for f in fns:
            f(doc)
    return fn


CASES: list[tuple[str, Callable[[dict[str, Any]], None], str, str]] = [
    ("missing key", deleter("input"), "input", "missing"),
    ("missing controller key", deleter("controller.tau"), "controller.tau", "missing"),
    ("unknown key", setter("colour", "red"), "colour", "unknown key"),
    ("unknown controller key", setter("controller.gain", 3), "controller.gain", "unknown key"),
    ("wrong type", setter("states", "q_l"), "states", "expected a non-empty list"),
    ("wrong type number", setter("controller.ell", [1]), "controller.ell", "expected a number"),
    ("wrong type mapping", setter("controller", 5), "controller", "expected a mapping"),
    ("unknown name", setter("dynamics.q_l", "dq_l + zeta"), "dynamics.q_l", "unknown name 'zeta'"),
    ("attribute", setter("dynamics.q_l", "dq_l.real"), "dynamics.q_l", "attribute access"),
    ("subscript", setter("dynamics.q_l", "dq_l[0]"), "dynamics.q_l", "subscripts"),
    ("string", setter("reference", "'abc' + t"), "reference", "strings"),
    ("lambda", setter("dynamics.q_l", "(lambda: dq_l)()"), "dynamics.q_l", "lambdas"),
    ("dunder", setter("dynamics.q_l", "__import__('os').system('true')"), "dynamics.q_l", "forbidden syntax"),
    ("dunder name", setter("dynamics.q_l", "__builtins__"), "dynamics.q_l", "not allowed"),
    ("call", setter("dynamics.q_l", "exec(dq_l)"), "dynamics.q_l", "call of 'exec'"),
    ("outside class", setter("dynamics.dq_l", "k/m_l*(q_m - q_l) - b_l/m_l*dq_m"),
     "dynamics.dq_l", "dq_l depends on dq_m, which is above its successor q_m"),
    ("nonlinear successor", setter("dynamics.q_l", "dq_l**3"), "dynamics.q_l", "enters nonlinearly"),
    ("state dependent g", setter("dynamics.q_l", "q_l*dq_l"), "dynamics.q_l", "depends on q_l"),
    ("zero g", setter("dynamics.q_l", "0*dq_l + q_l"), "dynamics.q_l", "not a nonzero constant"),
    ("zero g by parameter", both(setter("parameters.z", 0.0), setter("dynamics.q_l", "z*dq_l")),
     "dynamics.q_l", "not a nonzero constant"),
    ("time in dynamics", setter("dynamics.q_l", "dq_l + t"), "dynamics.q_l", "autonomous"),
    ("K length", both(deleter("controller.poles"), setter("controller.K", [1, 4, 6])), "controller.K", "expected 4 values"),
    ("poles length", setter("controller.poles", [-1, -1]), "controller.poles", "expected 4 poles"),
    ("K and poles", setter("controller.K", [1, 4, 6, 4]), "controller", "give exactly one of K"),
    ("non-Hurwitz K", both(deleter("controller.poles"), setter("controller.K", [1, 4, 6, -1])), "controller.K", "not Hurwitz"),
    ("unstable pole", setter("controller.poles", [-1, -1, -1, 1]), "controller.poles[3]", "left half-plane"),
    ("unpaired complex pole", setter("controller.poles", [-1, -1, -1, [-1, 2]]), "controller.poles", "conjugate pairs"),
    ("tau low", setter("controller.tau", -0.3), "controller.tau", "must be in (-0.25, 0], got -0.3"),
    ("tau high", setter("controller.tau", 0.1), "controller.tau", "must be in (-0.25, 0]"),
    ("ell", setter("controller.ell", 0.5), "controller.ell", "must be >= 1"),
    ("rate zero", setter("controller.rate_hz", 0), "controller.rate_hz", "positive whole number"),
    ("rate negative", setter("controller.rate_hz", -1000), "controller.rate_hz", "positive whole number"),
    ("bad name", setter("name", "9lives"), "name", "not a C identifier"),
    ("name with space", setter("name", "my ctrl"), "name", "not a C identifier"),
    ("C keyword name", setter("name", "static"), "name", "C keyword"),
    ("C keyword state", setter("states", ["int", "dq_l", "q_m", "dq_m"]), "states[0]", "C keyword"),
    ("injection name", setter("name", "x; system(1)"), "name", "not a C identifier"),
    ("duplicate state", setter("states", ["q_l", "q_l", "q_m", "dq_m"]), "states[1]", "duplicate name"),
    ("state is parameter", setter("parameters.q_l", 1.0), "parameters.q_l", "duplicate name"),
    ("input is state", setter("input", "q_l"), "input", "duplicate name"),
    ("non-finite", setter("parameters.k", float("inf")), "parameters.k", "non-finite"),
    ("nan", setter("controller.ell", float("nan")), "controller.ell", "non-finite"),
    ("scalar", setter("controller.scalar", "long double"), "controller.scalar", "double | float"),
    ("coordinates", setter("controller.coordinates", "polar"), "controller.coordinates", "physical | chain"),
    ("u_limits order", setter("controller.u_limits", [1, -1]), "controller.u_limits", "above upper limit"),
    ("reference kink", setter("reference", "abs(sin(t))"), "reference", "not 4 times differentiable"),
    ("reference jump", setter("reference", "sign(t - 1)"), "reference", "not 4 times differentiable"),
    ("reference singular", setter("reference", "sqrt(t)"), "reference", "not 4 times differentiable"),
    ("reference state", setter("reference", "q_l"), "reference", "unknown name 'q_l'"),
    ("dynamics missing state", deleter("dynamics.q_m"), "dynamics.q_m", "missing"),
    ("simulation unknown", setter("simulation.speed", 2), "simulation.speed", "unknown key"),
    ("simulation x0 length", setter("simulation.x0", [0, 0]), "simulation.x0", "expected 4 values"),
    ("non-smooth phi", setter("dynamics.dq_l", "k/m_l*(q_m - q_l) - b_l/m_l*abs(dq_l)"), "dynamics.dq_l", "smooth"),
    # controller.disturbance (docs/disturbance.md)
    ("disturbance value", setter("controller.disturbance", "pid"), "controller.disturbance", "none | integral | observer"),
    ("disturbance bandwidth without one", setter("controller.disturbance_bandwidth", 10),
     "controller.disturbance_bandwidth", "needs controller.disturbance"),
    ("disturbance bandwidth negative", both(setter("controller.disturbance", "integral"),
                                            setter("controller.disturbance_bandwidth", -5)),
     "controller.disturbance_bandwidth", "> 0"),
    ("disturbance physical", both(setter("controller.disturbance", "observer"), setter("controller.coordinates", "physical")),
     "controller.disturbance", "needs coordinates: chain"),
    ("observer above the rate", both(setter("controller.disturbance", "observer"),
                                     setter("controller.disturbance_bandwidth", 5000)),
     "controller.disturbance_bandwidth", "bandwidth / rate_hz <= 1"),
    ("integral destabilises", both(setter("controller.disturbance", "integral"),
                                   setter("controller.disturbance_bandwidth", 2000)),
     "controller.disturbance_bandwidth", "not Hurwitz"),
]


def run_cli(tmp_path: Path, doc: Any, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, Path]:
    src = tmp_path / "model.yaml"
    src.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    out = tmp_path / "out"
    rc = main(["generate", str(src), "-o", str(out)])
    return rc, capsys.readouterr().err, out


@pytest.mark.parametrize("label, fn, path, problem", CASES, ids=[c[0] for c in CASES])
def test_bad_model(label: str, fn: Callable[[dict[str, Any]], None], path: str, problem: str,
                   tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, err, out = run_cli(tmp_path, mutate(fn), capsys)
    assert rc == 2, err
    assert err.count("\n") == 1, err
    assert f": {path}: " in err, err
    assert problem in err, err
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    "text, problem",
    [
        ("name: sea\nstates: [a, b\n", "YAML syntax error at line 3"),
        ("name: sea\nname: other\n", "duplicate key (line 2)"),
        ("!!python/object/apply:os.system ['true']\n", "YAML syntax error"),
        ("- just\n- a list\n", "expected a mapping"),
    ],
)
def test_bad_yaml(text: str, problem: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, err, out = run_cli(tmp_path, text, capsys)
    assert rc == 2 and problem in err and err.count("\n") == 1, err
    assert not out.exists()


def test_missing_file_and_bad_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["generate", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read file" in capsys.readouterr().err
    assert main(["generate", "sea.yaml", "--frobnicate"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_existing_outputs_survive_a_failed_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["generate", str(ROOT / "sea.yaml"), "-o", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    rc, _, _ = run_cli(tmp_path, mutate(setter("controller.tau", -1)), capsys)
    assert rc == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_subprocess_has_no_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(mutate(setter("controller.tau", -0.3))))
    done = subprocess.run([sys.executable, "-m", "ftcgen", str(bad), "-o", str(tmp_path / "o")],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.strip().endswith("controller.tau: must be in (-0.25, 0], got -0.3")
    assert "Traceback" not in done.stderr and not (tmp_path / "o").exists()
