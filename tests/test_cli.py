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
