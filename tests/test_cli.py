"""The command line: `ftcgen FILE`, `ftcgen generate FILE -o DIR`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT
from ftcgen.cli import main


def test_shorthand_and_generate_write_the_same_files(tmp_path: Path, capsys) -> None:
    assert main([str(ROOT / "sea.yaml"), "-o", str(tmp_path / "a")]) == 0
    assert main(["generate", str(ROOT / "sea.yaml"), "-o", str(tmp_path / "b")]) == 0
    printed = capsys.readouterr().out.split()
    assert str(tmp_path / "a" / "sea.c") in printed
    a = {p.name: p.read_bytes() for p in (tmp_path / "a").iterdir()}
    b = {p.name: p.read_bytes() for p in (tmp_path / "b").iterdir()}
    assert a == b and {"sea.h", "sea.c"} <= set(a)
    assert not [p for p in (tmp_path / "a").iterdir() if p.name.endswith(".tmp")]


def test_default_output_dir_is_generated(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # also without an installed ftcgen
    done = subprocess.run([sys.executable, "-m", "ftcgen", str(ROOT / "sea.yaml")], cwd=tmp_path,
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "generated" / "sea.c").is_file() and (tmp_path / "generated" / "sea.h").is_file()


def test_set_overrides_a_value(tmp_path: Path) -> None:
    assert main(["generate", str(ROOT / "sea.yaml"), "-o", str(tmp_path), "--set", "controller.scalar=float"]) == 0
    assert "typedef float sea_real;" in (tmp_path / "sea.h").read_text()
    assert main(["generate", str(ROOT / "sea.yaml"), "-o", str(tmp_path), "--set", "controller.tau=-0.3"]) == 2


def test_generation_needs_no_scipy(tmp_path: Path) -> None:
    """Only `check` needs SciPy; parsing and generating must not import it."""
    code = ("import sys; sys.modules['scipy'] = None\n"
            "from ftcgen.cli import main\n"
            f"sys.exit(main(['generate', {str(ROOT / 'sea.yaml')!r}, '-o', {str(tmp_path)!r}]))\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "sea.c").is_file()


@pytest.mark.parametrize("law", ["pd", "predictive"])
def test_generate_rejects_a_baseline_law(law: str, tmp_path: Path, capsys) -> None:
    """The emitted C is always the FTC: a file asking for a NumPy baseline is bad input, and nothing is written."""
    baseline = {"pd": "  law: pd\n  kp: 0.5\n  kd: 0.01\n", "predictive": "  law: predictive\n  horizon: 0.01\n"}[law]
    text = (ROOT / "sea.yaml").read_text()
    model = tmp_path / "baseline.yaml"
    model.write_text(text.replace("controller:\n", "controller:\n" + baseline, 1))
    out = tmp_path / "out"
    assert main(["generate", str(model), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{model}: controller.law: {law} " in err and "Traceback" not in err
    assert not out.exists()


# ------------------------------------------------------------------ tools, defects, divergence: one line each

def _one_line(capsys, rc_expected: int, rc: int, *needles: str) -> str:
    err = capsys.readouterr().err
    assert rc == rc_expected, err
    assert err.count("\n") == 1 and err[:-1].isprintable() and "Traceback" not in err, repr(err)
    for needle in needles:
        assert needle in err, err
    return err


@pytest.mark.parametrize("command", [["simulate"], ["sweep", "--grid", "controller.tau=-0.1,0"], ["check"],
                                     ["design", "--pattern", "bessel", "--bandwidth", "max"]])
def test_missing_c_compiler_is_one_line(command: list[str], tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty directory: no gcc anywhere
    rc = main([command[0], str(ROOT / "sea.yaml"), *command[1:]])
    _one_line(capsys, 2, rc, f"sea.yaml: {command[0]}: needs a C compiler: gcc not found")
    monkeypatch.setenv("CC", "/nonexistent/cc -O2")
    rc = main([command[0], str(ROOT / "sea.yaml"), *command[1:]])
    _one_line(capsys, 2, rc, "/nonexistent/cc not found")


def test_missing_cross_tools_are_one_line(capsys, monkeypatch) -> None:
    import ftcgen.firmware.toolchain as toolchain

    monkeypatch.setattr(toolchain, "find_tools", lambda names=toolchain.TOOL_PACKAGES: {n: None for n in names})
    monkeypatch.setattr(toolchain, "newlib_libm", lambda: None)
    rc = main(["report", str(ROOT / "sea.yaml")])
    _one_line(capsys, 2, rc, "sea.yaml: report: ", "gcc-arm-none-eabi", "qemu-system-arm", "cppcheck")


@pytest.mark.parametrize("tool", ["gcc", "valgrind", "arm-none-eabi-gcc", "qemu-system-arm", "cppcheck"])
def test_a_tool_vanishing_mid_run_is_one_line(tool: str, capsys, monkeypatch) -> None:
    def vanish(*args: object, **kwargs: object) -> str:
        raise FileNotFoundError(2, "No such file or directory", tool)

    monkeypatch.setattr("ftcgen.firmware.report.report_text", vanish)
    rc = main(["report", str(ROOT / "sea.yaml")])
    _one_line(capsys, 2, rc, f"sea.yaml: report: {tool}: not found on PATH")


def test_an_internal_defect_is_exit_3_and_one_line(capsys, monkeypatch, tmp_path: Path) -> None:
    def broken(*args: object) -> None:
        raise KeyError("boom\nsecond line \x1b[31m")

    monkeypatch.setattr("ftcgen.pipeline.generate_file", broken)
    rc = main(["generate", str(ROOT / "sea.yaml"), "-o", str(tmp_path / "o")])
    _one_line(capsys, 3, rc, "internal error (KeyError", "please report it")
    assert not (tmp_path / "o").exists()


def test_a_diverging_simulation_is_exit_1_with_its_verdict(tmp_path: Path, capsys) -> None:
    """A run whose state overflows is a result, not bad input: the JSON holds it up to there, with its verdict."""
    import json

    out = tmp_path / "run.json"
    rc = main(["simulate", str(ROOT / "sea.yaml"), "--json", str(out), "--set", "controller.u_limits=null",
               "--set", "controller.rate_hz=20", "--set", "controller.law=pd", "--set", "controller.kp=1e6",
               "--set", "controller.kd=1e3", "--set", "sensors=null"])  # 50 Hz low-pass: above 20 Hz's Nyquist
    err = _one_line(capsys, 1, rc, "sea.yaml: simulate: verdict diverged: the true state is not finite at tick ", "(t = ")
    tick = int(err.split("at tick ")[1].split()[0])
    data = json.loads(out.read_text())
    assert data["verdict"]["verdict"] == "diverged" and f"tick {tick}" in data["verdict"]["reason"]
    assert len(data["t"]) == tick and all(v is None or abs(v) < float("inf") for v in data["y"])


def test_json_is_strict(tmp_path: Path, capsys) -> None:
    import json
    import math

    from ftcgen.sim.simulate import json_text

    def strict(text: str) -> object:
        return json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))

    assert strict(json_text({"a": [math.nan, math.inf, -math.inf, 1.5], "b": {"c": (math.nan,)}})) == \
        {"a": [None, None, None, 1.5], "b": {"c": [None]}}
    assert main(["check", str(ROOT / "sea.yaml"), "--json"]) == 0
    strict(capsys.readouterr().out)
    out = tmp_path / "r.json"
    assert main(["simulate", str(ROOT / "sea.yaml"), "--json", str(out), "--set", "simulation.duration=0.1"]) == 0
    strict(out.read_text())
    assert oct(out.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_usage_errors_are_one_line(capsys) -> None:
    for argv in (["frobnicate"], ["generate"], ["sweep", "sea.yaml"], ["generate", "sea.yaml", "--limit"], []):
        rc = main(argv)
        _one_line(capsys, 2, rc)


def test_a_missing_python_package_is_one_line(capsys, monkeypatch) -> None:
    import sys

    for name in [m for m in sys.modules if m == "scipy" or m.startswith("scipy.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "scipy", None)  # import scipy -> ModuleNotFoundError
    for name in [m for m in sys.modules if m.startswith(("ftcgen.design", "ftcgen.loopcheck"))]:
        monkeypatch.delitem(sys.modules, name)
    rc = main(["check", str(ROOT / "sea.yaml")])
    _one_line(capsys, 2, rc, "sea.yaml: check: needs the Python package scipy")


UNKNOWN_OPTIONS = [["--nope"], ["sweep", "sea.yaml", "--grdi", "x=1"], ["montecarlo", "sea.yaml", "--sampels", "3"],
                   ["check", "--nope", "sea.yaml"], ["design", "sea.yaml", "--bandwith", "max"]]


@pytest.mark.parametrize("argv", UNKNOWN_OPTIONS)
def test_an_unknown_option_is_named_before_a_missing_argument(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """argparse reported "the following arguments are required" and never the option the user mistyped."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unrecognized arguments" in err, err
    assert next(a for a in argv if a.startswith("-")) in err, err


def test_a_known_option_still_gets_the_missing_argument_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(ROOT / "sea.yaml"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "required: --grid" in err and "unrecognized" not in err, err


@pytest.mark.parametrize("poles", ["!!python/object:x []", "abc", "[1, 2, 3, 4]", "[-1, -2]"])
def test_design_errors_name_the_closed_loop_poles_option(poles: str, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """The value becomes an override inside; the line names the option the user typed."""
    assert main(["design", str(ROOT / "sea.yaml"), "--closed-loop-poles", poles, "-o", str(tmp_path / "d.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ": --closed-loop-poles" in err and "--set" not in err, err
    assert not (tmp_path / "d.yaml").exists()
