"""Only C-representable values reach C; references usable over the run; friction in the last equation.

Every refusal is exit 2 with one line naming the key, the value and why, from each
subcommand that loads the model (generate, check, design, simulate), and nothing
is written. Every acceptance is a real run of the tool.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.util.cflags import STRICT_FLAGS

BASE: dict[str, Any] = yaml.safe_load((ROOT / "examples" / "double_integrator.yaml").read_text())
COMMANDS = {
    "generate": lambda f, out: ["generate", str(f), "-o", str(out)],
    "check": lambda f, out: ["check", str(f)],
    "design": lambda f, out: ["design", str(f), "--pattern", "butterworth", "--bandwidth", "5", "-o", str(out / "d.yaml")],
    "simulate": lambda f, out: ["simulate", str(f)],
}
NOT_C = re.compile(r"\bzoo\b|\bnan\b|\bI\b|AccumBounds|Not supported|\bM_[A-Z0-9_]+\b")  # HUGE_VAL (no u limit) is C99


def model(tmp_path: Path, x1: str = "x2", reference: Any = 1.0, x2: str = "u/m", **top: Any) -> Path:
    doc = {**BASE, **top, "reference": reference}
    doc["dynamics"] = {"x1": x1, "x2": x2}
    path = tmp_path / f"m{len(list(tmp_path.iterdir()))}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def chain4(tmp_path: Path, reference: str, duration: float = 5.0) -> Path:
    doc = {**BASE, "states": ["x1", "x2", "x3", "x4"], "reference": reference,
           "dynamics": {"x1": "x2", "x2": "x3", "x3": "x4", "x4": "u/m"},
           "controller": {**BASE["controller"], "poles": [-1, -1, -1, -1]}, "units": {},
           "simulation": {"duration": duration}}
    path = tmp_path / "chain4.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def refused(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "internal error" not in err and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


# ------------------------------------------------------------------ 1. parameter values folded into the model

SINGULAR = [
    ("x2 + 1/(m - 1)", "m = 1 makes 1/(m - 1) infinite"),
    ("x2 + sqrt(m - 2)", "m = 1 makes sqrt(m - 2) complex"),
    ("x2 + log(m - 2)", "m = 1 makes log(m - 2) complex"),
    ("x2 + atan(1/(m - 1))", "m = 1 makes 1/(m - 1) infinite"),
    ("x2 + x1*atan(1/(m - 1))", "m = 1 makes 1/(m - 1) infinite"),
]


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("x1, why", SINGULAR)
def test_a_parameter_that_makes_a_value_singular_is_refused(x1: str, why: str, command: str, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    refused(capsys, COMMANDS[command](model(tmp_path, x1), out), "dynamics.x1: " + why)
    assert not out.exists()


def test_a_parameter_that_makes_the_reference_singular_is_refused(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    refused(capsys, ["generate", str(model(tmp_path, reference="sin(t)/(m - 1)")), "-o", str(tmp_path / "o")],
            "reference: m = 1 makes sin(t)/(m - 1) infinite or not real (zoo*sin(t))")


def test_the_true_parameters_are_checked_too(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = model(tmp_path, "x2 + x1/(m - 2)", simulation={"duration": 1.0, "parameters": {"m": 2.0}})
    refused(capsys, ["simulate", str(f)], "dynamics.x1: with simulation.parameters, m = 2 makes")


# ------------------------------------------------------------------ 1. phi and the generators at the operating point and along the reference

OPERATING = [
    ("log(x1) + x2", 0.0, "phi_1 = log(x1) is infinite"),
    ("1/x1 + x2", 0.0, "phi_1 = 1/x1 is infinite"),
    ("sqrt(x1) + x2", -1.0, "phi_1 = sqrt(x1) is complex"),
]


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("x1, reference, why", OPERATING)
def test_phi_not_finite_at_the_operating_point_is_refused(x1: str, reference: float, why: str, command: str,
                                                          tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    refused(capsys, COMMANDS[command](model(tmp_path, x1, reference), out), "dynamics.x1: at the operating point", why)
    assert not out.exists()


@pytest.mark.parametrize("command", ["generate", "simulate"])
def test_a_generator_not_finite_along_the_reference_is_refused(command: str, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    # sqrt(x1) along y_r = 0.5 + sin(t): x*_2 = r1 - sqrt(r0) is complex once y_r < 0 (t = 7 pi / 6)
    f = model(tmp_path, "sqrt(x1) + x2", "0.5 + sin(t)", simulation={"duration": 5.0})
    err = refused(capsys, COMMANDS[command](f, tmp_path / "out"), "dynamics.x1: the steady-state generator x*_2")
    t = float(re.search(r"at t = ([0-9.]+) s", err).group(1))  # type: ignore[union-attr]
    assert 7 * 3.14159265 / 6 <= t <= 7 * 3.14159265 / 6 + 2e-3, err  # the first tick past the zero of y_r


def test_a_moving_reference_check_refuses_a_slope_that_is_not_finite(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    # check linearises a moving reference at the origin, where sqrt(x1) has no finite slope (the run has
    # x1 near 1, where it has: generate accepts the same file)
    f = model(tmp_path, "sqrt(x1) + x2", "1 + 0.2*sin(t)")
    assert main(["generate", str(f), "-o", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    capsys.readouterr()
    refused(capsys, ["check", str(f)], "dynamics.x1: cannot be linearised at (x1 = 0, x2 = 0, u = 0): "
                                       "its slope in x1 is infinite there")


# ------------------------------------------------------------------ 2. and 3. references over the run, decided exactly

@pytest.mark.parametrize("reference, duration, why", [
    ("tan(t)", 2.0, "singular or not real at t = pi/2 = 1.5708 s"),
    ("1/(t - 1)", 5.0, "singular or not real at t = 1 s"),
    ("0.2*t**3.5", 5.0, "its derivative of order 4 is not a finite real number at t = 0"),
    ("sqrt(t - 1)", 5.0, "not a finite real number at t = 0"),
])
def test_a_reference_singular_in_the_run_is_refused(reference: str, duration: float, why: str, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    refused(capsys, ["generate", str(chain4(tmp_path, reference, duration)), "-o", str(tmp_path / "o")],
            "reference: ", why)


@pytest.mark.parametrize("reference, duration", [("0.2*t**4.5", 2.0), ("tan(t)", 1.5), ("1/(t - 6)", 5.0)])
def test_a_reference_finite_over_the_run_is_accepted(reference: str, duration: float, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["generate", str(chain4(tmp_path, reference, duration)), "-o", str(tmp_path / "o")]) == 0, \
        capsys.readouterr().err


def test_t_to_the_4_5_runs_and_its_c_reference_is_finite_from_t_0(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", str(chain4(tmp_path, "0.02*t**4.5", 1.0)), "--json", str(tmp_path / "run.json")])
    err = capsys.readouterr().err
    assert rc in (0, 1), err  # a verdict, never a refusal or a defect
    text = (tmp_path / "run.json").read_text()
    assert "NaN" not in text and "Infinity" not in text, text[:400]


# ------------------------------------------------------------------ 5. friction in the last equation

FRICTION = ["u/m - 0.1*sign(x2)", "u/m - 0.1*sign(x2) - 0.2*abs(x2)*x2", "u/m - 0.01*tanh(x2/0.1) - 0.05*abs(x2)"]


@pytest.mark.parametrize("x2", FRICTION)
@pytest.mark.parametrize("command", ["check", "design"])
def test_friction_in_the_last_equation_is_checked_and_designed(x2: str, command: str, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(COMMANDS[command](model(tmp_path, "x2", 0.5, x2), tmp_path))
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "internal error" not in err
    if command == "check":
        assert "design check passed" in out, out


@pytest.mark.parametrize("x1", ["x2 + sign(x1)", "x2 - 0.1*abs(x1)", "x2 + 0.2*sign(x1)*x1**2"])
@pytest.mark.parametrize("command", ["generate", "check", "design", "simulate"])
def test_a_kink_before_the_last_equation_is_refused_by_every_command(x1: str, command: str, tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """The generators differentiate phi_1, so sign/abs there has no derivative along the reference.

    ``generate`` refused it; ``check`` and ``simulate`` met SymPy's DiracDelta and exited 3.
    """
    rc = main(COMMANDS[command](model(tmp_path, x1, 0.5), tmp_path))
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "dynamics.x1: must be smooth along the reference" in err, err


def test_coulomb_friction_linearises_with_slope_zero_and_simulates_with_the_jump(tmp_path: Path,
                                                                                capsys: pytest.CaptureFixture[str]) -> None:
    from ftcgen.designs.check import loop_matrices
    from ftcgen.pipeline import load_model

    smooth, coulomb = model(tmp_path, "x2", 0.5, "u/m - 0.2*x2"), model(tmp_path, "x2", 0.5, "u/m - 0.2*x2 - 0.1*sign(x2)")
    A0, B0, _ = loop_matrices(load_model(smooth))
    A1, B1, _ = loop_matrices(load_model(coulomb))
    assert (A0 == A1).all() and (B0 == B1).all()  # the jump adds no slope
    runs = []
    for f in (smooth, coulomb):
        assert main(["simulate", str(f), "--json", str(f.with_suffix(".json"))]) == 0, capsys.readouterr().err
        runs.append(json.loads(f.with_suffix(".json").read_text()))
    assert runs[0]["metrics"] != runs[1]["metrics"]  # the run has the friction in it


# ------------------------------------------------------------------ property: whatever the folded values, C or one line

LEAVES = st.sampled_from(["x1", "m", "(m - 1)", "(m - 2)", "exp(1)", "atan(1)", "log(2)", "sqrt(2)", "2", "0.5"])
UNARY = st.sampled_from(["sqrt", "log", "atan", "exp", "tanh", "sin", "cos", "tan", "abs"])


def _expressions() -> st.SearchStrategy[str]:
    return st.recursive(LEAVES, lambda inner: st.one_of(
        st.tuples(UNARY, inner).map(lambda p: f"{p[0]}({p[1]})"),
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/"]), inner).map(lambda p: f"({p[0]} {p[1]} {p[2]})"),
    ), max_leaves=5)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(expr=_expressions(), m=st.sampled_from([1.0, 2.0, 0.5, -1.0]))
def test_every_model_gives_compiling_c99_or_one_line(expr: str, m: float, tmp_path_factory: pytest.TempPathFactory,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    tmp = tmp_path_factory.mktemp("prop")
    f = model(tmp, f"x2 + {expr}", 1.0, parameters={"m": m})
    out = tmp / "out"
    rc = main(["check", str(f)])  # check linearises: it meets the same values, and may only pass, fail or refuse
    err = capsys.readouterr().err
    assert rc in (0, 1, 2) and "internal error" not in err, err
    rc = main(["generate", str(f), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    if rc == 2:
        assert err.count("\n") == 1 and "internal error" not in err, err
        assert not out.exists()
        return
    source = (out / "double_integrator.c").read_text()
    assert not NOT_C.search(source), NOT_C.search(source)
    done = subprocess.run(["gcc", *STRICT_FLAGS, "-O1", "-c", str(out / "double_integrator.c"), "-o", str(tmp / "o.o")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


# ------------------------------------------------------------------ the true plant where the run starts and where it goes

def test_an_initial_state_outside_the_plant_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = model(tmp_path, "sqrt(x1) + x2", "1 + 0.2*sin(t)", simulation={"duration": 1.0, "x0": [-0.5, 0.0]})
    refused(capsys, ["simulate", str(f)], "simulation.x0: the true plant's x1' = sqrt(x1) + x2 is complex",
            "(x1 = -0.5, x2 = 0)")


def test_a_run_that_leaves_the_plant_s_domain_is_a_divergence_not_a_defect(tmp_path: Path,
                                                                           capsys: pytest.CaptureFixture[str]) -> None:
    # x2(0) = -3 drives x1 below 0 within a few ticks, where sqrt(x1) is NaN (in C) or math domain error (Python)
    f = model(tmp_path, "sqrt(x1) + x2", "1 + 0.2*sin(t)", simulation={"duration": 1.0, "x0": [0.01, -3.0]})
    rc = main(["simulate", str(f)])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "diverged" in err and "internal error" not in err and err.count("\n") == 1, err
