"""`check` and `design` judge the loop that runs: the linear check of the loop as run AND a closed-loop run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.htmlreport.page import build_page
from ftcgen.pipeline import load_model

PENDULUM = ROOT / "tests" / "models" / "pendulum_limits.yaml"
FASTEST = "controller.closed_loop_poles=[[-966.43, 557.97], [-966.43, -557.97]]"  # --bandwidth max, linear only


def test_check_fails_a_run_that_limit_cycles_although_the_ideal_loop_is_stable(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(PENDULUM), "--set", FASTEST, "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["linear_ok"] is True and report["zoh_spectral_radius"] < 1 and report["run_spectral_radius"] < 1
    assert report["ok"] is False
    assert report["run"]["verdict"] == "limit-cycle" and "u at a limit" in report["run"]["reason"]
    assert main(["check", str(PENDULUM), "--set", FASTEST]) == 1
    text = capsys.readouterr().out
    assert "design check passed" not in text and text.rstrip().endswith("design check FAILED")
    assert "closed-loop run of the file (1 s): limit-cycle" in text


def test_check_passes_when_the_run_is_ok(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(PENDULUM), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["run"]["verdict"] == "ok"


def test_check_of_an_external_reference_says_there_is_no_run(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(PENDULUM), "--set", "reference=external", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["run"] is None and report["linear_ok"] is True
    assert any("no closed-loop run" in m for m in report["messages"])


def test_check_judges_the_loop_with_the_files_estimators(capsys: pytest.CaptureFixture[str]) -> None:
    """Backward-difference velocities make the paper's loop radius 1.31, and check prints that loop."""
    sets = ["--set", "simulation.estimate_velocity={dq_l: {of: q_l}, dq_m: {of: q_m}}"]
    assert main(["check", str(ROOT / "examples" / "sea_paper.yaml"), *sets, "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["zoh_spectral_radius"] == pytest.approx(3.03, abs=0.005)
    assert report["run_spectral_radius"] == pytest.approx(1.31, abs=0.005)
    assert "backward-difference dq_l, dq_m" in report["run_loop"]
    assert any("spectral radius of the loop as run 1.31" in m for m in report["messages"])


def test_html_report_does_not_say_passed_over_a_loop_that_is_not_ok() -> None:
    html, context = build_page(load_model(PENDULUM, [FASTEST]), PENDULUM, [FASTEST], firmware=False)
    assert context["design"]["ok"] is False
    assert "design check passed" not in html and "design check FAILED" in html
    assert '<span class="bad">FAILED</span>' in html and '<span class="ok">passed</span>' not in html


def test_design_bandwidth_max_respects_u_limits(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The linear maximum (-966 +- 558j) limit-cycles against +-2; design picks a slower one that runs ok."""
    out = tmp_path / "designed.yaml"
    assert main(["design", str(PENDULUM), "--pattern", "bessel", "--bandwidth", "max", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "runs limit-cycle" in printed and "closed-loop run of the file: ok" in printed
    K = yaml.safe_load(out.read_text())["controller"]["K"]
    fastest = load_model(PENDULUM, [FASTEST]).controller.K
    assert K[1] < fastest[1] / 4  # the damping gain of the pattern: a bandwidth several times lower
    assert main(["check", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["run"]["verdict"] == "ok"
    poles = [complex(*p) for p in report["continuous_poles"]]
    assert all(10 < abs(p) < 966 / 4 for p in poles)


def test_design_says_in_one_line_why_no_bandwidth_runs_ok(capsys: pytest.CaptureFixture[str]) -> None:
    """A set-point gravity needs 19.6 sin(1.2) N m / 4 = 4.6 N m to hold: no design within +-2 runs ok."""
    assert main(["design", str(PENDULUM), "--set", "reference=1.2", "--pattern", "bessel", "--bandwidth", "40"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--bandwidth: no bessel design from 40 down to" in err[0] and "u_limits" in err[0]


def test_design_refuses_explicit_poles_whose_run_is_not_ok(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", str(PENDULUM), "--closed-loop-poles", "[[-966.43, 557.97], [-966.43, -557.97]]"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--closed-loop-poles" in err[0] and "limit-cycle" in err[0]
