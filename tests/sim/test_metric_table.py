"""Metrics printed as an aligned table with units (sim/metric_table.py), from `ftcgen simulate`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ftcgen
from ftcgen.cli import main
from ftcgen.sim.metric_table import metric_table, metric_unit

ROOT = Path(__file__).resolve().parents[2]
DI = ROOT / "examples" / "double_integrator.yaml"


def run_simulate(tmp_path: Path, capsys: pytest.CaptureFixture[str], *sets: str) -> tuple[list[str], dict]:
    out = tmp_path / "run.json"
    args = ["simulate", str(DI), "--json", str(out), "--set", "simulation.duration=2.0"]
    for item in sets:
        args += ["--set", item]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    data = json.loads(out.read_text())
    assert lines[0] == f"verdict: ok ({data['verdict']['reason']})"  # the verdict first, then the table
    return lines[1:], data


def test_simulate_prints_every_metric_aligned_with_its_unit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines, data = run_simulate(tmp_path, capsys)
    header, rows = lines[0], lines[1:]
    assert header.split() == ["metric", "value", "unit"]
    assert [r.split()[0] for r in rows] == list(data["metrics"])
    value_end = header.index("value") + len("value")
    unit_start = header.index("unit")
    assert unit_start == value_end + 2
    units = {}
    for row in rows:
        name, value = row.split()[:2]
        expected = data["metrics"][name]
        assert value == (f"{expected:.6g}" if expected is not None else "n/a")
        assert row[:value_end].endswith(" " + value)  # right-aligned under the header
        units[name] = row[unit_start:].split("  ")[0]
    assert units["offset"] == "m" and units["ise"] == "m^2 s" and units["u_peak"] == "N"
    assert units["settling_time"] == "s" and units["overshoot_pct"] == "%"
    assert data["config"]["units"]["metrics"]["ise"] == "m^2 s" and data["config"]["units"]["metrics"]["u_peak"] == "N"
    assert data["config"]["units"]["y"] == "m" and data["config"]["units"]["t"] == "s"


def test_without_units_the_names_stand_for_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines, data = run_simulate(tmp_path, capsys, "units=null")
    table = "\n".join(lines)
    assert "[x1]^2 s" in table and "[u]" in table and "rad" not in table
    assert data["config"]["units"]["metrics"]["offset"] == "[x1]"


def test_undefined_metrics_say_why() -> None:
    model = ftcgen.load(ROOT / "sea.yaml")  # a trajectory: no overshoot or settling time
    text = metric_table(model, {"overshoot_pct": None, "ise": 1.5e-7, "u_peak": 0.25})
    lines = text.splitlines()
    assert lines[1].split() == ["overshoot_pct", "n/a", "%", "set-points", "only"]
    assert lines[2].split() == ["ise", "1.5e-07", "rad^2", "s"]
    assert lines[3].split() == ["u_peak", "0.25", "N", "m"]
    setpoint = ftcgen.load(ROOT / "sea.yaml", set=["reference=0.5"])
    assert "never entered the 2 % band" in metric_table(setpoint, {"ise": None})
    assert metric_unit("ise", setpoint) == "rad^2 s" and metric_unit("bad_rc", setpoint) == "ticks"


def test_monte_carlo_and_sweep_summaries_carry_units() -> None:
    from ftcgen.sim.montecarlo_report import summary_text
    from ftcgen.sim.sweep_grid import Axis
    from ftcgen.sim.sweep_output import best_line
    from ftcgen.sim.sweep_run import SweepResult

    model = ftcgen.load(ROOT / "sea.yaml")
    stats = {"n": 2, "mean": 1e-6, "std": 1e-7, "p5": 1e-6, "p50": 1e-6, "p95": 1e-6, "p99": 1e-6,
             "worst": {"value": 2e-6, "sample": 1, "run": 1, "reproduce": "ftcgen simulate sea.yaml"}}
    s = {"file": "sea.yaml", "finished": 2, "runs": 2, "samples": 2, "designs_count": 1, "seconds": 1.0,
         "engine": "process pool", "startup_seconds": 0.1, "partial": False, "varied": [], "fail_if": [],
         "units": {"ise": metric_unit("ise", model), "u_peak": metric_unit("u_peak", model)},
         "designs": [{"point": {}, "wilson95": [0.0, 0.8], "failure_fraction": 0.0, "failures": 0, "diverged": 0,
                      "runs": 2, "metrics": {"ise": stats, "u_peak": stats}}]}
    lines = summary_text(s).splitlines()
    header = next(line for line in lines if line.strip().startswith("metric"))
    column = header.index("unit")
    assert next(line for line in lines if line.strip().startswith("ise "))[column:].startswith("rad^2 s")
    assert next(line for line in lines if line.strip().startswith("u_peak "))[column:].startswith("N m")
    axis = Axis("controller.ell", ("150", "200", "250"), "gains", (5,), ((150.0,), (200.0,), (250.0,)))
    rows = ({"ise": 3e-6, "verdict": "ok"}, {"ise": 2e-6, "verdict": "ok"}, {"ise": 1e-9, "verdict": "limit-cycle"})
    result = SweepResult(model, (axis,), ((0,), (1,), (2,)), rows, 1.0, 1)
    assert best_line(result, "ise") == "lowest ise: 2e-06 rad^2 s at controller.ell=200"  # only an ok run ranks
