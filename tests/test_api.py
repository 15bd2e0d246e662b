"""The public Python API: the CLI's behaviour as functions, one exception type, the notebook example."""

from __future__ import annotations

import doctest
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftcgen
import ftcgen.api
from conftest import ROOT
from ftcgen.cli import main


def test_module_docstring_examples_hold() -> None:
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        result = doctest.testmod(ftcgen.api, optionflags=doctest.ELLIPSIS)
    finally:
        os.chdir(cwd)
    assert result.attempted > 0 and result.failed == 0


def test_notebook_example_runs_end_to_end(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "notebook.py")], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "generated: sea.h, sea.c, sea.cmake, sea.mk" in done.stdout
    assert "closed loop, tau = 0:" in done.stdout
    assert list(tmp_path.iterdir()) == []  # it writes only into its own temporary folder


def test_loads_and_from_dict_give_the_file_s_model() -> None:
    text = (ROOT / "sea.yaml").read_text()
    a, b = ftcgen.load(ROOT / "sea.yaml"), ftcgen.loads(text)
    c = ftcgen.from_dict(yaml.safe_load(text))
    assert a.controller == b.controller == c.controller
    assert a.dynamics == b.dynamics == c.dynamics


def test_bad_input_raises_the_cli_s_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "sea.yaml").read_text().replace("tau: -0.1", "tau: -0.3"))
    with pytest.raises(ftcgen.InputError) as err:
        ftcgen.load(bad)
    assert main(["check", str(bad)]) == 2
    line = capsys.readouterr().err.strip()
    assert line.endswith(str(err.value)) and "controller.tau" in line


def test_generate_and_linearize(tmp_path: Path) -> None:
    model = ftcgen.load(ROOT / "sea.yaml")
    written = ftcgen.generate(model, tmp_path / "out")
    assert sorted(p.name for p in written) == ["sea.c", "sea.cmake", "sea.h", "sea.mk"]
    lin = ftcgen.linearize(model)
    assert lin.A.shape == (4, 4) and lin.B.shape == (4, 1) and lin.C.tolist() == [[1.0, 0.0, 0.0, 0.0]]
    report = ftcgen.check(model)
    poles = np.sort_complex(np.linalg.eigvals(lin.A - lin.B @ lin.Kx[None, :]))
    assert np.allclose(poles, np.sort_complex([complex(*p) for p in report.continuous_poles]))
    ss = lin.to_statespace()
    assert np.allclose(ss.A, lin.A)


def test_simulate_returns_arrays_and_metrics() -> None:
    run = ftcgen.simulate(ftcgen.load(ROOT / "examples" / "double_integrator.yaml"))
    ticks = len(run.t)
    assert run.x.shape == (ticks, 2) and run.u.shape == (ticks,) and run.xstar.shape == (ticks, 3)
    assert np.array_equal(run.y, run.x[:, 0])
    assert run.metrics["settling_time"] is not None and run.metrics["overshoot_pct"] >= 0


def test_cli_design_writes_a_model_that_has_the_poles(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fj.yaml"
    poles = "[-70, [-60, 40], [-60, -40], -90]"
    assert main(["design", str(ROOT / "examples" / "flexible_joint.yaml"), "--closed-loop-poles", poles,
                 "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("controller:\n  K: [")
    report = ftcgen.check(ftcgen.load(out))
    got = sorted((complex(*p) for p in report.continuous_poles), key=lambda p: (p.real, p.imag))
    want = sorted([-70, -60 + 40j, -60 - 40j, -90], key=lambda p: (p.real, p.imag))
    assert np.allclose(got, want, rtol=1e-6)
    assert "Comments of the input are not kept" in out.read_text().splitlines()[0]


def test_cli_design_refuses_slow_poles_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", str(ROOT / "examples" / "flexible_joint.yaml"),
                 "--closed-loop-poles", "[-10, -15, -20, -25]"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and ": --closed-loop-poles:" in err and "faster poles" in err


def test_dir_shows_the_public_names_each_documented() -> None:
    """``dir(ftcgen)`` is the API (no ``Any``, ``annotations``); every function has numpydoc sections."""
    import inspect

    names = dir(ftcgen)
    assert set(names) == set(ftcgen.__all__) and "Any" not in names and "annotations" not in names
    for name in ("generate", "check", "design", "simulate", "linearize", "sweep", "montecarlo", "report",
                 "html_report", "init", "schema"):
        assert name in names, name
        function = getattr(ftcgen, name)
        assert inspect.isfunction(function), name
        doc = inspect.getdoc(function) or ""
        assert "Returns\n-------" in doc or name == "schema", name


def test_help_of_design_is_the_function_s_and_the_package_is_a_plain_module() -> None:
    """No module-class swap: ``ftcgen.design`` is a function, the analysis package ``ftcgen.designs`` a module."""
    import pydoc
    import types

    import ftcgen.designs.check  # noqa: F401 - importing the package must not rebind ftcgen.design

    text = pydoc.render_doc(ftcgen.design, renderer=pydoc.plaintext)
    assert "closed_loop_poles" in text and "Returns" in text and "Design" in text
    assert type(sys.modules["ftcgen.designs"]) is types.ModuleType and callable(ftcgen.design)
    assert not callable(sys.modules["ftcgen.designs"])


def test_statespace_carries_the_model_s_names() -> None:
    model = ftcgen.load(ROOT / "sea.yaml")
    system = ftcgen.linearize(ROOT / "sea.yaml").to_statespace()  # a path works as the model does
    assert system.state_labels == list(model.states)
    assert system.input_labels == [model.input] and system.output_labels == ["y"]
    assert np.allclose(system.A, ftcgen.linearize(model).A)


def test_init_and_schema_are_the_cli_s(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from ftcgen.frontend.schema import schema_text

    cli_file = tmp_path / "cli.yaml"
    assert main(["init", "plant", "--states", "x,v", "--input", "u", "-o", str(cli_file)]) == 0
    api_file = tmp_path / "api.yaml"
    text = ftcgen.init("plant", ["x", "v"], "u", output=api_file)
    assert text == api_file.read_text(encoding="utf-8")
    assert text.replace("api.yaml", "cli.yaml") == cli_file.read_text(encoding="utf-8")
    with pytest.raises(ftcgen.InputError):
        ftcgen.init("plant", ["x", "v"], "u", output=api_file)  # exists: force=True replaces it
    assert ftcgen.init("plant", ["x", "v"], "u", output=api_file, force=True) == text
    assert ftcgen.schema() == json.loads(schema_text())
    assert ftcgen.loads(text).states == ("x", "v")  # the starter file is a model


def test_montecarlo_returns_the_cli_s_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = ROOT / "examples" / "double_integrator.yaml"
    args = ["--samples", "3", "--vary", "controller.tau=uniform(-0.1, 0)", "--seed", "7", "--workers", "1"]
    out = tmp_path / "runs.csv"
    code = main(["montecarlo", str(model), *args, "--out", str(out)])
    result = ftcgen.montecarlo(model, ["controller.tau=uniform(-0.1, 0)"], 3, seed=7, workers=1)
    assert code == (0 if result.ok else 1)
    header, *rows = [line.split(",") for line in out.read_text().splitlines()]
    assert len(rows) == 3 == len(result.columns["sample"]) and not result.partial
    tau = header.index("controller.tau")
    assert [float(r[tau]) for r in rows] == pytest.approx(result.columns["controller.tau"], rel=1e-12)
    assert result.summary["runs"] == 3 and result.failures == sum(r[header.index("verdict")] != "ok" for r in rows)




def test_design_judges_the_loop_that_runs_unless_told_not_to() -> None:
    # the linear check alone allows poles near -966 +- 558j on a +-2 actuator: a bang-bang limit cycle in the run
    model = ftcgen.load(ROOT / "tests" / "models" / "pendulum_limits.yaml")
    linear = ftcgen.design(model, pattern="butterworth", bandwidth="max", judged=False)
    assert ftcgen.simulate(linear.model).verdict is ftcgen.Verdict.LIMIT_CYCLE
    judged = ftcgen.design(model, pattern="butterworth", bandwidth="max")
    assert ftcgen.simulate(judged.model).verdict is ftcgen.Verdict.OK
    assert max(abs(p) for p in judged.poles) < max(abs(p) for p in linear.poles) / 4
    assert any("closed-loop run of the file: ok" in n for n in judged.notes)
    with pytest.raises(ftcgen.CheckFailed, match="closed-loop run of the file with these poles is limit-cycle"):
        ftcgen.design(model, closed_loop_poles=linear.poles)  # explicit poles are checked too
