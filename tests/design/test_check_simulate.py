"""`ftcgen check` and `ftcgen simulate` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import ROOT
from ftcgen.cli import main


def test_check_passes_sea(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(ROOT / "sea.yaml"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["finite_time"] is True
    assert report["zoh_spectral_radius"] < 1.0
    assert report["min_stable_rate_hz"] < 1000
    assert all(re < 0 for re, _ in report["continuous_poles"])


def test_check_flags_the_papers_literal_gains(capsys: pytest.CaptureFixture[str]) -> None:
    """docs/mathematics.md, stability: the linear loop has a pole near -4985 rad/s and a ZOH spectral radius about 3."""
    assert main(["check", str(ROOT / "examples/sea_paper.yaml"), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False
    assert report["zoh_spectral_radius"] == pytest.approx(3.0, abs=0.1)
    assert min(re for re, _ in report["continuous_poles"]) == pytest.approx(-4985, rel=1e-3)
    assert report["min_stable_rate_hz"] > 1000
    assert any("unstable at 1000 Hz" in m for m in report["messages"])


def test_check_text_and_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["check", str(ROOT / "sea.yaml"), "--set", "controller.ell=2000"]) == 1
    assert "design check FAILED" in capsys.readouterr().out
    assert main(["check", str(ROOT / "sea.yaml"), "--set", "controller.tau=1"]) == 2
    assert "controller.tau" in capsys.readouterr().err


def test_simulate_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "run.json", tmp_path / "run.png"
    rc = main(["simulate", str(ROOT / "sea.yaml"), "--json", str(out), "--plot", str(png),
               "--set", "simulation.duration=1.0"])
    assert rc == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert set(data) == {"config", "verdict", "metrics", "t", "y", "u", "r"}
    assert data["verdict"]["verdict"] == "ok" and "tolerance" in data["verdict"]["reason"]
    assert len(data["t"]) == len(data["y"]) == len(data["u"]) == len(data["r"]) == 1000
    assert data["t"][1] == pytest.approx(1e-3)
    m = data["metrics"]
    assert set(m) >= {"overshoot_pct", "offset", "ise", "settling_time", "u_peak"}
    assert 0 < m["ise"] < 1e-3 and m["u_peak"] <= 1.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_simulate_baseline_and_setpoint_metrics(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "pd.json"
    rc = main(["simulate", str(ROOT / "examples/sea_paper.yaml"), "--json", str(out), "--set", "controller.law=pd",
               "--set", "controller.kp=0.5", "--set", "controller.kd=0.01"])
    # this PD rings against u_limits (68 % overshoot, never in the 2 % band): a result, written, but not ok
    verdict = json.loads(out.read_text())["verdict"]
    assert rc == 1 and verdict["verdict"] != "ok"
    assert f"verdict {verdict['verdict']}: {verdict['reason']}" in capsys.readouterr().err
    m = json.loads(out.read_text())["metrics"]
    assert m["overshoot_pct"] is not None and m["offset_pct"] is not None
    assert json.loads(out.read_text())["config"]["law"] == "pd"


def test_simulate_rejects_a_missing_plot_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", str(ROOT / "sea.yaml"), "--plot", str(tmp_path / "nope" / "x.png"),
               "--set", "simulation.duration=0.01"])
    assert rc == 2 and "--plot" in capsys.readouterr().err
